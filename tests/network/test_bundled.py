"""The bundled networks against the paper's numbers (Sec. VII, Figs. 8-11)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vineplan.network import PipeNetwork

DEG = math.pi / 180


def turn_angle(net: PipeNetwork, node: str, inbound: str, outbound: str) -> float:
    """Angle (rad) between arriving through ``inbound`` and leaving along ``outbound``."""
    c = float(net.heading_entering(inbound, node) @ net.heading_leaving(outbound, node))
    return math.acos(max(-1.0, min(1.0, c)))


def segment_distance(a, b, c, d) -> float:
    """Closest distance between segments ab and cd (sampled finely enough for tests)."""
    t = np.linspace(0, 1, 201)[:, None]
    p, q = a + t * (b - a), c + t * (d - c)
    return float(np.min(np.linalg.norm(p[:, None, :] - q[None, :, :], axis=2)))


def test_lab3d_six_pipes_five_45deg_connectors_in_different_planes(bundled):
    net = bundled["lab3d"]
    assert len(net.pipes) == 6
    for pid, pipe in net.pipes.items():
        assert pipe.length == pytest.approx(0.2) and pipe.diameter == pytest.approx(0.05)
        assert net.drawn_length(pid) == pytest.approx(0.2, abs=1e-6)
        assert len(pipe.vertices) == 0  # straight pipes
    connectors = [n for n in net.nodes if net.degree(n) == 2]
    assert len(connectors) == 5
    axes = []
    for node in connectors:
        inbound, outbound = net.pipes_at(node)
        assert turn_angle(net, node, inbound, outbound) == pytest.approx(45 * DEG, abs=1e-4)
        axis = np.cross(net.heading_entering(inbound, node), net.heading_leaving(outbound, node))
        axes.append(axis / np.linalg.norm(axis))
    for a, b in itertools.pairwise(axes):  # consecutive turns in different planes
        assert abs(float(a @ b)) < 0.99
    lo, hi = net.bounds
    assert (hi - lo).min() > 0.1  # the path is three-dimensional


def test_maze2d_seven_junctions_straight_or_45_right(bundled):
    net = bundled["maze2d"]
    junctions = [n for n in net.nodes if net.degree(n) == 3]
    assert len(junctions) == 7
    for pipe in net.pipes.values():
        assert pipe.length == pytest.approx(0.150) and pipe.diameter == pytest.approx(0.0530)
    assert np.all(net.bounds[:, 2] == 0.0)  # planar maze on the table
    for node in junctions:
        pipes = net.pipes_at(node)
        # exactly one way in (the pipe from the entry side); two ways on: straight, 45 deg right
        inbound = [p for p in pipes if net.pipes[p].end == node]
        assert len(inbound) == 1
        outs = sorted(p for p in pipes if p not in inbound)
        h_in = net.heading_entering(inbound[0], node)
        turns = []
        for p in outs:
            h_out = net.heading_leaving(p, node)
            signed = math.atan2(float(np.cross(h_in, h_out)[2]), float(h_in @ h_out))
            turns.append(math.degrees(signed))
        assert sorted(turns) == pytest.approx([-45.0, 0.0], abs=1e-3)  # straight on, or 45 deg to the right (clockwise)


def test_maze2d_pipes_do_not_cross(bundled):
    net = bundled["maze2d"]
    lines = {pid: net.centreline(pid) for pid in net.pipes}
    for (p, a), (q, b) in itertools.combinations(lines.items(), 2):
        ends_p, ends_q = {net.pipes[p].start, net.pipes[p].end}, {net.pipes[q].start, net.pipes[q].end}
        if ends_p & ends_q:
            continue
        assert segment_distance(a[0], a[-1], b[0], b[-1]) > 0.053  # walls apart


def test_antigravity_straight_pipe_with_45deg_upward_branch(bundled):
    net = bundled["antigravity"]
    elbow = next(n for n in net.nodes if net.degree(n) == 3)
    feed = next(p for p in net.pipes_at(elbow) if net.other_end(p, elbow) == "IN")
    others = [p for p in net.pipes_at(elbow) if p != feed]
    h_in = net.heading_entering(feed, elbow)
    assert abs(h_in[2]) < 1e-12  # the straight section is horizontal
    rises = {p: math.degrees(math.asin(net.heading_leaving(p, elbow)[2])) for p in others}
    assert sorted(rises.values()) == pytest.approx([0.0, 45.0], abs=1e-4)  # against gravity (+z)
    for pipe in net.pipes.values():
        assert pipe.diameter == pytest.approx(0.053)


def test_burrow_matches_the_field_trial(bundled):
    net = bundled["burrow"]
    ends = [n for n in net.nodes if net.degree(n) == 1]
    entry = next(n for n in ends if net.nodes[n].kind == "entry")
    dead_end = next(n for n in ends if n != entry)
    np.testing.assert_allclose(net.nodes[dead_end].position - net.nodes[entry].position,
                               [-0.425, 0.797, 0.073], atol=1e-9)
    first = net.pipes_at(entry)[0]
    last = net.pipes_at(dead_end)[0]
    h0, h1 = net.heading_leaving(first, entry), net.heading_entering(last, dead_end)
    plan_turn = math.atan2(h1[1], h1[0]) - math.atan2(h0[1], h0[0])
    assert math.degrees(plan_turn) == pytest.approx(62.0, abs=0.01)
    # a continuous bend: every vertex turns the same way, by a small angle
    line = np.vstack([net.centreline(p)[:-1] for p in net.pipes] + [net.nodes[dead_end].position])
    d = np.diff(line[:, :2], axis=0)
    steps = np.degrees(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))
    assert (steps > 0).all() and steps.max() < 5.0
    for pipe in net.pipes.values():
        assert 0.04 <= pipe.diameter <= 0.06  # about 5 cm across


@pytest.mark.parametrize("name", ["lab3d", "maze2d", "antigravity", "burrow"])
def test_each_bundled_network_has_one_entry(bundled, name):
    entries = [n for n, node in bundled[name].nodes.items() if node.kind == "entry"]
    assert len(entries) == 1 and bundled[name].degree(entries[0]) == 1
