"""solve_ik: exact inside the workspace, nearest boundary outside, limits always held."""

from __future__ import annotations

import json
import math
from dataclasses import FrozenInstanceError

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import vineplan
from tests.conftest import examples, sweep_size
from vineplan.allocation import least_effort_tensions
from vineplan.errors import InvalidInputError
from vineplan.ik import BACKENDS, IKSolution, solve_ik
from vineplan.ik_backends import PRIMAL_TOL
from vineplan.kinematics import (
    clip_to_joint_cone,
    in_joint_cone,
    joint_angles_from_direction,
    spool_angles,
    tendon_jacobian,
    tendon_lengths,
    tilt_angle,
    tip_direction,
)
from vineplan.statics import (
    HORIZONTAL_GRAVITY,
    equilibrium_residual,
    gravity_torque,
    stiffness_torque,
    tension_limit,
)

ROBOT = vineplan.load_robot()
LIM = ROBOT.joint_limit
F_MAX = tension_limit(ROBOT)
F_MIN = ROBOT.min_tension
ANGLE_TOL = 1e-6
#: the solver stops within ~1e-9 rad of a bound; a sampled pose may sit on it exactly
NEAREST_SLACK = 1e-7
#: outside, the error is quadratic along the boundary near its minimum, so the nearest
#: pose is pinned only to ~sqrt(solver tolerance) while its error agrees to ~1e-9
POSE_TOL_OUTSIDE = 1e-4
#: ... and the tensions with it: near a joint corner an error 1e-10 rad smaller can cost
#: a few mN more effort (seen: 8 mN), so outside they agree to 0.5 % of the limit
TENSION_TOL_OUTSIDE = 5e-3 * F_MAX
#: outside, two mirrored local optima (e.g. next to the right and the left tendon's contact
#: points, on a plateau of nearly equal error: straight down with gravity sideways) are
#: found with errors that agree to ~3e-7 rad, not to the solver's tolerance
ERROR_TOL_OUTSIDE = 1e-6
angles = st.floats(-LIM, LIM, allow_nan=False)
unit_vectors = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(
    lambda v: np.linalg.norm(v) > 1e-3)


