"""Statics of the tip section and growth (paper Sec. IV-B)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vineplan import growth, kinematics, statics
from vineplan.errors import InvalidInputError
from vineplan.robot import load_robot

ROBOT = load_robot()
Q = ROBOT.joint_limit


def test_blocked_force_from_stall_torque_is_the_papers():
    # paper: 7.40 N peak along z at 13.0 N*mm stall torque, tau_m = r_m F_t
    assert statics.predicted_blocked_force(ROBOT) == pytest.approx(7.40, rel=1e-4)
    assert statics.motor_torques(ROBOT, [7.40, 0, 0])[0] == pytest.approx(13.0e-3, rel=1e-4)


@given(st.floats(0.0, Q))
def test_planar_moment_arm_is_dl_dq_and_matches_the_3d_jacobian(q):
    eps = 1e-7
    fd = (kinematics.tendon_shortening(ROBOT, 0.0, q + eps)[0]
          - kinematics.tendon_shortening(ROBOT, 0.0, q - eps)[0]) / (2 * eps)
    arm = statics.tendon_moment_arm(ROBOT, q)
    assert arm == pytest.approx(fd, abs=1e-8)
    # the rigid-path arm h sin(q/2) + r cos(q/2), times span / length (the pinch's share)
    span = 2 * (ROBOT.h * math.cos(q / 2) - ROBOT.r * math.sin(q / 2))
    rigid = ROBOT.h * math.sin(q / 2) + ROBOT.r * math.cos(q / 2)
    assert arm == pytest.approx(rigid * span / math.hypot(span, kinematics.TENDON_PINCH), abs=1e-12)
    assert -kinematics.tendon_jacobian(ROBOT, -q, 0.0)[2, 0] == pytest.approx(arm, abs=1e-15)
    assert -kinematics.tendon_jacobian(ROBOT, 0.0, -q)[1, 1] == pytest.approx(arm, abs=1e-15)


def test_tension_limit_applies_the_derating():
    assert statics.tension_limit(ROBOT) == pytest.approx(0.8 * 7.40, rel=1e-4)
    assert statics.tension_limit(ROBOT, derating=1.0) == pytest.approx(statics.predicted_blocked_force(ROBOT))
    for bad in (0.0, 1.2, -0.1):
        with pytest.raises(InvalidInputError, match="derating"):
            statics.tension_limit(ROBOT, derating=bad)


def test_propulsive_force_at_5_5_kpa():
    # F_p = P_b A_b / 2 = 5500 * pi * 0.025^2 / 2
    assert statics.propulsive_force(ROBOT) == pytest.approx(5500 * math.pi * 0.025**2 / 2)
    assert statics.propulsive_force(ROBOT) == pytest.approx(5.40, abs=0.005)
    assert statics.propulsive_force(ROBOT, 11000.0) == pytest.approx(2 * statics.propulsive_force(ROBOT))
    with pytest.raises(InvalidInputError, match="pressure"):
        statics.propulsive_force(ROBOT, float("nan"))


@given(st.floats(-Q, Q), st.floats(-Q, Q))
def test_tendon_torque_is_virtual_work(theta, beta):
    """J^T F equals -dV/dq of the tendon potential F . s(q) (finite differences)."""
    f = np.array([1.3, 0.2, 2.1])
    eps = 1e-6

    def work(t, b):
        return f @ kinematics.tendon_shortening(ROBOT, t, b)

    fd = [(work(theta + eps, beta) - work(theta - eps, beta)) / (2 * eps),
          (work(theta, beta + eps) - work(theta, beta - eps)) / (2 * eps)]
    np.testing.assert_allclose(statics.tendon_torque(ROBOT, theta, beta, f), fd, atol=1e-9)


@given(st.floats(-Q, Q), st.floats(-Q, Q), st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10))
def test_gravity_torque_is_minus_gradient_of_potential(theta, beta, gx, gy, gz):
    g = np.array([gx, gy, gz])
    m = statics.gravity_moment(ROBOT, payload=0.05)
    eps = 1e-6

    def potential(t, b):
        return -m * g @ kinematics.tip_direction(t, b)

    fd = [-(potential(theta + eps, beta) - potential(theta - eps, beta)) / (2 * eps),
          -(potential(theta, beta + eps) - potential(theta, beta - eps)) / (2 * eps)]
    np.testing.assert_allclose(statics.gravity_torque(ROBOT, theta, beta, g, payload=0.05), fd, atol=1e-9)


def test_horizontal_gravity_pulls_the_tip_down():
    q_theta, q_beta = statics.gravity_torque(ROBOT, 0.0, 0.0)
    assert q_theta > 0  # theta > 0 is down
    assert q_beta == pytest.approx(0.0)
    # hand value: m c g
    assert q_theta == pytest.approx(0.030 * 0.03908 * statics.STANDARD_GRAVITY)


def test_vertical_device_feels_no_gravity_torque_when_straight():
    np.testing.assert_allclose(statics.gravity_torque(ROBOT, 0.0, 0.0, [0, 0, -9.81]), [0, 0], atol=1e-15)


def test_passive_droop_equilibrium_without_tendons():
    """With no tension the horizontal tip settles where gravity balances the joint stiffness."""
    from scipy.optimize import brentq

    theta = brentq(lambda t: statics.equilibrium_residual(ROBOT, t, 0.0, np.zeros(3))[0], 0.0, math.pi / 2)
    assert 0 < theta < Q  # the default robot droops, but not to the joint limit
    # k theta = m c g cos(theta): 0.03 theta = 0.0115 cos(theta) -> 20.6 deg
    m_g = ROBOT.tip_mass * ROBOT.com_distance * statics.STANDARD_GRAVITY
    assert ROBOT.joint_stiffness * theta == pytest.approx(m_g * math.cos(theta), rel=1e-9)
    assert math.degrees(theta) == pytest.approx(20.6, abs=0.1)


def test_lifting_needs_the_up_tendon():
    # holding the tip straight against gravity: F2 * r = m c g (r less the pinch's share)
    f2 = statics.gravity_torque(ROBOT, 0.0, 0.0)[0] / -kinematics.tendon_jacobian(ROBOT, 0.0, 0.0)[2, 0]
    res = statics.equilibrium_residual(ROBOT, 0.0, 0.0, [0.0, 0.0, f2])
    np.testing.assert_allclose(res, [0, 0], atol=1e-15)


def test_stiffness_torque_restores():
    np.testing.assert_allclose(statics.stiffness_torque(ROBOT, 0.2, -0.1), [-0.03 * 0.2, 0.03 * 0.1])


@pytest.mark.parametrize("bad", [[0, 0], [np.nan, 0, 0], "down"])
def test_bad_gravity(bad):
    with pytest.raises(InvalidInputError, match="gravity"):
        statics.validate_gravity(bad)


# ---------------------------------------------------------------- growth
def test_capstan_tail_tension():
    assert growth.tail_tension(ROBOT, 0.0) == pytest.approx(ROBOT.tail_base_tension)
    assert growth.tail_tension(ROBOT, math.pi, friction=0.5) == pytest.approx(0.3 * math.exp(0.5 * math.pi))
    with pytest.raises(InvalidInputError, match="total_turn"):
        growth.tail_tension(ROBOT, -1.0)


def test_growth_pressure_inverts_the_propulsive_force():
    p = growth.growth_pressure(ROBOT, 2.0)
    assert statics.propulsive_force(ROBOT, p - ROBOT.yield_pressure) == pytest.approx(2.0)


def test_max_total_turn_reaches_max_pressure():
    turn = growth.max_total_turn(ROBOT)
    assert growth.growth_pressure(ROBOT, growth.tail_tension(ROBOT, turn)) == pytest.approx(ROBOT.max_pressure)
