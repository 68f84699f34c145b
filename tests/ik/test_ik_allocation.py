"""vineplan.allocation: the closed-form second level of the IK objective."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

import vineplan
from tests.conftest import examples
from vineplan.allocation import least_effort_tensions, tension_candidates
from vineplan.ik import active_limits
from vineplan.kinematics import tendon_jacobian, tip_direction
from vineplan.statics import gravity_torque, stiffness_torque, tension_limit

ROBOT = vineplan.load_robot()
LIM = ROBOT.joint_limit
F_MAX = tension_limit(ROBOT)
P = ROBOT.antagonist_pretension
angles = st.floats(-LIM, LIM, allow_nan=False)


def needed_torque(theta, beta, payload=0.0):
    return -(gravity_torque(ROBOT, theta, beta, None, payload) + stiffness_torque(ROBOT, theta, beta))


def brute_force(jac, torque):
    """The same problem by SLSQP from many starts: min |F|^2, J^T F = torque, bounds, rule."""
    best = None
    rng = np.random.default_rng(0)
    for f0 in rng.uniform(0, F_MAX, size=(12, 3)):
        res = minimize(lambda f: f @ f, f0, jac=lambda f: 2 * f, method="SLSQP",
                       bounds=[(0, F_MAX)] * 3,
                       constraints=[{"type": "eq", "fun": lambda f: jac.T @ f - torque},
                                    {"type": "ineq", "fun": lambda f: P**2 - f[0] * f[1]}],
                       options={"ftol": 1e-14, "maxiter": 500})
        ok = (res.success and np.max(np.abs(jac.T @ res.x - torque)) < 1e-9
              and res.x[0] * res.x[1] <= P**2 + 1e-9)
        if ok and (best is None or res.x @ res.x < best @ best):
            best = res.x
    return best


def test_straight_tip_hand_case():
    """theta = beta = 0: only the up tendon has a theta moment arm (-r): F2 = M g / r."""
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    f = least_effort_tensions(jac, needed_torque(0.0, 0.0), F_MAX, P)
    m_g = ROBOT.tip_mass * ROBOT.com_distance * 9.80665
    np.testing.assert_allclose(f, [0.0, 0.0, m_g / ROBOT.r], atol=1e-12)


def test_no_tension_can_push():
    """A torque that only a push could make (tip straight, torque downwards) is infeasible."""
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    assert least_effort_tensions(jac, np.array([0.01, 0.0]), F_MAX, P) is None
    assert tension_candidates(jac, np.array([0.01, 0.0]), F_MAX, P) == []


def test_beyond_the_motor_limit_is_infeasible():
    jac = tendon_jacobian(ROBOT, 0.0, 0.0)
    assert least_effort_tensions(jac, np.array([-1.01 * F_MAX * ROBOT.r, 0.0]), F_MAX, P) is None
    assert least_effort_tensions(jac, np.array([-0.99 * F_MAX * ROBOT.r, 0.0]), F_MAX, P) is not None


@settings(max_examples=examples(60), deadline=None)
@given(theta=angles, beta=angles, payload=st.floats(0.0, 0.1))
def test_matches_brute_force_and_holds_the_pose(theta, beta, payload):
    jac = tendon_jacobian(ROBOT, theta, beta)
    torque = needed_torque(theta, beta, payload)
    f = least_effort_tensions(jac, torque, F_MAX, P)
    ref = brute_force(jac, torque)
    if f is None:
        assert ref is None
        return
    np.testing.assert_allclose(jac.T @ f, torque, atol=1e-12)
    assert np.all(f >= 0) and np.all(f <= F_MAX) and f[0] * f[1] <= P**2 * (1 + 1e-9) + 1e-15
    if ref is not None:
        assert f @ f <= ref @ ref + 1e-9
    for _, g in tension_candidates(jac, torque, F_MAX, P):  # every candidate holds it too
        np.testing.assert_allclose(jac.T @ g, torque, atol=1e-12)
        assert f @ f <= g @ g + 1e-12


@pytest.mark.parametrize("theta, beta, tensions, target, expected", [
    (0.0, LIM, [0.1, 0.0, 0.5], [1.0, 0.0, 0.0], ("joint",)),
    (-0.3, 0.0, [0.0, 0.0, F_MAX], [0.0, 1.0, 0.0], ("torque",)),
    (0.7, 0.0, [0.05, 0.05, 0.0], [0.0, -1.0, 0.2], ("gravity",)),
    (0.7, 0.0, [0.05, 0.05, 0.0], [0.0, 1.0, 0.2], ()),  # higher: slack tendon is no excuse
])
def test_active_limits(theta, beta, tensions, target, expected):
    d = tip_direction(theta, beta)
    t = np.asarray(target) / np.linalg.norm(target)
    got = active_limits(theta, beta, np.asarray(tensions), d, t, joint_limit=LIM, f_max=F_MAX,
                        reached=False)
    assert got == expected


@settings(max_examples=examples(80), deadline=None)
@given(theta=angles, beta=angles, payload=st.floats(0.0, 0.2))
def test_symbolic_copy_in_the_solver_agrees(theta, beta, payload):
    """The solvers evaluate the same branch-free code on CasADi expressions."""
    from vineplan.ik import ik_problem
    from vineplan.statics import HORIZONTAL_GRAVITY, gravity_moment

    problem = ik_problem(ROBOT)
    p = np.r_[0.0, 0.0, 1.0, gravity_moment(ROBOT, payload) * HORIZONTAL_GRAVITY]
    _, here, _ = problem.evaluate(np.r_[theta, beta, 0.0, 0.0, 0.0], p, np.zeros(5), np.zeros(3))
    here = np.asarray(here).ravel()
    expected = least_effort_tensions(tendon_jacobian(ROBOT, theta, beta),
                                     needed_torque(theta, beta, payload), F_MAX, P)
    assert (here[14] > 0.5) == (expected is not None)
    if expected is not None:
        np.testing.assert_allclose(here[15:18], expected, atol=1e-12)
