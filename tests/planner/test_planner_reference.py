"""The planner's optimum equals an exact networkx reference on the same transition graph:
every ordered node pair of the bundled networks, sampled pairs of wntr's EPANET networks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vineplan
from tests.conftest import examples
from tests.planner.planner_helpers import (
    BUNDLED,
    EPANET,
    load_epanet_network,
    reachable_goals,
    reference_optimum,
)
from vineplan.growth import growth_pressure, tail_tension
from vineplan.network import Pipe, PipeNetwork
from vineplan.network.io import load_network
from vineplan.planner import plan_route


def planned_cost(network, robot, start, goal, cost="default"):
    try:
        plan = plan_route(network, robot, start, goal, cost=cost, check_ik=False)
    except vineplan.InfeasibleRouteError as exc:
        assert exc.blocked, "an infeasible route must say what blocked it"
        return None, None
    return plan.cost, plan


def assert_same_optimum(network, robot, start, goal, cost="default"):
    got, plan = planned_cost(network, robot, start, goal, cost)
    want = reference_optimum(network, robot, start, goal, cost)
    if want is None:
        assert got is None, f"{start}->{goal}: planner found {got}, reference none"
        return None
    assert got == pytest.approx(want, rel=1e-9, abs=1e-9), f"{start}->{goal}"
    # the route is consistent: pipes chain from start to goal through the listed nodes
    assert plan.nodes[0] == start and plan.nodes[-1] == goal
    assert len(plan.nodes) == len(plan.pipes) + 1
    for a, p, b in zip(plan.nodes[:-1], plan.pipes, plan.nodes[1:]):
        assert network.other_end(p, a) == b
    assert plan.length_m == pytest.approx(sum(network.pipes[p].length for p in plan.pipes))
    assert plan.stats["ompl_path_cost"] == pytest.approx(plan.cost)   # OMPL's objective agrees
    if cost == "length":
        assert plan.cost == pytest.approx(plan.length_m)
    return plan


@pytest.mark.parametrize("name", BUNDLED)
@pytest.mark.parametrize("cost", ["default", "length"])
def test_bundled_every_pair(robot, name, cost):
    net = load_network(name)
    found = 0
    for start, goal in itertools.permutations(net.nodes, 2):
        found += assert_same_optimum(net, robot, start, goal, cost) is not None
    assert found > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", EPANET)
def test_epanet_sampled_pairs_long_reach(long_reach, name):
    net = load_epanet_network(name)
    rng = np.random.default_rng(5)
    ids = list(net.nodes)
    feasible = 0
    for start in rng.choice(ids, 3, replace=False).tolist():
        goals = reachable_goals(net, long_reach, start, 2) + rng.choice(ids, 1).tolist()
        for goal in goals:
            if goal == start:
                continue
            feasible += assert_same_optimum(net, long_reach, start, goal) is not None
    assert feasible > 0


@pytest.mark.parametrize("name", ["Net1", "Net3"])
def test_epanet_default_robot_agrees_with_the_reference(robot, name):
    # the paper's device has a 5 m tail: on water mains the reference finds no route either
    net = load_epanet_network(name)
    ids = list(net.nodes)
    for start, goal in [(ids[0], ids[-1]), (ids[1], ids[len(ids) // 2])]:
        assert assert_same_optimum(net, robot, start, goal) is None


def test_the_maze_route_of_the_paper(robot):
    # Fig. 9: four 45 deg right turns in all; J1..J7 chain, right at J2, J4, J7 to GOAL
    plan = plan_route(load_network("maze2d"), robot, "IN", "GOAL")
    assert plan.nodes == ("IN", "J1", "J2", "J3", "J4", "J5", "J6", "J7", "GOAL")
    assert [d.junction for d in plan.steers] == ["J2", "J4", "J7"]
    for d in plan.steers:
        assert d.turn_deg == pytest.approx(45.0) and not d.brace
        assert d.tip_direction == pytest.approx((np.sqrt(0.5), 0.0, np.sqrt(0.5)), abs=1e-6)  # right
    distances = [d.distance_m for d in plan.steers]
    assert distances == pytest.approx([0.3, 0.6, 1.05])
    assert all(p1 < p2 for p1, p2 in zip([d.growth_pressure_pa for d in plan.decisions],
                                         [d.growth_pressure_pa for d in plan.decisions][1:]))
    assert plan.decisions == plan.steers     # the straight passes are no change of heading


@pytest.mark.parametrize("body", ["default", "stiff_roll"])
def test_the_anti_gravity_branch_braces_and_steers_up(robot, body):
    # the paper braced (Fig. 10); the model braces only where the unbraced body, vented
    # for the up steer, would roll out of tolerance: the default body (0.004 N*m/rad
    # vented) does, one of 1.0 N*m/rad (0.02 vented > m c g sin 45 = 0.0081) does not
    robot = robot.with_(roll_stiffness=1.0) if body == "stiff_roll" else robot
    plan = plan_route(load_network("antigravity"), robot, "IN", "UP_END")
    (d,) = plan.steers
    assert (d.junction, d.from_pipe, d.to_pipe, d.brace) == ("ELBOW", "FEED", "UP", body == "default")
    assert d.tip_direction == pytest.approx((0.0, np.sqrt(0.5), np.sqrt(0.5)), abs=1e-6)
    assert d.ik_status.startswith("reachable")
    # the pressure to grow through the elbow: capstan over its 45 deg turn (mu 0.3)
    assert d.growth_pressure_pa == pytest.approx(
        growth_pressure(robot, tail_tension(robot, np.pi / 4)), rel=1e-6)
    assert d.distance_m == pytest.approx(0.3)


def test_without_a_brace_the_anti_gravity_branch_is_refused_with_the_reason(robot):
    # the brace disabled in the robot model (its reach the shell's 44 mm): the vented up
    # steer cannot be braced in the 53 mm pipe, so no route (a mission stops before moving)
    no_brace = robot.with_(brace_diameter=robot.outer_diameter)
    with pytest.raises(vineplan.InfeasibleRouteError, match="brace needed to steer FEED->UP"):
        plan_route(load_network("antigravity"), no_brace, "IN", "UP_END")
    assert plan_route(load_network("antigravity"), no_brace, "IN", "STRAIGHT_END").braces == 0


def test_grid_network_against_the_reference(long_reach):
    from vineplan.network.generators import grid_network

    net = grid_network(6, 7, diameter=0.1)
    for goal in ("n5_6", "n3_2", "n0_6"):
        assert assert_same_optimum(net, long_reach, "n0_0", goal) is not None
        assert assert_same_optimum(net, long_reach, "n2_3", goal, "length") is not None


@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from([0.040, 0.053, 0.1]), min_size=17, max_size=17),
       st.integers(0, 11), st.integers(0, 11), st.sampled_from(["default", "length"]))
def test_random_grids_against_the_reference(robot, diameters, a, b, cost):
    from vineplan.network.generators import grid_network

    base = grid_network(3, 4)
    net = PipeNetwork("random-grid", base.nodes.values(),
                      [Pipe(p.id, p.start, p.end, (), d, p.length)
                       for p, d in zip(base.pipes.values(), diameters)])
    ids = list(net.nodes)
    if a != b:
        assert_same_optimum(net, robot.with_(tail_length=0.9), ids[a], ids[b], cost)
