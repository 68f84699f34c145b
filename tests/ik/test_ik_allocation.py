"""vineplan.allocation: the closed-form second level of the IK objective."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

import vineplan
from vineplan.allocation import least_effort_tensions, tension_candidates
from vineplan.ik import active_limits
from vineplan.kinematics import clip_to_joint_cone, tendon_jacobian, tip_direction
from vineplan.statics import gravity_torque, stiffness_torque, tension_limit

ROBOT = vineplan.load_robot()
LIM = ROBOT.joint_limit
F_MAX = tension_limit(ROBOT)
P = ROBOT.antagonist_pretension
M = ROBOT.min_tension
angles = st.floats(-LIM, LIM, allow_nan=False)


def excess_product(f):
    """The antagonist rule's left side, (F0 - m)(F1 - m) <= (P - m)^2."""
    return (f[0] - M) * (f[1] - M)


def needed_torque(theta, beta, payload=0.0):
    return -(gravity_torque(ROBOT, theta, beta, None, payload) + stiffness_torque(ROBOT, theta, beta))


def brute_force(jac, torque):
    """The same problem by SLSQP from many starts: min |F|^2, J^T F = torque, bounds, rule."""
    best = None
    rng = np.random.default_rng(0)
    for f0 in rng.uniform(M, F_MAX, size=(12, 3)):
        res = minimize(lambda f: f @ f, f0, jac=lambda f: 2 * f, method="SLSQP",
                       bounds=[(M, F_MAX)] * 3,
                       constraints=[{"type": "eq", "fun": lambda f: jac.T @ f - torque},
                                    {"type": "ineq", "fun": lambda f: (P - M) ** 2 - excess_product(f)}],
                       options={"ftol": 1e-14, "maxiter": 500})
        ok = (res.success and np.max(np.abs(jac.T @ res.x - torque)) < 1e-9
              and excess_product(res.x) <= (P - M) ** 2 + 1e-9 and np.all(res.x >= M - 1e-12))
        if ok and (best is None or res.x @ res.x < best @ best):
            best = res.x
    return best


def test_straight_tip_hand_case():
    """theta = beta = 0: only the up tendon has a theta moment arm (-r): F2 = M g / r;
    the side pair holds min_tension each, which cancels on beta."""
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    f = least_effort_tensions(jac, needed_torque(0.0, 0.0), F_MAX, P, M)
    m_g = ROBOT.tip_mass * ROBOT.com_distance * 9.80665
    arm = -jac[2, 0]  # r (less 1.3e-5 for the pinch)
    np.testing.assert_allclose(f, [M, M, m_g / arm], atol=1e-12)
    # without the holding tension the side pair would go slack
    np.testing.assert_allclose(least_effort_tensions(jac, needed_torque(0.0, 0.0), F_MAX, P),
                               [0.0, 0.0, m_g / arm], atol=1e-12)


def test_holding_tension_is_kept_by_every_tendon():
    """A torque the up tendon alone could make with less than min_tension is infeasible:
    the weightless straight tip cannot be held (the up tendon's floor tilts it up)."""
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    assert least_effort_tensions(jac, np.array([-0.5 * M * ROBOT.r, 0.0]), F_MAX, P, M) is None
    assert least_effort_tensions(jac, np.array([-0.5 * M * ROBOT.r, 0.0]), F_MAX, P) is not None


def test_the_antagonist_rule_caps_co_contraction_above_the_floor():
    """Either side tendon alone may pull hard (the other at min_tension); both at once
    only up to P."""
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    hard_right = least_effort_tensions(jac, jac.T @ [2.0 + M, M, M], F_MAX, P, M)
    np.testing.assert_allclose(hard_right, [2.0 + M, M, M], atol=1e-12)
    # straight tip, a pure theta torque: co-contraction of the pair cannot make it
    # (both have zero theta arm), so the cap never binds here; at a drooped pose it does
    jac_down = tendon_jacobian(ROBOT, 0.6, 0.0)
    assert jac_down[0, 0] > 0 and jac_down[1, 0] > 0  # the pair pulls a drooped tip lower
    f = least_effort_tensions(jac_down, np.array([2 * P * jac_down[0, 0] + 0.001, 0.0]), F_MAX, P, M)
    assert f is None  # more than both at P could give, with the up tendon at its floor
    f = least_effort_tensions(jac_down, np.array([2 * 0.9 * P * jac_down[0, 0] + M * jac_down[2, 0], 0.0]),
                              F_MAX, P, M)
    assert f is not None and excess_product(f) <= (P - M) ** 2 * (1 + 1e-9)


