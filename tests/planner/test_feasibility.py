"""Transition and route feasibility rules (vineplan.feasibility)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.planner.planner_helpers import star, turn_direction
from vineplan import feasibility as fz
from vineplan.growth import growth_pressure, max_total_turn, tail_tension
from vineplan.network import Node, Pipe, PipeNetwork


def from_feed(network, robot):
    """{outgoing pipe id: transition row} for the transitions out of the feed pipe F."""
    pipes = fz.pipe_table(network, robot)
    table = fz.transition_table(network, robot, pipes)
    rows = {pipes.ids[int(table.dst[i]) // 2]: i for i in range(len(table)) if table.src[i] == 0}
    return table, pipes, rows


def test_straight_on_is_passive_and_a_45_deg_branch_is_an_active_level_steer(robot):
    net = star({"S": (turn_direction(0), 0.053), "L": (turn_direction(45), 0.053)})
    table, _, rows = from_feed(net, robot)
    s, left = rows["PS"], rows["PL"]
    assert table.kind[s] == fz.PASSIVE and table.blocked[s] == fz.OK
    assert table.kind[left] == fz.ACTIVE and not table.brace[left]
    # left is -x in frame {2} (x is the robot's right)
    np.testing.assert_allclose(table.direction[left], [-math.sqrt(0.5), 0.0, math.sqrt(0.5)], atol=1e-12)
    assert math.degrees(table.beta[left]) == pytest.approx(-45.0)


def test_up_branch_needs_the_brace_and_steers_up(robot):
    # an up steer is made vented (the paper's anti-gravity sequence, steer_pressure), and
    # the vented body (0.02 x 0.2 = 0.004 N*m/rad) cannot hold the inverted pendulum of a
    # 45 deg up steer (m c g sin 45 = 0.0081 N*m/rad): it needs the brace
    net = star({"S": (turn_direction(0), 0.053), "U": (turn_direction(45, "up"), 0.053)})
    table, _, rows = from_feed(net, robot)
    up = rows["PU"]
    assert table.brace[up] and table.blocked[up] == fz.OK
    assert math.degrees(table.theta[up]) == pytest.approx(-45.0)  # theta < 0 is up
    assert table.direction[up][1] == pytest.approx(math.sqrt(0.5))
    assert fz.steer_vented(table.theta[up]) and fz.steer_pressure(robot, table.theta[up]) == 0.0


def test_up_branch_on_a_body_stiff_enough_vented_needs_no_brace(robot):
    # the brace follows from the roll, not from the direction: a body whose vented
    # stiffness (0.02 x 1.0 N*m/rad) holds the 45 deg inverted pendulum steers up unbraced
    stiff = robot.with_(roll_stiffness=1.0)
    net = star({"S": (turn_direction(0), 0.053), "U": (turn_direction(45, "up"), 0.053)})
    table, _, rows = from_feed(net, stiff)
    up = rows["PU"]
    assert not table.brace[up] and table.blocked[up] == fz.OK


def test_level_steers_are_made_at_the_operating_pressure(robot):
    # the maze's turns were steered pressurised and unbraced (paper Sec. VII-B)
    assert not fz.steer_vented(0.0) and fz.steer_pressure(robot, 0.0) == robot.operating_pressure
    np.testing.assert_array_equal(fz.steer_vented(np.array([-0.5, 0.0, 0.3])), [True, False, False])


def test_brace_impossible_in_a_pipe_wider_than_its_reach(robot):
    net = star({"S": (turn_direction(0), 0.1), "U": (turn_direction(45, "up"), 0.1)},
               feed_diameter=0.1)
    table, pipes, rows = from_feed(net, robot)
    up = rows["PU"]
    assert table.blocked[up] == fz.R_BRACE
    assert fz.transition_reason(robot, table, pipes, up) == \
        "brace needed to steer F->PU but F is 100 mm > brace reach 61 mm"


def test_down_branches_gravity_takes_the_nearest_and_straight_on_is_held(soft_joint):
    net = star({"S": (turn_direction(0), 0.053), "D": (turn_direction(30, "down"), 0.053),
                "E": (turn_direction(60, "down"), 0.053)})
    table, _, rows = from_feed(net, soft_joint)
    assert table.kind[rows["PD"]] == fz.PASSIVE          # the ~41 deg droop is nearest D
    assert table.blocked[rows["PE"]] == fz.R_SELECT       # steered to the droop it is D again
    s = rows["PS"]                                        # straight on: hold the tip up
    assert table.kind[s] == fz.ACTIVE and table.theta[s] == 0.0 and not table.brace[s]


def test_a_down_steer_beyond_the_droop_holds_the_droop(robot):
    g = np.array([[0.0, -9.80665, 0.0]])
    target = np.array([[0.0, -math.sin(math.radians(60)), math.cos(math.radians(60))]])
    theta, beta, reached, residual = fz.steer_command(robot, target, g)
    assert not reached[0] and 0 < theta[0] < robot.joint_limit
    assert math.degrees(residual[0]) == pytest.approx(60 - math.degrees(theta[0]))
    # at the commanded droop, gravity and stiffness balance (no down tendon)
    assert fz.droop_ok(robot, theta, beta, g.T)[0]
    assert not fz.droop_ok(robot, theta + 0.01, beta, g.T)[0]


def test_sharp_turns_need_compliance_and_the_geometry_check(robot):
    net = star({"S": (turn_direction(0), 0.053), "T": (turn_direction(90), 0.053),
                "X": (turn_direction(130), 0.053)})
    table, pipes, rows = from_feed(net, robot)
    t, x = rows["PT"], rows["PX"]
    assert table.kind[t] == fz.COMPLIANT and table.blocked[t] == fz.OK
    assert table.keys[table.geometry_key[t]] == (90, 53, 53, 0)  # junction fit (a sharp tee) to check
    assert table.blocked[x] == fz.R_WORKSPACE
    assert fz.transition_reason(robot, table, pipes, x) == \
        "130 deg turn F->PX exceeds 52.5 deg + compliance 52.5 deg"
    # the compliant steer points the tip to the workspace edge toward the branch
    assert math.degrees(abs(table.beta[t])) == pytest.approx(52.5)


def test_wide_pipes_skip_the_geometry_search(robot):
    net = star({"S": (turn_direction(0), 0.1), "T": (turn_direction(90), 0.1)}, feed_diameter=0.1)
    table, _, rows = from_feed(net, robot)
    assert table.geometry_key[rows["PT"]] == -1 and table.blocked[rows["PT"]] == fz.OK


def test_elbow_is_passive_within_conformance_and_a_steer_beyond(robot):
    # beyond the passive conformance the wall no longer bends the tip: it must be steered,
    # and 120 deg is beyond the workspace plus the proximal joint's compliance too
    for deg, kind, code in ((90, fz.PASSIVE, fz.OK), (120, fz.ACTIVE, fz.R_WORKSPACE)):
        net = star({"B": (turn_direction(deg), 0.053)})
        table, pipes, rows = from_feed(net, robot)
        b = rows["PB"]
        assert table.kind[b] == kind and table.blocked[b] == code
    assert fz.transition_reason(robot, table, pipes, b) == \
        "120 deg turn F->PB exceeds 52.5 deg + compliance 52.5 deg"


def test_narrow_pipe_cannot_be_entered(robot):
    net = star({"S": (turn_direction(0), 0.040)})
    pipes = fz.pipe_table(net, robot)
    i = pipes.ids.index("PS")
    assert pipes.blocked[i] == fz.P_NARROW
    assert fz.pipe_reason(robot, pipes, i) == "40 mm < device 44 mm"
    assert fz.pipe_reason(robot, pipes, pipes.ids.index("F")) is None


def test_internal_bends_count_and_block(robot):
    net = PipeNetwork("bends", [Node("a", [0, 0, 0]), Node("b", [0.2, 0.2, 0])],
                      [Pipe("p", "a", "b", [[0.2, 0.0, 0.0]], 0.053),
                       Pipe("q", "b", "a", [[0.1, 0.3, 0.0], [0.05, 0.0, 0.0]], 0.053)])
    pipes = fz.pipe_table(net, robot)
    assert pipes.internal_turn[0] == pytest.approx(math.pi / 2)
    assert pipes.blocked[0] == fz.OK
    assert pipes.max_bend[1] > fz.passive_limit(robot)
    assert pipes.blocked[1] == fz.P_BEND


def test_route_tension_uses_the_growth_model(robot):
    exponent = 0.3 * math.pi
    tension, pressure = fz.route_tension(robot, exponent)
    assert tension == pytest.approx(tail_tension(robot, math.pi))  # mu = 0.3 default
    assert pressure == pytest.approx(growth_pressure(robot, tension))
    assert fz.route_limits(robot) == (robot.tail_length, pytest.approx(
        max_total_turn(robot) * robot.wall_friction))


def test_route_reasons_name_the_limits(robot):
    assert fz.route_reasons(robot, 1.0, 0.1) == []
    why = fz.route_reasons(robot, 7.2, 10.0)
    assert why[0] == "route length 7.2 m > tail length 5 m"
    assert why[1].startswith("growth pressure") and "> max pressure 15 kPa" in why[1]


def test_heading_skips_a_zero_length_first_segment(robot):
    net = PipeNetwork("dup", [Node("a", [0, 0, 0]), Node("b", [0.3, 0, 0]), Node("c", [0.3, 0.3, 0])],
                      [Pipe("p", "a", "b", [[0.0, 0.0, 0.0]], 0.053),
                       Pipe("q", "b", "c", [[0.3, 0.0, 0.0], [0.3, 0.1, 0.0]], 0.053)])
    table = fz.transition_table(net, robot)
    turns = {(int(s), int(d)): math.degrees(a) for s, d, a in zip(table.src, table.dst, table.turn)}
    assert turns[(0, 2)] == pytest.approx(90.0)   # p a->b, then q b->c: a 90 deg elbow


def test_an_89_91_deg_tee_is_steered_both_ways(robot):
    net = star({"A": (turn_direction(89), 0.053), "B": (turn_direction(91, "right"), 0.053)})
    table, _, rows = from_feed(net, robot)
    assert {int(table.kind[rows[p]]) for p in ("PA", "PB")} == {fz.COMPLIANT}
    assert all(table.blocked[rows[p]] == fz.OK for p in ("PA", "PB"))


def test_a_30_deg_rising_branch_is_a_braced_steer_not_a_passive_pass(soft_joint):
    # the unsteered tip droops ~41 deg and goes toward the level 45 deg branch instead;
    # the up steer, made vented, needs the brace
    net = star({"U": (turn_direction(30, "up"), 0.053), "L": (turn_direction(45), 0.053)})
    table, _, rows = from_feed(net, soft_joint)
    assert table.kind[rows["PL"]] == fz.PASSIVE
    assert table.kind[rows["PU"]] == fz.ACTIVE and table.brace[rows["PU"]]


def test_a_downward_branch_from_a_wide_pipe_needs_no_brace(soft_joint):
    # 100 mm > 61 mm brace reach. Alone, the 30 deg down branch is where the drooping tip
    # goes by itself; beside a 50 deg one (both near the ~41 deg droop) it is a steer that
    # gravity does, the tendons only holding the tip back: no brace either way
    alone = star({"S": (turn_direction(0), 0.1), "D": (turn_direction(30, "down"), 0.1)},
                 feed_diameter=0.1)
    table, _, rows = from_feed(alone, soft_joint)
    assert table.kind[rows["PD"]] == fz.PASSIVE and not table.brace[rows["PD"]]
    both = star({"S": (turn_direction(0), 0.1), "D": (turn_direction(30, "down"), 0.1),
                 "E": (turn_direction(50, "down"), 0.1)}, feed_diameter=0.1)
    table, _, rows = from_feed(both, soft_joint)
    d = rows["PD"]
    assert table.kind[d] == fz.ACTIVE and table.blocked[d] == fz.OK and not table.brace[d]
    assert math.degrees(table.theta[d]) == pytest.approx(30.0)


def test_in_a_vertical_riser_nothing_steers_toward_world_minus_y(robot):
    # roll reference of a vertical heading: {2}'s y is world +y; no tendon pulls to -y and
    # gravity is along the axis, so that branch cannot be selected; +y is a steer up that
    # needs no brace: gravity along the axis puts no roll torque on the body
    s2 = math.sqrt(0.5)
    net = star({"S": ((0.0, 0.0, 1.0), 0.053), "M": ((0.0, -s2, s2), 0.053),
                "P": ((0.0, s2, s2), 0.053)}, feed=(0.0, 0.0, -1.0))
    table, pipes, rows = from_feed(net, robot)
    assert table.kind[rows["PS"]] == fz.PASSIVE
    assert table.blocked[rows["PM"]] == fz.R_SELECT
    assert "toward PM (45 deg turn from F) would not clearly enter it" in fz.transition_reason(robot, table, pipes, rows["PM"])
    assert table.blocked[rows["PP"]] == fz.OK and not table.brace[rows["PP"]]


def test_the_workspace_is_the_joint_cone_not_a_box(robot):
    # 40 deg up and 40 deg right: inside the old box (|theta|, |beta| <= 52.5) but tilted
    # acos(cos 40 cos 40) = 54.1 deg, beyond the cone: steered to the cone's edge
    t, b = math.radians(-40.0), math.radians(40.0)
    target = np.array([[math.sin(b) * math.cos(t), -math.sin(t), math.cos(b) * math.cos(t)]])
    theta, beta, reached, residual = fz.steer_command(robot, target, np.array([[0.0, -9.80665, 0.0]]))
    assert not reached[0]
    tilt = math.acos(math.cos(theta[0]) * math.cos(beta[0]))
    assert tilt == pytest.approx(robot.joint_limit)
    assert math.degrees(residual[0]) == pytest.approx(54.06 - 52.5, abs=0.05)
