"""Bad inputs and routes that do not exist: the project's own errors with useful messages;
the route-wide limits (tail length, growth pressure) handled exactly."""

from __future__ import annotations

import pytest

import vineplan
from tests.planner.planner_helpers import reference_optimum, star, turn_direction
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.network.io import load_network
from vineplan.planner import plan_route


def test_unknown_start_and_goal_list_near_matches(robot):
    net = load_network("maze2d")
    with pytest.raises(vineplan.UnknownIdError) as exc:
        plan_route(net, robot, "IN", "GOL")
    assert exc.value.kind == "node" and "GOAL" in exc.value.suggestions
    assert str(exc.value) == "unknown node 'GOL'; did you mean: GOAL?"
    with pytest.raises(vineplan.UnknownIdError, match="did you mean: J1"):
        plan_route(net, robot, "J01", "GOAL")


def test_unknown_cost_names_the_choices(robot):
    with pytest.raises(vineplan.InvalidInputError) as exc:
        plan_route(load_network("maze2d"), robot, "IN", "GOAL", cost="lenght")
    assert str(exc.value) == "Unknown cost 'lenght'. Available: default, length."


def test_start_equal_to_goal_is_rejected(robot):
    with pytest.raises(vineplan.InvalidInputError, match="a node other than the start"):
        plan_route(load_network("maze2d"), robot, "J3", "J3")


def test_no_route_lists_the_blocking_pipe_and_turn(robot):
    net = star({"N": (turn_direction(0), 0.040), "X": (turn_direction(130), 0.053)})
    for goal, element, reason in (
            ("N", "pipe PN", "40 mm < device 44 mm"),
            ("X", "node J", "130 deg turn F->PX exceeds 52.5 deg + compliance 52.5 deg")):
        with pytest.raises(vineplan.InfeasibleRouteError) as exc:
            plan_route(net, robot, "IN", goal)
        assert (element, reason) in exc.value.blocked
        assert f"{element}: {reason}" in str(exc.value)
        assert reference_optimum(net, robot, "IN", goal) is None


def test_no_route_because_of_the_tail_length(robot):
    net = load_network("maze2d")
    short = robot.with_(tail_length=1.0)
    with pytest.raises(vineplan.InfeasibleRouteError) as exc:
        plan_route(net, short, "IN", "GOAL")
    (element, reason), *_ = exc.value.blocked
    assert element == "route" and reason.startswith("route length 1.2 m > tail length 1 m")


def test_no_route_because_of_the_growth_pressure(robot):
    weak = robot.with_(max_pressure=robot.operating_pressure)  # 5.5 kPa: ~3 rad of bends
    net = load_network("lab3d")                               # five 45 deg connectors
    with pytest.raises(vineplan.InfeasibleRouteError) as exc:
        plan_route(net, weak.with_(wall_friction=1.5), "IN", "OUT")
    assert "growth pressure" in exc.value.blocked[0][1]


def two_ways(long_side: float) -> PipeNetwork:
    """IN -> A -> GOAL: a straight way (no steer) of length ``2 long_side`` via A, and a
    short way with two active 45 deg steers via B, C (J: junction after the feed). The
    branches at J and GOAL are swept (0.08 m, as the maze's): sharp, they would not fit."""
    nodes = [Node("IN", [-0.2, 0, 0], "entry"), Node("J", [0, 0, 0], bend_radius=0.08),
             Node("A", [long_side, 0, 0]), Node("GOAL", [2 * long_side, 0, 0], bend_radius=0.08),
             Node("B", [0.2, 0.2, 0]), Node("C", [0.5, 0.2, 0])]
    pipes = [Pipe("F", "IN", "J", (), 0.053), Pipe("S1", "J", "A", (), 0.053, length=long_side),
             Pipe("S2", "A", "GOAL", (), 0.053, length=long_side),
             Pipe("L1", "J", "B", (), 0.053, length=0.1), Pipe("L2", "B", "C", (), 0.053, length=0.1),
             Pipe("L3", "C", "GOAL", (), 0.053, length=0.1)]
    return PipeNetwork("two-ways", nodes, pipes)


def test_tail_limit_picks_the_costlier_shorter_route_exactly(robot):
    net = two_ways(0.5)
    free = plan_route(net, robot, "IN", "GOAL")
    assert free.pipes == ("F", "S1", "S2") and not free.stats["constrained_search"]
    tight = robot.with_(tail_length=0.6)        # 0.2 + 1.0 m is too long; 0.2 + 0.3 m fits
    plan = plan_route(net, tight, "IN", "GOAL")
    assert plan.pipes == ("F", "L1", "L2", "L3") and plan.stats["constrained_search"]
    assert plan.cost > free.cost
    assert plan.cost == pytest.approx(reference_optimum(net, tight, "IN", "GOAL"))