def fixture_ok(max_examples: int):
    """Hypothesis settings for tests that also take (read-only) pytest fixtures."""
    return settings(max_examples=examples(max_examples), deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


# ----------------------------------------------------------------------------- oracles
def feasible_tensions(robot, theta, beta, gravity=None, payload=0.0):
    """Least-effort tensions holding (theta, beta) in equilibrium, or None: the oracle."""
    needed = -(gravity_torque(robot, theta, beta, gravity, payload) + stiffness_torque(robot, theta, beta))
    return least_effort_tensions(tendon_jacobian(robot, theta, beta), needed,
                                 tension_limit(robot), robot.antagonist_pretension,
                                 robot.min_tension)


class ReachableSample:
    """Joint angles on a dense grid of the joint cone where a tendon equilibrium exists."""

    def __init__(self, robot, n: int = 241, gravity=None):
        lim = robot.joint_limit
        grid = np.linspace(-lim, lim, n)
        self.spacing = float(grid[1] - grid[0])
        keep = [(t, b) for t in grid for b in grid
                if in_joint_cone(robot, t, b, 0.0, passive=True)
                and feasible_tensions(robot, t, b, gravity) is not None]
        self.angles = np.array(keep)
        self.directions = tip_direction(self.angles[:, 0], self.angles[:, 1]).T

    def nearest_error(self, target) -> float:
        """Smallest angle (rad) from ``target`` to any sampled reachable direction."""
        c = np.clip(self.directions @ np.asarray(target, float), -1.0, 1.0)
        return float(np.min(np.arccos(c)))


def horizontal_gravity_moment(robot) -> float:
    """|M g| of the bare tip (N*m): the torque gravity exerts on the straight tip."""
    return robot.tip_mass * robot.com_distance * float(np.linalg.norm(HORIZONTAL_GRAVITY))


@pytest.fixture(scope="session")
def reachable(robot) -> ReachableSample:
    return ReachableSample(robot)


def inside(theta: float, beta: float, margin: float = 2e-3) -> bool:
    """(theta, beta) holds with tendons and so do its neighbours: clear of the boundary."""
    return all(feasible_tensions(ROBOT, theta + dt, beta + db) is not None
               for dt in (-margin, 0.0, margin) for db in (-margin, 0.0, margin)
               if in_joint_cone(ROBOT, theta + dt, beta + db, 0.0, passive=True)) \
        and tilt_angle(theta, beta) < LIM - margin


def assert_physical(sol: IKSolution, gravity=None, payload=0.0) -> None:
    """Joint cone, positive tendon lengths, tension bounds [min_tension, F_max], motor
    torques, antagonist rule, and (when converged) the torque balance and the taut-tendon
    spool angles."""
    assert tilt_angle(sol.theta, sol.beta) <= LIM + 1e-12
    assert np.all(tendon_lengths(ROBOT, sol.theta, sol.beta) > 0.0)
    assert np.all(sol.tendon_tensions >= F_MIN * (1 - 1e-12))
    assert np.all(sol.tendon_tensions <= F_MAX * (1 + 1e-12))
    assert np.all(sol.motor_torques <= ROBOT.stall_torque * ROBOT.torque_derating * (1 + 1e-12))
    np.testing.assert_allclose(sol.motor_torques, ROBOT.spool_radius * sol.tendon_tensions)
    f0, f1 = sol.tendon_tensions[:2] - F_MIN
    # within the solvers' constraint tolerance (PRIMAL_TOL on the scaled product)
    assert f0 * f1 <= (ROBOT.antagonist_pretension - F_MIN) ** 2 + PRIMAL_TOL * F_MAX**2
    np.testing.assert_allclose(sol.direction, tip_direction(sol.theta, sol.beta), atol=1e-15)
    np.testing.assert_allclose(sol.spool_angles, spool_angles(ROBOT, sol.theta, sol.beta), atol=1e-12)
    if sol.reachable:
        assert sol.converged and sol.error <= ANGLE_TOL
    if sol.converged:
        res = equilibrium_residual(ROBOT, sol.theta, sol.beta, sol.tendon_tensions, gravity, payload)
        assert np.max(np.abs(res)) <= PRIMAL_TOL * F_MAX * ROBOT.r


# ----------------------------------------------------------------------------- analytic cases
def test_straight_ahead_is_held_by_the_up_tendon_alone(backend):
    sol = solve_ik(ROBOT, [0.0, 0.0, 2.0], backend=backend)
    assert sol.reachable and sol.limiting == ()
    assert sol.theta == pytest.approx(0.0, abs=1e-9) and sol.beta == pytest.approx(0.0, abs=1e-9)
    # straight tip: gravity's torque M g is carried by the up tendon on its arm r
    # (the side pair holds min_tension each, which cancels; the arm is r less the pinch's share)
    expected = horizontal_gravity_moment(ROBOT) / -tendon_jacobian(ROBOT, 0.0, 0.0)[2, 0]
    np.testing.assert_allclose(sol.tendon_tensions, [F_MIN, F_MIN, expected], atol=1e-9)
    np.testing.assert_allclose(sol.spool_angles, 0.0, atol=1e-9)
    assert_physical(sol)


def test_without_gravity_the_up_tendons_holding_tension_tilts_the_tip_up(backend):
    """Weightless tip: every tendon at min_tension, and the up tendon's (no down tendon
    balances it) bends the joint until its stiffness holds: about -M r / k, a few deg up."""
    sol = solve_ik(ROBOT, [0, 0, 1], gravity=[0, 0, 0], backend=backend)
    assert sol.converged and not sol.reachable and "gravity" in sol.limiting
    np.testing.assert_allclose(sol.tendon_tensions, F_MIN, atol=1e-9)
    # (the side tendons' arms about theta grow with the bend: a little more than M r / k)
    assert -1.1 < sol.theta / (F_MIN * ROBOT.r / ROBOT.joint_stiffness) < -1.0
    assert sol.error == pytest.approx(abs(sol.theta), abs=1e-9)
    assert_physical(sol, gravity=[0, 0, 0])


def test_joint_cone_edge_is_reached_exactly(backend):
    """Up and right on the cone's edge (azimuth 45 deg): reached, on the limit."""
    theta, beta = clip_to_joint_cone(ROBOT, -LIM, LIM)
    sol = solve_ik(ROBOT, tip_direction(theta, beta), backend=backend)
    assert sol.reachable and "joint" in sol.limiting
    assert (sol.theta, sol.beta) == pytest.approx((theta, beta), abs=1e-9)
    assert_physical(sol)


def test_next_to_a_tendons_contact_point_the_tip_stops_a_little_short(backend):
    """Straight right at the limit the rims touch at the right tendon's hole: its span
    vanishes and its arm with it (the pinch), so the right tendon, near its limit against
    the left one's holding tension and the joint's spring, stops the tip a little short:
    within 0.1 deg (0.05 deg with the 0.03 N*m/rad joint)."""
    sol = solve_ik(ROBOT, tip_direction(0.0, LIM), backend=backend)
    assert sol.converged and not sol.reachable and sol.limiting
    assert 0.0 < sol.error < math.radians(0.1)
    assert sol.tendon_tensions[0] > 0.99 * F_MAX and sol.tendon_tensions[1] == pytest.approx(F_MIN)
    assert_physical(sol)


@pytest.mark.parametrize("d, why", [
    ([1.0, 0.0, 0.0], "torque"),       # 90 deg right: beyond the 52.5 deg limit (next to
    ([0.0, 1.0, 0.0], "torque"),       # straight up   the contact point, see above)
    ([1.0, 1.0, 0.2], "joint"),        # up and right, beyond the cone
    (tip_direction(math.radians(50), 0.0), "gravity"),  # below the droop: no down tendon
])
def test_unreachable_targets_say_why(backend, d, why):
    sol = solve_ik(ROBOT, d, backend=backend)
    assert sol.converged and not sol.reachable and why in sol.limiting
    assert sol.error > 1e-3
    assert_physical(sol)


def test_down_is_passive_and_needs_the_up_tendon_slack(backend):
    """A little down is reached by letting the tip droop: up tendon partly paid out."""
    d = tip_direction(math.radians(10.0), 0.0)
    sol = solve_ik(ROBOT, d, backend=backend)
    assert sol.reachable and sol.theta == pytest.approx(math.radians(10.0), abs=ANGLE_TOL)
    assert 0.0 < sol.tendon_tensions[2] < F_MAX
    # the passive droop limit: with the up tendon at its holding tension, gravity holds
    # the tip lower still only as far as co-contraction within the antagonist cap allows;
    # the 0.03 N*m/rad joint droops freely 20.6 deg (k theta = m c g cos theta), a little
    # less with the up tendon's holding tension
    lowest = solve_ik(ROBOT, tip_direction(math.radians(60.0), 0.0), backend=backend)
    assert "gravity" in lowest.limiting
    assert lowest.tendon_tensions[2] == pytest.approx(F_MIN, abs=1e-6)
    assert math.radians(20.0) < lowest.theta < math.radians(21.0)
    # straight down: the side pair pulls the bent tip a little further down (the wound-in
    # length of a side tendon grows with |theta|), within the cap: still the droop's limit
    down = solve_ik(ROBOT, [0.0, -1.0, 0.0], backend=backend)
    assert "gravity" in down.limiting and lowest.theta - 1e-6 < down.theta < math.radians(22.0)
    assert_physical(down)


def test_device_pointing_down_hangs_straight_and_cannot_go_down(backend):
    """Gravity along +z (device pointing down): the tip hangs on the axis, so down in
    frame {2} is reached only by co-contraction within the pretension: barely."""
    g = [0.0, 0.0, 9.80665]
    assert solve_ik(ROBOT, tip_direction(-0.5, 0.3), gravity=g, backend=backend).reachable
    sol = solve_ik(ROBOT, tip_direction(0.3, 0.0), gravity=g, backend=backend)
    assert not sol.reachable and sol.limiting
    assert_physical(sol, gravity=g)


def test_device_pointing_up_lets_the_tip_fall_over(backend):
    """Gravity along -z: an inverted pendulum that helps the tip away from the axis, so a
    sideways turn needs less pull than with the device pointing down (gravity along +z)."""
    up, down = [0.0, 0.0, -9.80665], [0.0, 0.0, 9.80665]
    d = tip_direction(-0.3, 0.5)
    a = solve_ik(ROBOT, d, gravity=up, backend=backend)
    b = solve_ik(ROBOT, d, gravity=down, backend=backend)
    assert a.reachable and b.reachable
    assert a.tendon_tensions[0] < b.tendon_tensions[0] - 0.1
    assert_physical(a, gravity=up)
    assert_physical(b, gravity=down)


def test_heavy_payload_that_the_up_tendon_cannot_lift_is_reported(backend):
    """0.15 kg: straight ahead needs more than the stall torque; the answer says so."""
    sol = solve_ik(ROBOT, [0, 0, 1], payload=0.15, backend=backend)
    assert sol.converged and not sol.reachable
    assert "torque" in sol.limiting
    assert sol.tendon_tensions[2] == pytest.approx(F_MAX, rel=1e-6)
    assert_physical(sol, payload=0.15)


def test_payload_beyond_any_equilibrium_is_not_converged_and_says_torque(backend):
    """0.5 kg: no pose inside the joint limits can be held; never a silent answer."""
    sol = solve_ik(ROBOT, [0, 0, 1], payload=0.5, backend=backend)
    assert not sol.converged and not sol.reachable
    assert "torque" in sol.limiting
    assert "Infeasible" in sol.status
    assert_physical(sol, payload=0.5)


# ----------------------------------------------------------------------------- properties
@fixture_ok(150)
@given(theta=angles, beta=angles)
def test_inside_fk_of_ik_is_identity_and_equals_closed_form(backend, theta, beta):
    assume(inside(theta, beta))
    d = tip_direction(theta, beta)
    sol = solve_ik(ROBOT, d, backend=backend)
    assert sol.reachable, sol
    assert sol.error <= ANGLE_TOL
    t_cf, b_cf = joint_angles_from_direction(d)
    assert sol.theta == pytest.approx(t_cf, abs=ANGLE_TOL)
    assert sol.beta == pytest.approx(b_cf, abs=ANGLE_TOL)
    assert_physical(sol)


@fixture_ok(100)
@given(v=unit_vectors)
# make fuzz: straight back, a little down; the compiled SQP's starts all stopped on the
# cone's edge 0.0045 rad farther than the nearest pose (next to the right tendon's contact
# point), which IPOPT reaches from the seed
@example(v=(0.0, -0.015625, -1.0))
# make fuzz (issue 8): up and behind, the up tendon at its limit along the boundary, whose
# error has shallow minima next to the up tendon's contact point and 17 deg to the right;
# every cold solve slid from the nearest holding grid pose (next to the second) to the
# first, 4.9e-5 and 2.2e-4 rad farther (Engine.local now finishes that start in its basin)
@example(v=(0.08984375, 0.45703125, -0.875))
@example(v=(0.08984375, 0.453125, -0.875))
def test_any_target_limits_held_and_nearest_reachable(backend, reachable, v):
    sol = solve_ik(ROBOT, v, backend=backend)
    assert sol.converged
    assert_physical(sol)
    # no sampled reachable direction is closer than the answer
    assert sol.error <= reachable.nearest_error(sol.target) + NEAREST_SLACK
    if not sol.reachable:
        assert sol.limiting, "an unreachable target must name a limit"


@fixture_ok(80)
@given(v=unit_vectors, g=st.tuples(*[st.floats(-9.81, 9.81)] * 3))
@example(v=(0.265625, 0.0, -1.0), g=(5.0, -1.0, 0.0))  # issue 8: two mirrored nearest poses
# make fuzz: straight down with gravity up and sideways; the grid starts nearest the target
# were not mirror images of each other, so one side found the pose on the cone's edge at
# the tendon's limit (1.5711 rad) and the other only the hanging tip (1.6237 rad)
@example(v=(0.0, -1.0, 0.0), g=(0.5, 1.0, 0.0))
# make fuzz, after mirrored grid starts: the local solvers themselves are not mirror-
# symmetric in floating point (2.1707 vs 2.1568 rad with IPOPT, 2.1660 vs 2.1565 with the
# SQP); a left-hand problem is now solved as its mirror image (ik_backends.search)
@example(v=(-0.03723226620217468, 0.0, -0.5319156782367419), g=(6.4610812360108785, 4.548126449763648, 8.8125))
@example(v=(-0.03723226620217468, 0.0, -0.5319156782367419), g=(6.4610812360108785, 3.0, 1.75))
@example(v=(0.0, 1.0, 0.0), g=(0.5918, 0.0, 0.0))  # a target in the mirror plane: 0.655298 vs 0.655306
def test_left_right_mirror_symmetry(backend, v, g):
    """Mirroring target and gravity left-right mirrors the problem, so the nearest error
    is the same. The pose mirrors too where it is unique: inside the workspace (the
    closed form). Outside, a target can have several nearest poses of equal error
    (behind the tip, almost opposite the workspace, the mirrored ones), so there only
    the errors are compared."""
    x, y, z = v
    a = solve_ik(ROBOT, [x, y, z], gravity=list(g), backend=backend)
    b = solve_ik(ROBOT, [-x, y, z], gravity=[-g[0], g[1], g[2]], backend=backend)
    assert a.converged == b.converged
    assume(a.converged)
    assert a.reachable == b.reachable
    assert b.error == pytest.approx(a.error, abs=1e-7 if a.reachable else ERROR_TOL_OUTSIDE)
    if a.reachable:
        assert b.theta == pytest.approx(a.theta, abs=ANGLE_TOL)
        assert b.beta == pytest.approx(-a.beta, abs=ANGLE_TOL)
        np.testing.assert_allclose(b.tendon_tensions, a.tendon_tensions[[1, 0, 2]], atol=1e-4 * F_MAX)
        assert a.limiting == b.limiting


def test_reachable_target_is_reached_where_ipopt_once_stopped_at_a_local_optimum(backend):
    """47 deg down, 45 deg right: IPOPT settled 0.10 rad away on the torque limit. The
    joint box admitted it; its tilt is 61 deg, beyond the cone (issue 9), so it is now
    unreachable (with the 0.03 N*m/rad joint the droop binds first: "gravity"; with a
    softer one, the cone's edge); the same target brought into the cone is reached."""
    sol = solve_ik(ROBOT, [0.25, -0.375, 0.25], payload=0.0078125, backend=backend)
    assert sol.converged and not sol.reachable and {"joint", "gravity"} & set(sol.limiting)
    assert tilt_angle(sol.theta, sol.beta) <= LIM + 1e-9
    assert_physical(sol, payload=0.0078125)
    inner = [0.25, -0.25, 0.5]  # 35 deg tilt, within the droop of the 0.03 N*m/rad joint
    sol = solve_ik(ROBOT, inner, payload=0.0078125, backend=backend)
    assert sol.reachable and sol.error <= 1e-6
    theta, beta = joint_angles_from_direction(inner)
    assert sol.theta == pytest.approx(theta, abs=1e-9) and sol.beta == pytest.approx(beta, abs=1e-9)
    again = solve_ik(ROBOT, [0.25, -0.245, 0.5], payload=0.0078125, backend=backend, warm_start=sol)
    assert again.reachable


@pytest.mark.parametrize(("v", "payload"), [
    ((0.375, -0.5, 0.25), 0.009765625),    # IPOPT alone stopped 0.17 rad farther, on the torque limit
    ((1e-9, 0.375, -5.960464477539063e-08), 0.0),  # up and behind: IPOPT alone did not converge
])
def test_outside_ipopt_lands_on_the_nearest_pose_the_sqp_finds(v, payload):
    a = solve_ik(ROBOT, v, payload=payload, backend="ipopt")
    b = solve_ik(ROBOT, v, payload=payload, backend="fast")
    assert a.converged and b.converged and not a.reachable
    assert a.error == pytest.approx(b.error, abs=1e-7)
    assert np.all(a.tendon_tensions <= F_MAX + 1e-9) and abs(a.theta) <= ROBOT.joint_limit + 1e-12


@fixture_ok(100)
@given(v=unit_vectors, payload=st.floats(0.0, 0.12))
# outside the workspace the nearest-direction error has several local optima (the torque
# limit, the cone's edge, mirrored corners); their errors differ little next to straight
# back and a lot with a payload near the lift limit, and the compiled SQP alone can stop
# at the farther one
@example(v=(0.015625, 0.0, -1.0), payload=0.0)          # 2e-4 rad apart, next to straight back
@example(v=(0.0, 0.03125, -1.0), payload=0.09375)       # 4e-5 rad apart
@example(v=(0.785, 0.495, -0.373), payload=0.117)       # 0.096 rad apart: behind, lift limit
@example(v=(0.9609235199315753, 0.1391679151516608, 0.2392870247937643),
         payload=0.11966757359573434)                   # 0.13 rad apart: in front, lift limit
def test_backends_agree(v, payload):
    """Both backends converge and agree on reachability. Inside the workspace the answer
    is unique and they agree on pose and tensions. Outside, IPOPT, which also finishes
    from the compiled SQP's answer (its second opinion), is never farther than the SQP;
    the SQP alone may stop at another local optimum (examples above), so the errors are
    not compared for equality there (the outside cases where both land on the same
    nearest pose are pinned in test_outside_ipopt_lands_on_the_nearest_pose_the_sqp_finds)."""
    a = solve_ik(ROBOT, v, payload=payload, backend="ipopt")
    b = solve_ik(ROBOT, v, payload=payload, backend="fast")
    assert a.converged and b.converged
    assert a.reachable == b.reachable
    assert a.error <= b.error + 1e-7
    if a.reachable:
        assert b.error == pytest.approx(a.error, abs=1e-7)
        assert b.theta == pytest.approx(a.theta, abs=ANGLE_TOL)
        assert b.beta == pytest.approx(a.beta, abs=ANGLE_TOL)
        np.testing.assert_allclose(b.tendon_tensions, a.tendon_tensions, atol=1e-4 * F_MAX)


@pytest.mark.slow
def test_thousands_of_random_directions(backend, reachable):
    """Seeded sweep: 2000 uniformly random directions (`make test`: the first 500,
    tests/conftest.py sweep_size), every property at once."""
    rng = np.random.default_rng(20261213)
    vs = rng.normal(size=(2000, 3))[: sweep_size(2000)]
    for v in vs:
        sol = solve_ik(ROBOT, v, backend=backend)
        assert sol.converged, (v, sol.status)
        assert_physical(sol)
        assert sol.error <= reachable.nearest_error(sol.target) + NEAREST_SLACK, v
        t, b = joint_angles_from_direction(v)
        if abs(t) < LIM and abs(b) < LIM and inside(t, b):
            assert sol.reachable and sol.error <= ANGLE_TOL, v
            assert (sol.theta, sol.beta) == pytest.approx((t, b), abs=ANGLE_TOL)


@pytest.mark.slow
def test_dense_sweep_outside_lands_on_the_boundary(backend, reachable):
    """Targets all around the workspace: the answer is as close as any boundary point
    (800 of them; `make test`: the first 200, tests/conftest.py sweep_size)."""
    rng = np.random.default_rng(7)
    for _ in range(sweep_size(800)):
        t, b = rng.uniform(-1.5, 1.5), rng.uniform(-2.5, 2.5)
        d = tip_direction(t, b)
        sol = solve_ik(ROBOT, d, backend=backend)
        if sol.reachable:
            continue
        assert sol.limiting
        assert sol.error <= reachable.nearest_error(d) + NEAREST_SLACK, (t, b, sol)


# ----------------------------------------------------------------------------- warm start
def test_warm_started_sweep_matches_cold_solves(backend):
    s = np.linspace(0, 2 * np.pi, 60)
    targets = tip_direction(0.8 * np.sin(2 * s), 1.0 * np.cos(3 * s)).T
    sol = None
    for d in targets:
        sol = solve_ik(ROBOT, d, backend=backend, warm_start=sol)
        cold = solve_ik(ROBOT, d, backend=backend)
        assert sol.converged
        assert sol.reachable == cold.reachable
        # outside, next to the cone's edge, warm and cold can stop at neighbouring KKT
        # points whose errors agree to ERROR_TOL_OUTSIDE (seen: 2e-7 rad)
        assert sol.error == pytest.approx(cold.error, abs=1e-7 if cold.reachable else ERROR_TOL_OUTSIDE)
        np.testing.assert_allclose(sol.tendon_tensions, cold.tendon_tensions,
                                   atol=1e-5 if cold.reachable else TENSION_TOL_OUTSIDE)


def test_warm_start_from_the_other_backend_is_accepted():
    a = solve_ik(ROBOT, [0.1, 0.1, 1], backend="ipopt")
    b = solve_ik(ROBOT, [0.12, 0.1, 1], backend="fast", warm_start=a)
    assert b.reachable


# ----------------------------------------------------------------------------- result object
def test_result_is_frozen_and_read_only():
    sol = solve_ik(ROBOT, [0.2, 0.1, 1])
    with pytest.raises(FrozenInstanceError):
        sol.theta = 0.0  # type: ignore[misc]
    for arr in (sol.spool_angles, sol.tendon_tensions, sol.motor_torques, sol.direction):
        assert arr.shape == (3,)
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert sol.solve_time > 0.0
    assert sol.backend == "ipopt"
    assert sol.status == "Solve_Succeeded"  # the closed form: an exact answer


def test_to_dict_is_plain_json_in_si_units():
    sol = solve_ik(ROBOT, [0.2, 0.1, 1], payload=0.01)
    data = json.loads(json.dumps(sol.to_dict()))
    assert data["theta"] == sol.theta and data["reachable"] is True
    assert data["spool_angles"] == sol.spool_angles.tolist()
    assert data["limiting"] == []
    assert "solver_state" not in data
    expected = {"theta", "beta", "spool_angles", "tendon_tensions", "motor_torques", "direction",
                "target", "error", "reachable", "converged", "limiting", "status", "backend",
                "solve_time", "roll"}
    assert set(data) == expected
    assert data["roll"] == 0.0  # braced: roll locked


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("direction, fragment", [
    ([0, 0, 0], "non-zero"),
    ([np.nan, 0, 1], "finite"),
    ([np.inf, 0, 1], "finite"),
    ([1, 0], "shape (3,)"),
    ("up", "3-vector"),
])
def test_bad_direction_raises_naming_the_input(direction, fragment):
    with pytest.raises(InvalidInputError, match="direction") as info:
        solve_ik(ROBOT, direction)
    assert fragment in str(info.value)


@pytest.mark.parametrize("direction", [
    np.zeros(3), np.array([np.nan, 0.0, 1.0]), np.array([0.0, -np.inf, 1.0]), np.zeros(2),
    np.array([1, 0, 0], dtype=np.int64) * 0, np.full(3, 1e-13)])
def test_bad_direction_arrays_raise_too(direction):
    """Float arrays take a fast path; every bad one still ends in as_direction's error."""
    with pytest.raises(InvalidInputError, match="direction"):
        solve_ik(ROBOT, direction)


@given(st.tuples(*[st.floats(-1e6, 1e6, allow_nan=False)] * 3))
def test_fast_path_normalises_like_as_direction(v):
    from vineplan.ik import normalised_target
    from vineplan.kinematics import as_direction

    arr = np.array(v, dtype=float)
    try:
        expected = as_direction(arr)
    except InvalidInputError:
        with pytest.raises(InvalidInputError):
            normalised_target(arr)
        return
    np.testing.assert_allclose(normalised_target(arr), expected, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("payload", [-0.1, math.nan, math.inf, "1", True])
def test_bad_payload_raises(payload):
    with pytest.raises(InvalidInputError, match="payload"):
        solve_ik(ROBOT, [0, 0, 1], payload=payload)


@pytest.mark.parametrize("gravity", [[0, 0], [0, np.nan, 0], "down"])
def test_bad_gravity_raises(gravity):
    with pytest.raises(InvalidInputError, match="gravity"):
        solve_ik(ROBOT, [0, 0, 1], gravity=gravity)


def test_unknown_backend_names_it_and_the_available_ones():
    with pytest.raises(InvalidInputError) as info:
        solve_ik(ROBOT, [0, 0, 1], backend="ipop")
    assert "'ipop'" in str(info.value) and "ipopt, fast" in str(info.value)
    assert BACKENDS == ("ipopt", "fast")


def test_bad_warm_start_raises():
    with pytest.raises(InvalidInputError, match="warm_start"):
        solve_ik(ROBOT, [0, 0, 1], warm_start={"theta": 0.0})
