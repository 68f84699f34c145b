"""solve_ik(..., braced=False): the target met in the pipe's frame after the roll it causes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vineplan import kinematics, statics
from vineplan.ik import solve_ik
from vineplan.robot import load_robot
from vineplan.tolerances import tol

ROBOT = load_robot()
DEG = math.radians


@pytest.mark.parametrize("k_roll", [0.2, 0.02, 0.01])
def test_sideways_target_is_met_in_the_pipes_frame(backend, k_roll):
    robot = ROBOT.with_(roll_stiffness=k_roll)
    target = kinematics.tip_direction(0.0, DEG(45))
    sol = solve_ik(robot, target, backend=backend, braced=False)
    assert sol.reachable and "roll" not in sol.limiting
    roll = statics.roll_equilibrium(robot, sol.theta, sol.beta).roll
    assert sol.roll == pytest.approx(roll, abs=10 * tol.angle)
    achieved = statics.roll_rotate(roll, kinematics.tip_direction(sol.theta, sol.beta))
    assert kinematics.angle_between(achieved, target) <= 10 * tol.angle
    assert sol.roll < 0  # a right steer rolls the right side down ...
    assert sol.theta < 0  # ... so the command aims a little up to compensate
    braced = solve_ik(robot, target, backend=backend)
    assert braced.roll == 0.0 and braced.theta == pytest.approx(0.0, abs=1e-6)


def test_stiff_body_changes_little(backend):
    target = kinematics.tip_direction(0.0, DEG(45))
    sol = solve_ik(ROBOT, target, backend=backend, braced=False)
    assert math.degrees(sol.roll) == pytest.approx(-2.33, abs=0.02)


def test_roll_that_turns_the_body_over_is_reported(backend):
    # an up steer on a body softer than the tip's gravity moment: it falls over sideways
    soft = ROBOT.with_(roll_stiffness=0.001)
    sol = solve_ik(soft, kinematics.tip_direction(DEG(-40), 0.0), backend=backend, braced=False)
    assert not sol.reachable
    assert "roll" in sol.limiting
    assert solve_ik(soft, kinematics.tip_direction(DEG(-40), 0.0), backend=backend).reachable


def test_braced_default_is_unchanged(backend):
    target = [0.3, 0.2, 1.0]
    a = solve_ik(ROBOT, target, backend=backend)
    b = solve_ik(ROBOT, target, backend=backend, braced=True)
    assert a.theta == b.theta and a.beta == b.beta and a.roll == 0.0
    assert np.allclose(a.direction, b.direction)


def test_warm_started_unbraced_sweep_matches_cold(backend):
    robot = ROBOT.with_(roll_stiffness=0.02)
    warm = None
    for deg in (20.0, 30.0, 40.0):
        target = kinematics.tip_direction(DEG(-10), DEG(deg))
        warm = solve_ik(robot, target, backend=backend, braced=False, warm_start=warm)
        cold = solve_ik(robot, target, backend=backend, braced=False)
        assert warm.reachable and cold.reachable
        assert warm.roll == pytest.approx(cold.roll, abs=1e-5)
        assert warm.theta == pytest.approx(cold.theta, abs=1e-5)