def loop_back(feed_diameter: float) -> PipeNetwork:
    """The goal branch G leaves J 120 deg from the feed's heading (too sharp), but 30 deg
    from a loop J-P-Q-R-J of 100 mm pipes that comes back into J: reachable only by passing
    J twice, which needs J wide enough for the device beside the body."""
    nodes = [Node("IN", [-0.3, 0, 0], "entry"), Node("J", [0, 0, 0]), Node("P", [0.3, 0, 0]),
             Node("Q", [0.3, 0.3, 0]), Node("R", [0, 0.3, 0]), Node("GOAL", [-0.15, -0.26, 0])]
    pipes = [Pipe("F", "IN", "J", (), feed_diameter), Pipe("JP", "J", "P", (), 0.1),
             Pipe("PQ", "P", "Q", (), 0.1), Pipe("QR", "Q", "R", (), 0.1),
             Pipe("RJ", "R", "J", (), 0.1), Pipe("G", "J", "GOAL", (), 0.1)]
    return PipeNetwork("loop-back", nodes, pipes)


def test_a_tight_junction_is_passed_once(robot):
    net = loop_back(0.053)   # 53 mm < body 50 mm + device 44 mm: J is tight
    with pytest.raises(vineplan.InfeasibleRouteError) as exc:
        plan_route(net, robot, "IN", "GOAL")
    assert exc.value.blocked[0][1].startswith(
        "the cheapest route passes J twice, too narrow for the device beside the body (< 94 mm)")
    assert ("node J", "120 deg turn F->G exceeds 52.5 deg + compliance 52.5 deg") in exc.value.blocked
    assert reference_optimum(net, robot, "IN", "GOAL") is None


def test_a_wide_junction_may_be_passed_twice(robot):
    net = loop_back(0.1)     # 100 mm >= 94 mm: the device passes beside the body
    plan = plan_route(net, robot, "IN", "GOAL")
    assert plan.nodes.count("J") == 2 and plan.pipes[-1] == "G"
    assert plan.cost == pytest.approx(reference_optimum(net, robot, "IN", "GOAL"))


@pytest.mark.parametrize("call", ["plan", "compare", "benchmark"])
def test_every_entry_point_checks_cost_and_start_goal_alike(robot, tmp_path, call):
    from vineplan.planner import benchmark_with_ompl, compare_with_ompl

    net = load_network("maze2d")
    run = {"plan": lambda **k: plan_route(net, robot, **k),
           "compare": lambda **k: compare_with_ompl(net, robot, **k),
           "benchmark": lambda **k: benchmark_with_ompl(net, robot, log_path=str(tmp_path / "b"),
                                                        **k)}[call]
    with pytest.raises(vineplan.InvalidInputError, match="Unknown cost 'lenght'"):
        run(start="IN", goal="GOAL", cost="lenght")
    with pytest.raises(vineplan.InvalidInputError, match="a node other than the start"):
        run(start="J3", goal="J3")
    with pytest.raises(vineplan.UnknownIdError, match="did you mean: GOAL"):
        run(start="IN", goal="GOL")


@pytest.mark.parametrize(("option", "value"), [
    ("fit_budget", 0), ("fit_budget", -3), ("fit_budget", float("nan")), ("fit_budget", "10"),
    ("fit_budget", True), ("fit_time", 0), ("fit_time", -1.0), ("fit_time", float("nan")),
    ("fit_time", "0.5"), ("fit_time", 0.5), ("check_ik", "yes"), ("cost", 3)])
def test_bad_options_are_clear_errors(robot, option, value):
    with pytest.raises(vineplan.VineplanError, match=option if option != "cost" else "cost"):
        plan_route(load_network("maze2d"), robot, "IN", "GOAL", **{option: value})


def test_twin_pipes_name_the_one_the_cost_is_of(robot):
    # two parallel pipes between the same nodes whose directed states A->B are 1009 apart
    # (LONG state 0, SHORT drawn B->A at index 504: state 1009): their OMPL sites coincide,
    # so a lookup by position could name LONG; the plan must name the pipe it paid for
    nodes = [Node("A", [0.0, 0.0, 0.0], "entry"), Node("B", [0.3, 0.0, 0.0])]
    filler = [Node(f"F{i}", [0.0, 1.0 + 0.3 * i, 0.0]) for i in range(504)]
    pipes = [Pipe("LONG", "A", "B", (), 0.053, 0.9)]
    pipes += [Pipe(f"Q{i}", f"F{i}", f"F{i + 1}", (), 0.053) for i in range(503)]
    pipes.append(Pipe("SHORT", "B", "A", (), 0.053, 0.3))
    net = PipeNetwork("twins", nodes + filler, pipes)
    assert list(net.pipes).index("SHORT") == 504
    plan = plan_route(net, robot, "A", "B", cost="length", check_ik=False)
    assert plan.pipes == ("SHORT",) and plan.cost == pytest.approx(0.3)
    assert plan.length_m == pytest.approx(0.3)
