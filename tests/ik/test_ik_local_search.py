"""``solve_ik(..., global_search=False)``: the bounded local answer (closed form, then one
solve from the seed) the planner asks for targets the statics already rule out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import examples
from vineplan.errors import InvalidInputError
from vineplan.ik import solve_ik
from vineplan.tolerances import tol
from vineplan.workspace import cone_directions

HORIZONTAL = np.array([0.0, -9.81, 0.0])


@pytest.mark.parametrize("target", [(0.3, 0.2, 1.0), (-0.2, 0.1, 1.0), (0.0, 0.0, 1.0)])
def test_a_held_target_gets_the_same_answer(robot, backend, target):
    full = solve_ik(robot, target, gravity=HORIZONTAL, backend=backend)
    local = solve_ik(robot, target, gravity=HORIZONTAL, backend=backend, global_search=False)
    assert full.reachable and local.reachable
    np.testing.assert_array_equal(local.spool_angles, full.spool_angles)


@settings(max_examples=examples(10))
@given(tilt=st.floats(0.0, math.radians(70.0)), azimuth=st.floats(-math.pi, math.pi))
def test_the_local_answer_is_never_better_than_the_global_one(robot, tilt, azimuth):
    target = cone_directions(tilt, azimuth)
    full = solve_ik(robot, target, gravity=HORIZONTAL, backend="fast")
    local = solve_ik(robot, target, gravity=HORIZONTAL, backend="fast", global_search=False)
    # the global search starts with the same seed solve and keeps the better run
    assert full.converged >= local.converged
    if full.converged == local.converged:
        assert full.error <= local.error + 1e-12
    if local.reachable:              # a reached answer is as sound as the global one's
        assert full.reachable and local.error <= tol.angle


def test_a_bad_global_search_flag_is_refused(robot):
    with pytest.raises(InvalidInputError, match="global_search"):
        solve_ik(robot, (0.0, 0.0, 1.0), global_search="no")