def test_no_tension_can_push():
    """A torque that only a push could make (tip straight, torque downwards) is infeasible."""
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    assert least_effort_tensions(jac, np.array([0.01, 0.0]), F_MAX, P) is None
    assert tension_candidates(jac, np.array([0.01, 0.0]), F_MAX, P) == []


def test_beyond_the_motor_limit_is_infeasible():
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    assert least_effort_tensions(jac, np.array([-1.01 * F_MAX * ROBOT.r, 0.0]), F_MAX, P) is None
    assert least_effort_tensions(jac, np.array([-0.99 * F_MAX * ROBOT.r, 0.0]), F_MAX, P) is not None


@settings(max_examples=60, deadline=None)
@given(theta=angles, beta=angles, payload=st.floats(0.0, 0.1))
def test_matches_brute_force_and_holds_the_pose(theta, beta, payload):
    jac = tendon_jacobian(ROBOT, theta, beta)
    torque = needed_torque(theta, beta, payload)
    f = least_effort_tensions(jac, torque, F_MAX, P, M)
    ref = brute_force(jac, torque)
    if f is None:
        assert ref is None
        return
    np.testing.assert_allclose(jac.T @ f, torque, atol=1e-12)
    assert np.all(f >= M) and np.all(f <= F_MAX)
    assert excess_product(f) <= (P - M) ** 2 * (1 + 1e-9) + 1e-15
    if ref is not None:
        assert f @ f <= ref @ ref + 1e-9
    for _, g in tension_candidates(jac, torque, F_MAX, P, M):  # every candidate holds it too
        np.testing.assert_allclose(jac.T @ g, torque, atol=1e-12)
        assert f @ f <= g @ g + 1e-12


@pytest.mark.parametrize("theta, beta, tensions, target, expected", [
    (0.0, LIM, [0.1, M, 0.5], [1.0, 0.0, 0.0], ("joint",)),
    (-LIM / 2**0.5, LIM / 2**0.5, [0.1, M, 0.5], [1.0, 1.0, 0.0], ()),    # inside the cone
    (-0.7, 0.7, [0.1, M, 0.5], [1.0, 1.0, 0.0], ("joint",)),              # on its edge
    (-0.3, 0.0, [M, M, F_MAX], [0.0, 1.0, 0.0], ("torque",)),
    (0.7, 0.0, [0.06, 0.06, M], [0.0, -1.0, 0.2], ("gravity",)),
    (0.7, 0.0, [0.06, 0.06, M], [0.0, 1.0, 0.2], ()),  # higher: slack tendon is no excuse
])
def test_active_limits(theta, beta, tensions, target, expected):
    if expected == ("joint",) and theta != 0.0:  # put the pose on the cone's edge exactly
        theta, beta = clip_to_joint_cone(ROBOT, -LIM, LIM)
    d = tip_direction(theta, beta)
    t = np.asarray(target) / np.linalg.norm(target)
    got = active_limits(ROBOT, theta, beta, np.asarray(tensions), d, t, reached=False)
    assert got == expected


@settings(max_examples=80, deadline=None)
@given(theta=angles, beta=angles, payload=st.floats(0.0, 0.2))
def test_symbolic_copy_in_the_solver_agrees(theta, beta, payload):
    """The solvers evaluate the same branch-free code on CasADi expressions."""
    from vineplan.ik_problem import NG, NX, Pose, ik_problem
    from vineplan.statics import HORIZONTAL_GRAVITY, gravity_moment

    problem = ik_problem(ROBOT)
    p = np.r_[0.0, 0.0, 1.0, gravity_moment(ROBOT, payload) * HORIZONTAL_GRAVITY]
    _, flat = problem.evaluate(np.r_[theta, beta, 0.0, 0.0, 0.0], p, np.zeros(NX), np.zeros(NG))
    pose = Pose.from_flat(np.asarray(flat).ravel())
    expected = least_effort_tensions(tendon_jacobian(ROBOT, theta, beta),
                                     needed_torque(theta, beta, payload), F_MAX, P, M)
    assert pose.holds == (expected is not None)
    np.testing.assert_allclose(pose.jacobian, tendon_jacobian(ROBOT, theta, beta), atol=1e-15)
    np.testing.assert_allclose(pose.needed, needed_torque(theta, beta, payload), atol=1e-15)
    if expected is not None:
        np.testing.assert_allclose(pose.tensions, expected, atol=1e-12)
