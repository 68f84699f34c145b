"""Issue 9's regressions: the IK keeps to the joint cone and keeps every tendon taut."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import vineplan
from tests.ik.test_ik_solve import assert_physical, fixture_ok
from vineplan.ik import solve_ik
from vineplan.kinematics import tendon_lengths, tilt_angle, tip_direction
from vineplan.statics import tension_limit

ROBOT = vineplan.load_robot()
LIM = ROBOT.joint_limit


def test_the_box_corner_is_not_reachable(backend):
    """(theta, beta) = (-52.5, 52.5) deg: solve_ik called it reachable with the joint box
    (68.2 deg of tilt; the right tendon's length was -2.35 mm)."""
    sol = solve_ik(ROBOT, tip_direction(-LIM, LIM), backend=backend)
    # the joint cone stops it, or (with the 0.05 N*m/rad joint) the holding torque a
    # little before the cone's edge: never closer than the edge, never past it
    assert sol.converged and not sol.reachable
    assert {"joint", "torque"} & set(sol.limiting)
    assert tilt_angle(sol.theta, sol.beta) <= LIM + 1e-9
    assert math.degrees(sol.error) >= 68.25 - 52.5 - 0.05
    assert np.all(tendon_lengths(ROBOT, sol.theta, sol.beta) > 0)


def test_random_reachable_up_half_targets_keep_to_the_cone(backend):
    """Issue 9: of 400 random reachable up-half targets, 67 had a tilt above 52.5 deg and
    14 a negative tendon length. Now none, and every tension is in [min_tension, F_max]."""
    rng = np.random.default_rng(9)
    v = rng.normal(size=(400, 3))
    v[:, 1] = np.abs(v[:, 1])  # the up half
    reached = 0
    for d in v:
        sol = solve_ik(ROBOT, d, backend=backend)
        assert tilt_angle(sol.theta, sol.beta) <= LIM + 1e-12
        assert np.all(tendon_lengths(ROBOT, sol.theta, sol.beta) > 0)
        assert np.all(sol.tendon_tensions >= ROBOT.min_tension * (1 - 1e-12))
        assert np.all(sol.tendon_tensions <= tension_limit(ROBOT) * (1 + 1e-12))
        reached += sol.reachable
    assert reached > 20  # the sample does reach into the workspace


gravity = st.tuples(*[st.floats(-9.81, 9.81, allow_nan=False)] * 3)
targets = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)


@fixture_ok(60)
@given(v=targets, g=gravity, payload=st.floats(0.0, 0.05))
def test_any_target_and_gravity_keeps_the_cone_taut_tendons_and_balance(backend, v, g, payload):
    """Over random targets, gravity and payload: the tilt never exceeds the limit, every
    tendon length is positive, every tension is within [min_tension, F_max], and the
    equilibrium residual is below the solvers' tolerance when converged (assert_physical)."""
    sol = solve_ik(ROBOT, v, gravity=list(g), payload=payload, backend=backend)
    assert_physical(sol, gravity=list(g), payload=payload)
    if not sol.reachable:
        assert sol.limiting
