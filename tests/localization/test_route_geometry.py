"""Route centrelines by arc length."""

from __future__ import annotations

import numpy as np
import pytest

from vineplan.errors import InvalidInputError
from vineplan.route_geometry import default_route, frame_from_heading, route_path


def test_lab_route(lab3d):
    path = route_path(lab3d)
    assert path.nodes == ("IN", "C1", "C2", "C3", "C4", "C5", "OUT")
    assert path.length == pytest.approx(1.2, abs=1e-6)
    # a point at a node belongs to the pipe that arrives there
    assert path.pipes[int(path.pipe_at(0.2))] == "P1"
    assert path.pipes[int(path.pipe_at(0.2001))] == "P2"
    assert path.heading_at(0.1) == pytest.approx([1.0, 0.0, 0.0])
    assert path.position_at(5.0) == pytest.approx(lab3d.nodes["OUT"].position)


def test_reverse_route(lab3d):
    path = route_path(lab3d, ("P6", "P5"), start="OUT")
    assert path.nodes == ("OUT", "C5", "C4")
    assert path.position_at(0.0) == pytest.approx(lab3d.nodes["OUT"].position)


def test_branching_network_needs_a_route(maze2d):
    with pytest.raises(InvalidInputError, match="junction"):
        default_route(maze2d)
    with pytest.raises(InvalidInputError, match="connected"):
        route_path(maze2d, ("M1", "M3"), start="IN")


@pytest.mark.parametrize("h", [(1, 0, 0), (0, 1, 0), (0.3, 0.2, -0.9), (0, 0, 1), (0, 0, -1)])
def test_frame_from_heading_is_a_rotation(h):
    r = frame_from_heading(np.array(h, dtype=float))
    assert r @ r.T == pytest.approx(np.eye(3), abs=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    assert r[:, 1] == pytest.approx(np.array(h) / np.linalg.norm(h))
    if abs(h[2]) < 0.99:
        assert r[2, 0] == pytest.approx(0.0, abs=1e-12)    # x right stays horizontal
