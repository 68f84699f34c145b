"""Bends inside pipes go through the same rules as junctions (vineplan.bends)."""

from __future__ import annotations

import pytest

import vineplan
from vineplan.bends import split_at_vertices
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.planner import plan_route


def as_vertex(turn_xy, diameter=0.053):
    """A -> B with one interior vertex at (0.3, 0, 0) turning toward ``turn_xy``."""
    end = [0.3 + 0.3 * turn_xy[0], 0.3 * turn_xy[1], 0.0]
    return PipeNetwork("vertex", [Node("A", [0, 0, 0], "entry"), Node("B", end)],
                       [Pipe("P", "A", "B", [[0.3, 0.0, 0.0]], diameter)])


def as_node(turn_xy, diameter=0.053):
    end = [0.3 + 0.3 * turn_xy[0], 0.3 * turn_xy[1], 0.0]
    return PipeNetwork("node", [Node("A", [0, 0, 0], "entry"), Node("V", [0.3, 0, 0]),
                                Node("B", end)],
                       [Pipe("P1", "A", "V", (), diameter), Pipe("P2", "V", "B", (), diameter)])


def test_splitting_keeps_ids_lengths_and_maps_back():
    net = as_vertex((0.0, 1.0))
    split = split_at_vertices(net)
    assert list(split.network.pipes) == ["P#0", "P#1"]
    assert split.network.nodes.index("P@1") == 2
    assert split.pipe_of("P#1") == "P" and split.vertex_of("P@1") == ("P", 1)
    assert sum(p.length for p in split.network.pipes.values()) == pytest.approx(net.pipes["P"].length)
    assert split.label("P@1") == "vertex 1 of pipe P" and split.label("A") == "node A"
    plain = PipeNetwork("plain", [Node("A", [0, 0, 0]), Node("B", [1, 0, 0])],
                        [Pipe("Q", "A", "B", (), 0.05)])
    assert split_at_vertices(plain).network is plain


@pytest.mark.parametrize("build", [as_vertex, as_node])
def test_a_90_deg_bend_in_53_mm_is_refused_drawn_either_way(robot, build):
    # the rigid sections cannot turn 90 deg in 53 mm (the junction fit), vertex or node
    with pytest.raises(vineplan.InfeasibleRouteError, match="rigid sections do not fit"):
        plan_route(build((0.0, 1.0)), robot, "A", "B")


def test_two_sharp_bends_close_together_are_each_checked(robot):
    net = PipeNetwork("zigzag", [Node("A", [0, 0, 0], "entry"), Node("B", [0.35, 0.05, 0])],
                      [Pipe("P", "A", "B", [[0.3, 0.0, 0.0], [0.3, 0.05, 0.0]], 0.053)])
    with pytest.raises(vineplan.InfeasibleRouteError) as exc:
        plan_route(net, robot, "A", "B")
    assert any(el.startswith("vertex") for el, _ in exc.value.blocked)


def test_a_gentle_bend_inside_a_pipe_is_a_decision_at_the_vertex(robot):
    plan = plan_route(as_vertex((0.7071, 0.7071)), robot, "A", "B")   # 45 deg left
    assert plan.pipes == ("P",) and plan.nodes == ("A", "B")
    (d,) = plan.decisions
    assert (d.junction, d.site, d.from_pipe, d.to_pipe) == ("P@1", "vertex", "P", "P")
    assert d.turn_deg == pytest.approx(45.0) and d.kind == "passive"
    assert d.distance_m == pytest.approx(0.3)
