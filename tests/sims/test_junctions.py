"""Junctions: the steered tip takes the branch it points into, the unsteered tip goes
straight on; the paper's maze and anti-gravity sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vineplan import port as P

from tests.sims.conftest import grow_to, keep_alive, play, script, without

MAZE_JUNCTIONS = [f"J{k}" for k in range(1, 8)]


def _incoming(maze, junction):
    """The chain pipe arriving at ``junction`` and the node it comes from."""
    k = int(junction[1:])
    pipe = f"M{k}"
    return pipe, maze.other_end(pipe, junction)


def _right_and_straight(maze, junction, incoming):
    """The maze junction's two ways on: (right outlet, straight-on outlet)."""
    h_in = maze.heading_entering(incoming, junction)
    ways = [p for p in maze.pipes_at(junction) if p != incoming]
    turn = {p: float(np.cross(h_in, maze.heading_leaving(p, junction))[2]) for p in ways}
    right = min(ways, key=lambda p: turn[p])           # clockwise seen from above: right
    straight = max(ways, key=lambda p: float(h_in @ maze.heading_leaving(p, junction)))
    assert right != straight
    return right, straight


def _approach(make_sim, maze, junction):
    incoming, prev = _incoming(maze, junction)
    sim = make_sim(maze, start=(prev, incoming), start_arc=0.10)
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    grow_to(sim, 0.14)             # 1 cm short of the junction centre
    return sim


@pytest.mark.parametrize("junction", MAZE_JUNCTIONS)
def test_steering_right_enters_the_right_branch(make_sim, maze, junction):
    sim = _approach(make_sim, maze, junction)
    right, _ = _right_and_straight(maze, junction, _incoming(maze, junction)[0])
    sim.send(P.MotorPWM(P.MOTOR_RIGHT, 1.0, 7.0))
    keep_alive(sim, 7.5)
    assert math.degrees(sim.truth().beta) > 40.0      # steered right, about 45 deg
    grow_to(sim, 0.22)
    assert sim.truth().route[-1] == right


@pytest.mark.parametrize("junction", MAZE_JUNCTIONS)
def test_no_steering_goes_straight_on(make_sim, maze, junction):
    sim = _approach(make_sim, maze, junction)
    _, straight = _right_and_straight(maze, junction, _incoming(maze, junction)[0])
    grow_to(sim, 0.22)
    assert sim.truth().route[-1] == straight


def test_a_weak_steer_goes_straight_on(make_sim, maze):
    """Steered only part of the way (the slack barely taken up), the tip is nearer the
    straight way on: the branch taken follows the tip's real direction."""
    sim = _approach(make_sim, maze, "J2")
    sim.send(P.MotorPWM(P.MOTOR_RIGHT, 1.0, 3.5))
    keep_alive(sim, 4.0)
    assert 0.0 < math.degrees(sim.truth().beta) < 22.5
    grow_to(sim, 0.22)
    assert sim.truth().route[-1] == "S2"


def test_the_papers_maze_run_reaches_the_goal(make_sim, maze, robot):
    import vineplan

    plan = vineplan.plan_route(maze, robot, "IN", "GOAL")
    sim = make_sim(maze)
    reports = play(sim, script("maze2d_teleop"))
    tr = sim.truth()
    assert tr.route == plan.pipes
    assert tr.blocked == "dead_end" and tr.arc_m == pytest.approx(1.2, abs=1e-6)
    assert reports and not any(P.Fault.HEARTBEAT_LOST in tm.faults for tm in reports)


def test_the_maze_unsteered_ends_in_the_first_straight_dead_end(make_sim, maze):
    sim = make_sim(maze)
    play(sim, without(script("maze2d_teleop"), P.MotorPWM))
    tr = sim.truth()
    assert tr.route == ("M1", "M2", "S2") and tr.blocked == "dead_end"


def test_the_papers_braced_sequence_climbs_the_upward_branch(make_sim, antigravity):
    sim = make_sim(antigravity)
    reports = play(sim, script("antigravity_brace"))
    tr = sim.truth()
    assert tr.route == ("FEED", "UP")
    assert tr.tip_position[2] > 0.2                      # up the 45 deg branch
    assert abs(tr.roll) < 1e-9                           # the brace held the roll
    assert any(tm.brace is P.BraceState.EXTENDED for tm in reports)


def test_steering_up_without_the_brace_rolls_and_misses_the_branch(make_sim, antigravity):
    sim = make_sim(antigravity)
    reports = play(sim, without(script("antigravity_brace"), P.Brace))
    tr = sim.truth()
    assert tr.route[:2] == ("FEED", "STRAIGHT")
    assert abs(math.degrees(tr.roll)) > 45.0
    # the IMU saw it: the tip's up axis (z of {imu}) no longer points up
    q = reports[-1].imu.orientation
    w, x, y, z = q
    up_z = 1 - 2 * (x * x + y * y)                       # world z of {imu} z
    assert up_z < math.cos(math.radians(45.0))
