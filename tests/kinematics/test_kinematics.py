"""Forward kinematics, the soft-joint map and its inverse (paper Sec. IV-A)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tests.conftest import examples
from vineplan import kinematics as k
from vineplan.errors import DomainError, InvalidInputError
from vineplan.robot import load_robot

ROBOT = load_robot()
Q = ROBOT.joint_limit
angles = st.floats(-Q, Q, allow_nan=False)


def test_tip_direction_formula_hand_case():
    # theta = -30 deg (up), beta = 45 deg (right): [sin45 cos30, sin30, cos45 cos30]
    d = k.tip_direction(math.radians(-30), math.radians(45))
    expected = [math.sqrt(2) / 2 * math.sqrt(3) / 2, 0.5, math.sqrt(2) / 2 * math.sqrt(3) / 2]
    np.testing.assert_allclose(d, expected, atol=1e-15)


def test_tip_position_frame2_hand_case():
    # straight tip: r_eff along z; 90 deg right would be r_eff along x
    np.testing.assert_allclose(k.tip_position(ROBOT, 0.0, 0.0), [0, 0, 0.0883], atol=1e-12)
    np.testing.assert_allclose(k.tip_position(ROBOT, 0.0, math.pi / 2), [0.0883, 0, 0], atol=1e-12)
    np.testing.assert_allclose(k.tip_position(ROBOT, -math.pi / 2, 0.0), [0, 0.0883, 0], atol=1e-12)


@given(angles, angles, st.floats(-1, 1))
def test_chain_equals_papers_closed_form_for_p_t(theta, beta, gamma):
    """{2}P_t from the transform chain equals the paper's printed expression."""
    p = k.tip_position(ROBOT, theta, beta, gamma)
    st3, ct3, sb, cb, sg, cg = (math.sin(theta), math.cos(theta), math.sin(beta), math.cos(beta),
                                 math.sin(gamma), math.cos(gamma))
    paper = ROBOT.r_eff * np.array([sg * st3 + cg * sb * ct3, sb * ct3 * sg - cg * st3, cb * ct3])
    np.testing.assert_allclose(p, paper, atol=1e-14)


def test_tip_position_in_lower_frames_adds_growth_and_segment():
    p0 = k.tip_position(ROBOT, 0.0, 0.0, frame=0, growth=0.5)
    assert p0[2] == pytest.approx(0.5 + ROBOT.joint_spacing + ROBOT.r_eff)
    # bending the proximal joint by 90 deg right swings everything onto +x
    p1 = k.tip_position(ROBOT, 0.0, 0.0, frame=1, proximal=(0.0, math.pi / 2, 0.0))
    np.testing.assert_allclose(p1, [ROBOT.joint_spacing + ROBOT.r_eff, 0, 0], atol=1e-12)
    p3 = k.tip_position(ROBOT, 0.3, 0.2, frame=3)
    np.testing.assert_allclose(p3, [0, 0, ROBOT.r_eff])
    with pytest.raises(InvalidInputError, match="frame"):
        k.tip_position(ROBOT, 0, 0, frame=4)


@given(st.floats(-1.5, 1.5), st.floats(-3.0, 3.0))
def test_closed_form_inverse_of_direction(theta, beta):
    d = k.tip_direction(theta, beta)
    t2, b2 = k.joint_angles_from_direction(d * 3.7)  # any length > 0
    assert k.angle_between(k.tip_direction(t2, b2), d) < 1e-9


