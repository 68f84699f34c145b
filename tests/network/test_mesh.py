"""Meshes of the pipe walls: they enclose the centrelines, face outward, join at bends."""

from __future__ import annotations

import numpy as np
import pytest

from tests.network.conftest import BUNDLED, epanet_path
from vineplan.errors import InvalidInputError
from vineplan.network.io import load_network


@pytest.mark.parametrize("name", BUNDLED)
def test_mesh_bounds_enclose_every_centreline(bundled, name):
    net = bundled[name]
    mesh = net.to_mesh()
    lo, hi = mesh.bounds
    for pid in net.pipes:
        line = net.centreline(pid)
        assert (line >= lo).all() and (line <= hi).all()
    # the walls reach one radius beyond the axis across the pipes, e.g. in z for a planar net
    if np.ptp(net.bounds[:, 2]) == 0:
        r = max(p.diameter for p in net.pipes.values()) / 2
        assert (lo[2], hi[2]) == pytest.approx((net.bounds[0, 2] - r, net.bounds[0, 2] + r))


def test_mesh_of_an_epanet_network():
    net = load_network(epanet_path("Net1"))
    lo, hi = net.to_mesh(sections=8).bounds
    assert (net.bounds[0] >= lo).all() and (net.bounds[1] <= hi).all()


@pytest.mark.parametrize("name", BUNDLED)
def test_wall_points_are_one_radius_from_the_axis_and_normals_point_outward(bundled, name):
    net = bundled[name]
    mesh = net.to_mesh(sections=12)
    # every face centre lies on a tube around some centreline segment: check outwardness by
    # the normal pointing away from the nearest centreline point
    centres = mesh.triangles_center
    pts = np.vstack([net.centreline(p) for p in net.pipes])
    segs = [(a, b) for p in net.pipes for a, b in zip(net.centreline(p)[:-1], net.centreline(p)[1:])]
    a = np.array([s[0] for s in segs])
    b = np.array([s[1] for s in segs])
    d = b - a
    t = np.clip(np.einsum("fsj,sj->fs", centres[:, None, :] - a[None], d) / np.einsum("sj,sj->s", d, d), 0, 1)
    nearest = a[None] + t[..., None] * d[None]
    dist = np.linalg.norm(centres[:, None, :] - nearest, axis=2)
    k = dist.argmin(axis=1)
    radial = centres - nearest[np.arange(len(centres)), k]
    # where three or more tubes meet they overlap, and a face may be nearer another pipe
    branch = [net.nodes[n].position for n in net.nodes if net.degree(n) >= 3]
    r = max(p.diameter for p in net.pipes.values()) / 2
    clear = np.ones(len(centres), bool)
    for q in branch:
        clear &= np.linalg.norm(centres - q, axis=1) > 3 * r
    assert clear.any()
    assert (np.einsum("fj,fj->f", radial, mesh.face_normals)[clear] > 0).all()
    assert dist[np.arange(len(centres)), k][clear].max() <= r * 1.1 and len(pts) > 0


def test_mitred_bends_leave_no_gap(bundled):
    """At a 45 deg connector the two tubes share their rim: no wall vertex sits more than a
    radius (plus the mitre stretch) away from the axis."""
    net = bundled["lab3d"]
    mesh = net.to_mesh(sections=16)
    r = 0.025
    node = net.nodes["C1"].position
    near = mesh.vertices[np.linalg.norm(mesh.vertices - node, axis=1) < 2 * r]
    # the rim at the connector is an ellipse in the bisector plane: semi-axes r and r/cos(22.5)
    dist = np.linalg.norm(near - node, axis=1)
    assert dist.min() == pytest.approx(r, rel=1e-6)
    assert dist.max() == pytest.approx(r / np.cos(np.radians(22.5)), rel=1e-6)


def test_bad_sections(bundled):
    with pytest.raises(InvalidInputError, match="sections"):
        bundled["maze2d"].to_mesh(sections=2)
