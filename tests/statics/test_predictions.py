"""What the model predicts for the paper's experiments (issue 9, "Predictions, not inputs")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vineplan import statics
from vineplan.errors import InvalidInputError
from vineplan.robot import load_robot

ROBOT = load_robot()
DEG3 = math.radians(3.0)


def test_joint_stiffness_is_clear_of_the_tips_gravity_moment():
    # issue: 0.012 N*m/rad nearly equalled m c g = 0.0115; the upright vertical tip needs k > m c g
    m_g = statics.gravity_moment(ROBOT) * statics.STANDARD_GRAVITY
    assert m_g == pytest.approx(0.0115, abs=1e-4)
    assert ROBOT.joint_stiffness > 2 * m_g
    # and below what the stall tension can bend to the joint limit (docs/robot_model.md)
    # (the pulling tendon's arm as the rims close: sqrt(h^2 + r^2) = 22.3 mm)
    arm = math.hypot(ROBOT.h, ROBOT.r)
    assert statics.tendon_moment_arm(ROBOT, ROBOT.joint_limit - 0.05) == pytest.approx(arm, rel=5e-3)
    upper = (statics.predicted_blocked_force(ROBOT) * arm + m_g * math.sin(ROBOT.joint_limit)) / ROBOT.joint_limit
    assert upper == pytest.approx(0.19, abs=0.005)
    assert ROBOT.joint_stiffness < upper
    assert "calibrated" not in ROBOT.provenance["joint_stiffness"]  # estimated, not fitted


@pytest.mark.parametrize(("axis", "measured_deg", "error_percent"),
                         [("up", 51.7, 1.547), ("right", 56.0, -6.25), ("left", 56.0, -6.25)])
def test_max_steerable_angle_is_computed_and_compared(axis, measured_deg, error_percent):
    lim = statics.max_steerable_angle(ROBOT, axis)
    assert lim.measured == pytest.approx(math.radians(measured_deg))
    # device vertical: the stall tension beats stiffness well before the rigid sections touch
    assert lim.limiting == "joint"
    assert math.degrees(lim.angle) == pytest.approx(52.5, abs=1e-6)
    assert lim.error_percent == pytest.approx(error_percent, abs=1e-2)


def test_max_steerable_angle_becomes_torque_limited_for_a_stiff_joint():
    stiff = ROBOT.with_(joint_stiffness=0.5)
    lim = statics.max_steerable_angle(stiff, "right")
    assert lim.limiting == "torque"
    assert 0 < lim.angle < ROBOT.joint_limit
    # at the limit the tendon's torque balances the spring and gravity along the axis
    f = statics.holding_tensions(stiff, 0, statics.tension_limit(stiff, 1.0))
    res = statics.equilibrium_residual(stiff, 0.0, lim.angle, f, statics.VERTICAL_GRAVITY)
    assert res[1] == pytest.approx(0.0, abs=1e-9)


def test_unknown_axis():
    with pytest.raises(InvalidInputError, match="axis"):
        statics.max_steerable_angle(ROBOT, "down")


@pytest.mark.parametrize("motor", [0, 1, 2])
def test_blocked_force_experiment_predicts_all_three_components(motor):
    bf = statics.blocked_force_experiment(ROBOT, motor)
    # z: the tendon force at stall, 13.0 N*mm / r_m; holds by construction (r_m from 7.40 N)
    assert bf.force[2] == pytest.approx(7.40, rel=1e-4)
    # x, y: the clamped straight tendon runs along the axis, no lateral component; the
    # paper's 0.650 / 0.640 N (a 7 deg inclination) are not in the model's geometry
    np.testing.assert_allclose(bf.force[:2], [0.0, 0.0], atol=1e-9)
    assert bf.inclination == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(bf.measured, [0.650, 0.640, 7.40])
    measured_inclination = math.degrees(math.atan(math.hypot(0.650, 0.640) / 7.40))
    assert measured_inclination == pytest.approx(7.0, abs=0.1)
    # raw reading: F_e = G + F_t, the tip's weight along the axis
    assert bf.raw_force[2] - bf.force[2] == pytest.approx(ROBOT.tip_mass * statics.STANDARD_GRAVITY)
    # the clamp's reaction moment: F r on the tendon's axis
    assert np.linalg.norm(bf.reaction_moment) == pytest.approx(7.40 * ROBOT.r, rel=1e-4)


def test_free_tip_wall_force_is_a_separate_prediction():
    # F r / r_eff = 7.40 * 20 / 88.3 = 1.68 N, minus what the idle tendons' holding tension costs
    f = statics.free_tip_wall_force(ROBOT, 0)
    expected = (7.40 - ROBOT.min_tension) * ROBOT.r / ROBOT.r_eff
    assert f == pytest.approx(expected, rel=1e-3)
    assert f < statics.blocked_force_experiment(ROBOT).force[2] / 4


def test_payload_limit_holds_on_the_whole_up_axis():
    m = statics.payload_limit(ROBOT)
    assert 0.05 < m < 0.2
    f = statics.holding_tensions(ROBOT, 2, statics.tension_limit(ROBOT))
    # (up to 3 deg from the limit: there the rims pinch the up tendon and hold the pose)
    poses = np.linspace(-(ROBOT.joint_limit - DEG3), 0.0, 201)
    worst = max(statics.equilibrium_residual(ROBOT, t, 0.0, f, payload=m)[0] for t in poses)
    # the up tendon just holds at the worst pose (to the two grids' difference, 1e-5 N*m
    # against 0.1 N*m of tendon torque)
    assert worst == pytest.approx(0.0, abs=1e-5)
    heavier = max(statics.equilibrium_residual(ROBOT, t, 0.0, f, payload=1.05 * m)[0] for t in poses)
    assert heavier > 0


@pytest.mark.parametrize(("k", "held"), [(0.03, True), (0.06, True), (0.08, False)])
def test_stiffness_upper_bound_from_the_boundary_sweep(k, held):
    """The paper swept the workspace edge with the device vertical, at stall. The hardest
    point lies between two tendons (azimuth 45 deg, tilt 52.5 deg): the tendons hold it
    only for k below about 0.068 N*m/rad (docs/robot_model.md)."""
    from vineplan.ik import solve_ik
    from vineplan.kinematics import clip_to_joint_cone, tip_direction

    theta, beta = clip_to_joint_cone(ROBOT, -ROBOT.joint_limit, ROBOT.joint_limit)
    robot = ROBOT.with_(joint_stiffness=k, torque_derating=1.0)
    sol = solve_ik(robot, tip_direction(theta, beta), gravity=statics.VERTICAL_GRAVITY)
    assert sol.reachable == held
    if not held:
        assert "torque" in sol.limiting