def test_rotations_are_right_handed():
    np.testing.assert_allclose(k.rot_z(math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(k.rot_x(math.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(k.rot_y(math.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(k.joint_rotation(0.1, 0.2, 0.3),
                               k.rot_z(0.3) @ k.rot_y(0.2) @ k.rot_x(0.1))


@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_joint_axes_are_the_columns_of_the_joint_rotation(theta, beta):
    x, y, z = k.joint_axes(theta, beta)
    np.testing.assert_allclose(np.stack([x, y, z], axis=1), k.joint_rotation(theta, beta), atol=1e-15)
    np.testing.assert_allclose(z, k.tip_direction(theta, beta), atol=0.0)


def test_joint_axes_vectorise_over_angles():
    theta, beta = np.array([0.0, -0.3, 0.7]), np.array([0.2, 0.0, -0.9])
    axes = k.joint_axes(theta, beta)
    for i in range(3):
        np.testing.assert_allclose(np.stack([a[:, i] for a in axes], axis=1),
                                   k.joint_rotation(theta[i], beta[i]), atol=1e-15)


# ---------------------------------------------------------------- the soft-joint map
def test_map_is_zero_at_the_calibrated_straight_pose():
    assert k.joint_angle_from_spool(ROBOT, 0.0) == pytest.approx(0.0, abs=1e-15)
    assert k.spool_from_joint_angle(ROBOT, 0.0) == pytest.approx(0.0, abs=1e-15)


def test_map_hand_case():
    # q = atan(h/r) - asin((h - r_m phi)/sqrt(h^2+r^2)) at phi = 5 rad
    h, r, rm = ROBOT.h, ROBOT.r, ROBOT.r_m
    expected = math.atan(h / r) - math.asin((h - rm * 5.0) / math.hypot(h, r))
    assert k.joint_angle_from_spool(ROBOT, 5.0) == pytest.approx(expected, rel=1e-14)


lo_phi, hi_phi = k.spool_domain(ROBOT)


@settings(max_examples=examples(500))
@given(st.floats(lo_phi, hi_phi, allow_nan=False))
def test_round_trip_spool_angle_spool_over_whole_domain(phi):
    q = k.joint_angle_from_spool(ROBOT, phi)
    back = k.spool_from_joint_angle(ROBOT, q)
    # near the ends of the domain asin is ill-conditioned: compare the tendon length
    assert back * ROBOT.r_m == pytest.approx(phi * ROBOT.r_m, abs=1e-9)


lo_q, hi_q = k.joint_angle_domain(ROBOT)


@settings(max_examples=examples(500))
@given(st.floats(lo_q, hi_q, allow_nan=False))
def test_round_trip_angle_spool_angle_over_whole_domain(q):
    phi = k.spool_from_joint_angle(ROBOT, q)
    assert k.joint_angle_from_spool(ROBOT, phi) == pytest.approx(q, abs=2e-7)


def test_round_trip_is_tight_inside_the_joint_limits():
    q = np.linspace(-Q, Q, 2001)
    np.testing.assert_allclose(k.joint_angle_from_spool(ROBOT, k.spool_from_joint_angle(ROBOT, q)), q, atol=1e-12)


def test_map_is_monotonic_on_its_domain():
    phi = np.linspace(lo_phi, hi_phi, 5001)
    assert np.all(np.diff(k.joint_angle_from_spool(ROBOT, phi)) > 0)


@pytest.mark.parametrize("bad", [hi_phi + 0.01, lo_phi - 0.01, float("nan"), float("inf")])
def test_spool_outside_domain_is_a_clear_error(bad):
    with pytest.raises(DomainError, match="phi") as err:
        k.joint_angle_from_spool(ROBOT, bad)
    assert "soft-joint map domain" in str(err.value)


@pytest.mark.parametrize("bad", [hi_q + 0.01, lo_q - 0.01, float("nan")])
def test_joint_angle_outside_domain_is_a_clear_error(bad):
    with pytest.raises(DomainError, match="q="):
        k.spool_from_joint_angle(ROBOT, bad)


# ---------------------------------------------------------------- the joint cone
def test_tilt_is_the_angle_off_the_device_axis():
    theta, beta = np.meshgrid(np.linspace(-1.5, 1.5, 31), np.linspace(-3, 3, 31))
    d = k.tip_direction(theta, beta)
    np.testing.assert_allclose(k.tilt_angle(theta, beta), np.arccos(np.clip(d[2], -1, 1)), atol=1e-7)
    # well conditioned where acos is not: acos(cos(1e-9)) is 0 in double precision
    assert k.tilt_angle(1e-9, 0.0) == pytest.approx(1e-9, rel=1e-12)
    assert k.tilt_angle(0.0, -1e-9) == pytest.approx(1e-9, rel=1e-12)
    assert k.tilt_angle(-math.pi / 2, 0.3) == pytest.approx(math.pi / 2, abs=1e-15)


def test_issue_corner_is_outside_the_cone():
    # issue 9: (theta, beta) = (-52.5, 52.5) deg has a 68.2 deg tilt, beyond the limit
    assert math.degrees(k.tilt_angle(-Q, Q)) == pytest.approx(68.25, abs=0.01)
    assert not k.in_joint_cone(ROBOT, -Q, Q)
    assert not k.in_joint_cone(ROBOT, -Q, Q, passive=True)


@pytest.mark.parametrize(("theta", "beta"), [(0.0, Q), (0.0, -Q), (-Q, 0.0), (0.0, 0.0),
                                              (-Q / math.sqrt(2) * 0.99, Q / math.sqrt(2) * 0.99)])
def test_cone_admits_the_active_side_up_to_the_limit(theta, beta):
    assert k.in_joint_cone(ROBOT, theta, beta)
    assert k.joint_cone_margin(ROBOT, theta, beta) >= -1e-15


def test_cone_is_false_for_down_unless_passive():
    assert not k.in_joint_cone(ROBOT, 0.1, 0.0)
    assert k.in_joint_cone(ROBOT, 0.1, 0.0, passive=True)
    assert not k.in_joint_cone(ROBOT, Q + 0.01, 0.0, passive=True)
    got = k.in_joint_cone(ROBOT, np.array([0.0, 0.1, -Q - 0.01]), np.array([0.2, 0.0, 0.0]))
    assert got.dtype == bool and got.tolist() == [True, False, False]


@given(st.floats(-1.5, 1.5), st.floats(-3.0, 3.0))
def test_cone_margin_sign_agrees_with_the_cone(theta, beta):
    margin = k.joint_cone_margin(ROBOT, theta, beta)
    if abs(margin) > 1e-9:
        assert (margin > 0) == k.in_joint_cone(ROBOT, theta, beta, atol=0.0, passive=True)


# ---------------------------------------------------------------- tendon paths
def cone_pose(tilt: float, azimuth: float) -> tuple[float, float]:
    """(theta, beta) of the tip direction ``tilt`` off the axis toward ``azimuth`` (rad from +x)."""
    d = [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)]
    return k.joint_angles_from_direction(np.array(d))


# (tendon index, theta sign, beta sign) of each tendon's own single-axis bend
OWN_BEND = [(0, 0.0, 1.0), (1, 0.0, -1.0), (2, -1.0, 0.0)]


@pytest.mark.parametrize(("j", "ts", "bs"), OWN_BEND)
@given(q=st.floats(0.0, Q))
def test_pulling_tendon_reduces_to_the_papers_map(j, ts, bs, q):
    """The paper's r_m phi = h (1 - cos q) + r sin q is the pulling tendon's axial projection.

    The tendon runs straight from its guide hole to its anchor, inclined by q/2 to the
    axis, so it spans S = 2 (h cos(q/2) - r sin(q/2)) and the paper's map is exactly
    2h - S cos(q/2) (to rounding). Its length is L = sqrt(S^2 + TENDON_PINCH^2). The
    two shortenings therefore differ by (1 - cos(q/2)) S (zero when straight and at the
    joint limit, equal in slope r at q = 0, at most 0.314 mm at q = 35 deg: 0.18 rad of
    spool, 1.6 % of the 2h travel) plus the pinch (at most 0.1 mm, next to the joint
    limit only, where S is small); 0.32 mm is the tolerance against the paper's map.
    """
    h, r = ROBOT.h, ROBOT.r
    span = 2 * (h * math.cos(q / 2) - r * math.sin(q / 2))
    length = k.tendon_lengths(ROBOT, ts * q, bs * q)[j]
    assert length == pytest.approx(math.hypot(span, k.TENDON_PINCH), abs=1e-11)
    paper = k.spool_from_joint_angle(ROBOT, q) * ROBOT.r_m
    assert paper == pytest.approx(2 * h - span * math.cos(q / 2), abs=1e-11)
    assert abs(k.tendon_shortening(ROBOT, ts * q, bs * q)[j] - paper) <= 0.32e-3


def test_issue_numbers_for_the_opposing_and_the_up_tendon():
    h, r, rm = ROBOT.h, ROBOT.r, ROBOT.r_m
    # the paper's map applied to every tendon (the old model): anchor's axial drop
    def axial_drop(t, b):
        return np.array([h - h * math.cos(t) * math.cos(b) + r * math.sin(b),
                         h - h * math.cos(t) * math.cos(b) - r * math.sin(b),
                         h - (r * math.sin(t) + h * math.cos(t)) * math.cos(b)])

    # right turn at 52.5 deg: the left (opposing) tendon pays out 3.65 mm (2.08 rad) more
    paid_out = axial_drop(0.0, Q)[1] - k.tendon_shortening(ROBOT, 0.0, Q)[1]
    assert paid_out == pytest.approx(3.65e-3, abs=0.005e-3)
    assert paid_out / rm == pytest.approx(2.08, abs=0.005)
    # at 34 deg: 0.76 rad (the issue's 0.78 was measured at an IK pose near 34 deg)
    q34 = math.radians(34)
    assert (axial_drop(0.0, q34)[1] - k.tendon_shortening(ROBOT, 0.0, q34)[1]) / rm == pytest.approx(0.76, abs=0.01)
    # sideways bend at 52.5 deg: the up tendon winds 1.16 rad, not 2.20
    assert k.spool_angles(ROBOT, 0.0, Q)[2] == pytest.approx(1.16, abs=0.005)
    assert axial_drop(0.0, Q)[2] / rm == pytest.approx(2.20, abs=0.005)
    # the issue's corner: the old model's right tendon had a negative length there
    assert 2 * h - axial_drop(-Q, Q)[0] == pytest.approx(-2.35e-3, abs=0.005e-3)


@settings(max_examples=300)
@given(st.floats(0.0, 1.0), st.floats(-math.pi, math.pi))
def test_tendon_lengths_are_positive_over_the_cone(fraction, azimuth):
    theta, beta = cone_pose(fraction * Q * (1 - 1e-6), azimuth)
    lengths = k.tendon_lengths(ROBOT, theta, beta)
    assert np.all(lengths > 0)
    assert np.all(lengths <= 2 * math.hypot(ROBOT.h, ROBOT.r))  # hole to anchor across the joint


def test_on_the_cone_edge_a_tendon_vanishes_only_at_its_own_contact_point():
    azimuth = np.linspace(-math.pi, math.pi, 721)
    poses = np.array([cone_pose(Q, a) for a in azimuth])
    lengths = k.tendon_lengths(ROBOT, poses[:, 0], poses[:, 1])
    # own contact points: right at azimuth 0, left at pi, up at pi/2
    for j, a0 in enumerate((0.0, math.pi, math.pi / 2)):
        near = np.abs(np.angle(np.exp(1j * (azimuth - a0)))) < math.radians(2)
        assert lengths[j].min() < 1.01 * k.TENDON_PINCH and np.all(lengths[j][~near] > 0.2e-3)


@given(st.floats(0.0, 1.0), st.floats(-math.pi, math.pi))
def test_tendon_jacobian_matches_finite_differences(fraction, azimuth):
    theta, beta = cone_pose(fraction * Q * 0.999, azimuth)
    eps = 1e-7
    jac = k.tendon_jacobian(ROBOT, theta, beta)
    fd_t = (k.tendon_shortening(ROBOT, theta + eps, beta) - k.tendon_shortening(ROBOT, theta - eps, beta)) / (2 * eps)
    fd_b = (k.tendon_shortening(ROBOT, theta, beta + eps) - k.tendon_shortening(ROBOT, theta, beta - eps)) / (2 * eps)
    np.testing.assert_allclose(jac, np.column_stack([fd_t, fd_b]), atol=1e-8)


def test_spool_angles_are_shortening_over_spool_radius():
    straight = k.straight_tendon_length(ROBOT)
    np.testing.assert_allclose(k.spool_angles(ROBOT, -0.2, 0.3),
                               (straight - k.tendon_lengths(ROBOT, -0.2, 0.3)) / ROBOT.r_m)
    np.testing.assert_allclose(k.tendon_lengths(ROBOT, 0.0, 0.0), straight, atol=1e-15)
    assert straight == pytest.approx(2 * ROBOT.h, abs=1e-6)  # the pinch adds 0.5 um
    np.testing.assert_allclose(k.spool_angles(ROBOT, 0.0, 0.0), 0.0, atol=1e-14)


def test_moment_arm_at_straight_pose_is_the_tendon_radius():
    """r, reduced by the pinch's share of the length, 2h / sqrt(4h^2 + pinch^2) (1.3e-5)."""
    jac = k.tendon_jacobian(ROBOT, 0.0, 0.0)
    r = ROBOT.r * 2 * ROBOT.h / k.straight_tendon_length(ROBOT)
    np.testing.assert_allclose(jac, [[0, r], [0, -r], [-r, 0]], atol=1e-15)
    assert r == pytest.approx(ROBOT.r, rel=2e-5)


def test_symbolic_and_numeric_paths_agree():
    import casadi as ca

    t, b = ca.SX.sym("t"), ca.SX.sym("b")
    f = ca.Function("f", [t, b], [k.tendon_lengths(ROBOT, t, b, xp=ca), k.tip_direction(t, b, xp=ca),
                                  k.tendon_jacobian(ROBOT, t, b, xp=ca),
                                  ca.jacobian(k.tendon_shortening(ROBOT, t, b, xp=ca), ca.vertcat(t, b)),
                                  k.tilt_angle(t, b, xp=ca), k.joint_cone_margin(ROBOT, t, b, xp=ca)])
    length, d, jac, ad_jac, tilt, margin = f(-0.4, 0.3)
    np.testing.assert_allclose(np.array(length).ravel(), k.tendon_lengths(ROBOT, -0.4, 0.3), atol=1e-15)
    np.testing.assert_allclose(np.array(d).ravel(), k.tip_direction(-0.4, 0.3), atol=1e-15)
    np.testing.assert_allclose(np.array(jac), k.tendon_jacobian(ROBOT, -0.4, 0.3), atol=1e-15)
    np.testing.assert_allclose(np.array(ad_jac), np.array(jac), atol=1e-15)  # analytic = AD
    assert float(tilt) == pytest.approx(k.tilt_angle(-0.4, 0.3), abs=1e-15)
    assert float(margin) == pytest.approx(k.joint_cone_margin(ROBOT, -0.4, 0.3), abs=1e-15)


# ---------------------------------------------------------------- inputs and frames
@pytest.mark.parametrize("bad", [[0, 0, 0], [np.nan, 0, 1], [np.inf, 0, 1], [1, 2], [[1, 0, 0]], "abc"])
def test_bad_directions_are_rejected(bad):
    with pytest.raises(InvalidInputError, match="direction"):
        k.as_direction(bad)


@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_device_frame_is_orthonormal_left_handed_with_z_along_heading(x, y, z):
    heading = np.array([x, y, z])
    if np.linalg.norm(heading) < 1e-3:
        return
    r = k.device_frame(heading)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(-1.0)  # x right, y up, z forward
    np.testing.assert_allclose(r[:, 2], heading / np.linalg.norm(heading), atol=1e-12)
    if abs(heading[2]) / np.linalg.norm(heading) < 0.99:
        assert r[2, 1] > 0  # frame {2}'s y (up) points up in the world


def test_horizontal_device_sees_gravity_along_minus_y():
    g = k.world_to_device([1.0, 0.0, 0.0], [0.0, 0.0, -9.81])
    np.testing.assert_allclose(g, [0.0, -9.81, 0.0], atol=1e-12)
    # heading +x, up +z: the robot's right (seen from behind) is -y in the world
    np.testing.assert_allclose(k.device_frame([1.0, 0.0, 0.0])[:, 0], [0, -1, 0], atol=1e-12)
    # a tip bent right (beta > 0, motor 0) points to the robot's right in the world
    world = k.device_frame([1.0, 0.0, 0.0]) @ k.tip_direction(0.0, 0.5)
    assert world[1] < 0 and world[0] > 0


@settings(max_examples=examples(100))
@example(rows=[(0.0, 0.0625, 1e-10)])  # next to straight up: asin(d_y) lost 1.6e-9 rad here
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=8))
def test_batched_forms_equal_row_by_row(rows):
    """device_frames / joint_angles_from_directions on a batch equal one row at a time."""
    h = np.array([r for r in rows if np.linalg.norm(r) > 1e-3] + [(0, 0, 1), (0, 1e-9, -1), (1, 0, 0)])
    frames = k.device_frames(h)
    theta, beta = k.joint_angles_from_directions(h)
    for i, row in enumerate(h):
        single = k.device_frames(row[None, :])[0]
        np.testing.assert_allclose(frames[i], single, atol=1e-12)
        np.testing.assert_allclose(frames[i].T @ frames[i], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(k.tip_direction(theta[i], beta[i]), row / np.linalg.norm(row), atol=1e-9)
    assert k.device_frames(np.zeros((0, 3))).shape == (0, 3, 3)


@given(st.floats(-1.5, 1.5), st.floats(-3.0, 3.0))
def test_closed_form_symbolic_and_numeric_agree(theta, beta):
    import casadi as ca

    d = ca.SX.sym("d", 3)
    f = ca.Function("f", [d], list(k.unit_joint_angles(d, xp=ca)))
    unit = k.tip_direction(theta, beta)
    t_sym, b_sym = (float(v) for v in f(unit))
    t_num, b_num = k.unit_joint_angles(unit)
    assert t_sym == pytest.approx(float(t_num), abs=1e-15) and b_sym == pytest.approx(float(b_num), abs=1e-15)
    assert k.angle_between(k.tip_direction(t_sym, b_sym), unit) < 1e-12
