"""Forward kinematics of the prismatic-spherical-spherical (PSS) model and the soft-joint map.

Paper Sec. IV-A, Eqs. (1)-(3) and the soft-joint map. Conventions (docs/conventions.md):

* Frame {2} sits at the distal (active) soft joint's centre: z is the device axis
  (forward), x is right, y is up when the device is upright.
* The tip direction is ``d = R_y(beta) R_x(theta) e_z
  = [sin(beta) cos(theta), -sin(theta), cos(beta) cos(theta)]``, the paper's
  ``{2}P_t / r_eff`` with gamma = 0. So ``beta > 0`` turns right, ``beta < 0`` left,
  ``theta < 0`` up and ``theta > 0`` down.
* Motor 0 pulls the tip right (+x), motor 1 left (-x), motor 2 up (+y). Down has no
  tendon: it is passive (gravity, joint elasticity).

The functions take plain floats or numpy arrays; the ones marked *symbolic-safe* also
take CasADi expressions when given ``xp=casadi``, so the IK solver uses this very
implementation rather than a copy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vineplan.errors import DomainError, InvalidInputError
from vineplan.robot import Robot
from vineplan.tolerances import tol

#: unit vectors of the tendon anchors in the joint's x-y plane: motor 0 right (+x),
#: motor 1 left (-x), motor 2 up (+y)
TENDON_DIRECTIONS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
#: the same as plain floats, for the symbolic-safe formulas (numpy scalars would make
#: every float operation on them ten times dearer)
_TENDON_UNITS = tuple((float(ux), float(uy)) for ux, uy in TENDON_DIRECTIONS)
MOTOR_NAMES = ("right", "left", "up")


# ----------------------------------------------------------------------------- rotations
def rot_x(angle: float) -> np.ndarray:
    """(3, 3) rotation about x by ``angle`` (rad), right-handed."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """(3, 3) rotation about y by ``angle`` (rad), right-handed."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """(3, 3) rotation about z by ``angle`` (rad), right-handed."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def joint_rotation(theta: float, beta: float, gamma: float = 0.0) -> np.ndarray:
    """Paper Eq. (2): fixed-angle rotation ``R_z(gamma) R_y(beta) R_x(theta)``, (3, 3)."""
    return rot_z(gamma) @ rot_y(beta) @ rot_x(theta)


def homogeneous(rotation: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Paper Eq. (1): (4, 4) transform from a (3, 3) rotation and the (3,) origin (m)."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = origin
    return out


# ----------------------------------------------------------------------------- PSS chain
def chain_transforms(
    robot: Robot,
    growth: float = 0.0,
    proximal: tuple[float, float, float] = (0.0, 0.0, 0.0),
    distal: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> list[np.ndarray]:
    """The three link transforms ``[T^0_1, T^1_2, T^2_3]`` of the PSS model, each (4, 4).

    {0} is the body frame where the tip mount sits; {1} follows the prismatic growth of
    ``growth`` metres along z and is centred on the proximal (passive) soft joint, whose
    angles ``proximal = (theta2, beta2, gamma2)`` (rad) orient {2}; {2} is centred on
    the distal (active) joint, ``joint_spacing`` further along, and the distal angles
    ``distal = (theta3, beta3, gamma3)`` orient {3}.
    """
    t01 = homogeneous(np.eye(3), np.array([0.0, 0.0, growth]))
    r_prox = joint_rotation(*proximal)
    # {2}'s origin is the distal joint centre, carried by rigid segment 2 as the
    # proximal joint turns: its position in {1} is R_prox (0, 0, joint_spacing).
    t12 = homogeneous(r_prox, r_prox @ np.array([0.0, 0.0, robot.joint_spacing]))
    t23 = homogeneous(joint_rotation(*distal), np.zeros(3))
    return [t01, t12, t23]


def tip_position(
    robot: Robot,
    theta: float,
    beta: float,
    gamma: float = 0.0,
    *,
    frame: int = 2,
    growth: float = 0.0,
    proximal: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Tip position (3,) m in frame ``{frame}`` (0, 1, 2 or 3), paper Eq. (3).

    ``{3}P_t = [0, 0, r_eff]``; ``{k-1}P_t = (prod_{i=k}^{3} T^{i-1}_i) {3}P_t``.
    """
    if frame not in (0, 1, 2, 3):
        raise InvalidInputError("frame", frame, "one of 0, 1, 2, 3")
    point = np.array([0.0, 0.0, robot.r_eff, 1.0])
    transforms = chain_transforms(robot, growth, proximal, (theta, beta, gamma))
    for t in reversed(transforms[frame:]):
        point = t @ point
    return point[:3]


def tip_direction(theta: Any, beta: Any, xp: Any = np) -> Any:
    """Unit tip direction in frame {2}: ``[sin b cos t, -sin t, cos b cos t]``. Symbolic-safe.

    ``theta``, ``beta`` : float or array (rad). Returns (3,) or (3, ...) array.
    """
    ct = xp.cos(theta)
    return stack_components(xp, xp.sin(beta) * ct, -xp.sin(theta), xp.cos(beta) * ct)


def joint_axes(theta: Any, beta: Any, xp: Any = np) -> tuple[Any, Any, Any]:
    """The columns of :func:`joint_rotation` ``(theta, beta)`` (gamma = 0): the tip
    section's x, y and z axes in frame {2}, each (3,) (or (3, ...) for arrays).
    Symbolic-safe; the closed form of ``R_y(beta) R_x(theta)``, whose z column is
    :func:`tip_direction`:
    ``x = [cos b, 0, -sin b]``, ``y = [sin b sin t, cos t, cos b sin t]``.
    """
    ct, st, cb, sb = xp.cos(theta), xp.sin(theta), xp.cos(beta), xp.sin(beta)
    x = stack_components(xp, cb, 0.0 * cb, -sb)
    y = stack_components(xp, sb * st, ct, cb * st)
    z = stack_components(xp, sb * ct, -st, cb * ct)
    return x, y, z


def joint_angles_from_direction(direction: np.ndarray) -> tuple[float, float]:
    """Closed-form inverse of :func:`tip_direction`: ``(theta, beta)`` in rad.

    ``direction`` : (3,) float in frame {2}, any length > 0 (normalised here).
    ``theta = -asin(d_y)`` in [-pi/2, pi/2] (computed as ``-atan2(d_y, hypot(d_x, d_z))``),
    ``beta = atan2(d_x, d_z)`` in (-pi, pi]
    (0 for straight up or down, where beta is undefined).
    """
    theta, beta = joint_angles_from_directions(as_direction(direction)[None, :])
    return float(theta[0]), float(beta[0])


def joint_angles_from_directions(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched :func:`joint_angles_from_direction`: (T, 3) non-zero vectors -> (T,), (T,) rad."""
    d = np.asarray(directions, dtype=float)
    d = d / np.linalg.norm(d, axis=1)[:, None]
    theta, beta = unit_joint_angles(d.T)
    flat = np.hypot(d[:, 0], d[:, 2]) > tol.length * 1e-6
    return theta, np.where(flat, beta, 0.0)


def unit_joint_angles(d: Any, xp: Any = np) -> tuple[Any, Any]:
    """Closed-form ``(theta, beta)`` of a unit direction ``d`` (3,) or (3, T). Symbolic-safe.

    ``theta = -atan2(d_y, hypot(d_x, d_z))`` (the same as ``-asin(d_y)`` but well
    conditioned next to straight up or down), ``beta = atan2(d_x, d_z)``.
    """
    return -xp.arctan2(d[1], xp.sqrt(d[0] * d[0] + d[2] * d[2])), xp.arctan2(d[0], d[2])


def as_direction(direction: Any, name: str = "direction") -> np.ndarray:
    """Validate and normalise a direction: (3,) finite, non-zero. Raises InvalidInputError."""
    try:
        d = np.asarray(direction, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(name, direction, "a 3-vector of numbers") from None
    if d.shape != (3,):
        raise InvalidInputError(name, direction, f"shape (3,), got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise InvalidInputError(name, direction, "finite components (no NaN or infinity)")
    big = float(np.abs(d).max())
    if big > 1e150:  # |d|^2 would overflow (a direction of 1e300 is still a direction)
        d = d / big
    n = float(np.linalg.norm(d))
    if n <= 1e-12:
        raise InvalidInputError(name, direction, "a non-zero vector")
    return d / n


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) between two (3,) vectors, accurate near 0 and pi (atan2 form).

    Plain float arithmetic: it runs in the IK's per-call path, where numpy's array
    machinery for three numbers costs more than the arithmetic.
    """
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    c = math.sqrt((a1 * b2 - a2 * b1) ** 2 + (a2 * b0 - a0 * b2) ** 2 + (a0 * b1 - a1 * b0) ** 2)
    return math.atan2(c, a0 * b0 + a1 * b1 + a2 * b2)


# ----------------------------------------------------------------------------- soft joint
def joint_angle_from_spool(robot: Robot, phi: Any) -> Any:
    """Paper's soft-joint map, in magnitude: joint angle q (rad) for spool angle ``phi`` (rad).

    ``q = atan(h/r) - asin((h - r_m phi) / sqrt(h^2 + r^2))``. Valid for
    ``phi`` in :func:`spool_domain` (the asin argument within [-1, 1]); ``phi < 0`` is
    tendon paid out beyond the calibrated straight pose (q < 0: the joint can bend the
    other way without this tendon). Raises DomainError outside the domain.
    """
    h, r, rm = robot.h, robot.r, robot.r_m
    phi_arr = np.asarray(phi, dtype=float)
    lo, hi = spool_domain(robot)
    if not np.all(np.isfinite(phi_arr)) or np.any(phi_arr < lo - 1e-12) or np.any(phi_arr > hi + 1e-12):
        raise DomainError("phi", phi, f"spool angle in [{lo:.6g}, {hi:.6g}] rad (soft-joint map domain)")
    arg = np.clip((h - rm * phi_arr) / math.hypot(h, r), -1.0, 1.0)
    q = math.atan2(h, r) - np.arcsin(arg)
    return float(q) if np.ndim(q) == 0 else q


def spool_from_joint_angle(robot: Robot, q: Any) -> Any:
    """Exact inverse of :func:`joint_angle_from_spool`: spool angle (rad) for joint angle q.

    ``r_m phi = h - sqrt(h^2 + r^2) sin(atan(h/r) - q) = h (1 - cos q) + r sin q``.
    Valid for q in :func:`joint_angle_domain`; raises DomainError outside it.
    """
    q_arr = np.asarray(q, dtype=float)
    lo, hi = joint_angle_domain(robot)
    if not np.all(np.isfinite(q_arr)) or np.any(q_arr < lo - 1e-12) or np.any(q_arr > hi + 1e-12):
        raise DomainError("q", q, f"joint angle in [{lo:.6g}, {hi:.6g}] rad (soft-joint map domain)")
    phi = (robot.h * (1.0 - np.cos(q_arr)) + robot.r * np.sin(q_arr)) / robot.r_m
    return float(phi) if np.ndim(phi) == 0 else phi


def joint_angle_domain(robot: Robot) -> tuple[float, float]:
    """Joint angles (rad) where the soft-joint map is one-to-one: ``atan(h/r) -+ pi/2``."""
    a0 = math.atan2(robot.h, robot.r)
    return a0 - math.pi / 2, a0 + math.pi / 2


def spool_domain(robot: Robot) -> tuple[float, float]:
    """Spool angles (rad) where the map is defined: ``(h -+ sqrt(h^2+r^2)) / r_m``."""
    rho = math.hypot(robot.h, robot.r)
    return (robot.h - rho) / robot.r_m, (robot.h + rho) / robot.r_m


# ----------------------------------------------------------------------------- joint cone
def tilt_angle(theta: Any, beta: Any, xp: Any = np) -> Any:
    """Tilt (rad) of the tip axis from the device axis, ``acos(cos theta cos beta)``. Symbolic-safe.

    ``theta``, ``beta`` : float or array (rad); returns the same shape, in [0, pi].
    Computed as ``atan2(sqrt(d_x^2 + d_y^2), d_z)`` of the tip direction ``d``, which
    is well conditioned next to 0 and pi where ``acos`` is not. Not differentiable at
    zero tilt (the sqrt): a solver uses :func:`joint_cone_margin` instead.
    """
    if xp is np and isinstance(theta, float) and isinstance(beta, float):
        return _tilt(theta, beta)  # plain floats: the IK's per-call path
    ct = xp.cos(theta)
    dx, dy = xp.sin(beta) * ct, xp.sin(theta)
    return xp.arctan2(xp.sqrt(dx * dx + dy * dy), xp.cos(beta) * ct)


def _tilt(theta: float, beta: float) -> float:
    ct = math.cos(theta)
    return math.atan2(math.hypot(math.sin(beta) * ct, math.sin(theta)), math.cos(beta) * ct)


def joint_cone_margin(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """Smooth form of the joint cone for solvers: ``cos theta cos beta - cos q_max``. Symbolic-safe.

    ``>= 0`` exactly where :func:`tilt_angle` ``<= robot.joint_limit`` (cos is monotonic
    on [0, pi]); unlike the tilt it is smooth everywhere, which IPOPT and the SQP need.
    Float or array in, same shape out (dimensionless).
    """
    return xp.cos(theta) * xp.cos(beta) - math.cos(robot.joint_limit)


def in_joint_cone(robot: Robot, theta: Any, beta: Any, atol: float = tol.angle, *,
                  passive: bool = False) -> bool | np.ndarray:
    """The one test of the joint's workspace: is the pose inside the cone (and active)?

    The two rigid sections are round, so they touch when the *tilt* of the tip axis,
    ``acos(cos theta cos beta)``, reaches ``robot.joint_limit`` (q_max = 2 atan(h/r)),
    whatever its direction; the joint limit is a cone, not a box in (theta, beta).

    ``theta``, ``beta`` : float or array of the same shape (rad). Returns a bool for
    floats, a bool array otherwise. With ``passive=False`` (the active workspace:
    right, left, up, reached by the tendons alone) it is True where
    ``tilt <= joint_limit + atol`` **and** ``theta <= atol`` (up or level); for
    ``theta > atol`` (drooping down: no tendon pulls there) it returns **False**,
    whatever the tilt. With ``passive=True`` it answers only whether the geometry
    allows the pose (``tilt <= joint_limit + atol``, any side), which is what bounds a
    tip that gravity pulls down.
    """
    if isinstance(theta, float) and isinstance(beta, float):
        return _tilt(theta, beta) <= robot.joint_limit + atol and (passive or theta <= atol)
    inside = tilt_angle(theta, beta) <= robot.joint_limit + atol
    if not passive:
        inside = inside & (np.asarray(theta) <= atol)
    return bool(inside) if np.ndim(inside) == 0 else np.asarray(inside)


def clip_to_joint_cone(robot: Robot, theta: Any, beta: Any) -> tuple[Any, Any]:
    """The pose nearest (theta, beta) that the joint cone admits (either side), in rad.

    A pose inside the cone (:func:`in_joint_cone` with ``passive=True``, no tolerance)
    is returned unchanged; one outside moves to the cone's edge at the same azimuth
    about the device axis, which is the direction on the cone nearest the original
    (great circle through the axis). Straight back (no azimuth) goes to the right edge.
    ``theta``, ``beta`` : floats or arrays of one shape; returns the same.
    """
    q = robot.joint_limit
    if isinstance(theta, float) and isinstance(beta, float):  # plain floats: the IK's path
        if _tilt(theta, beta) <= q:
            return theta, beta
        ct = math.cos(theta)
        dx, dy = math.sin(beta) * ct, -math.sin(theta)
        rho = math.hypot(dx, dy)
        ux, uy = (dx / rho, dy / rho) if rho > 1e-300 else (1.0, 0.0)
        sx, sy, cz = math.sin(q) * ux, math.sin(q) * uy, math.cos(q)
        return -math.atan2(sy, math.hypot(sx, cz)), math.atan2(sx, cz)
    t, b = np.asarray(theta, dtype=float), np.asarray(beta, dtype=float)
    d = tip_direction(t, b)
    rho = np.hypot(d[0], d[1])
    has_azimuth = rho > 1e-300
    rho = np.where(has_azimuth, rho, 1.0)
    ux, uy = np.where(has_azimuth, d[0] / rho, 1.0), np.where(has_azimuth, d[1] / rho, 0.0)
    edge = stack_components(np, math.sin(q) * ux, math.sin(q) * uy, math.cos(q) + 0.0 * ux)
    t_edge, b_edge = unit_joint_angles(edge)
    over = ~np.asarray(in_joint_cone(robot, t, b, atol=0.0, passive=True))
    tc, bc = np.where(over, t_edge, t), np.where(over, b_edge, b)
    if np.ndim(tc) == 0:
        return float(tc), float(bc)
    return tc, bc


# ----------------------------------------------------------------------------- tendon paths
#: TENDON_PINCH (m) is added in quadrature to each tendon's hole-to-anchor distance:
#: ``L = sqrt(|D|^2 + TENDON_PINCH^2)``. Where the rims touch at a tendon's own guide
#: hole (the three contact points on the cone's edge: right, left, up) |D| vanishes and
#: the straight-line path has a cone point (its direction, so its moment arms, jump);
#: a real line has thickness and is pinched between the rims there. 0.1 mm, half a
#: 0.2 mm braided line (estimate), rounds that point off: lengths move by at most
#: 0.1 mm next to a contact point and by under 1 um where |D| > 5 mm, and the IK's
#: answers stay smooth (docs/robot_model.md)
TENDON_PINCH = 1e-4


def _tendon_offsets(robot: Robot, theta: Any, beta: Any, xp: Any) -> list[tuple[Any, Any]]:
    """For each tendon: the vector (3 components) from its guide hole to its anchor, and
    the two vectors of its derivative with respect to theta and beta, all in frame {2}."""
    h, r = robot.h, robot.r
    ct, st, cb, sb = xp.cos(theta), xp.sin(theta), xp.cos(beta), xp.sin(beta)
    out = []
    for ux, uy in _TENDON_UNITS:
        px, py = r * ux, r * uy
        # anchor p = (px, py, h) on the tip container, rotated: R_y(beta) R_x(theta) p
        ax, ay, az = px, ct * py - st * h, st * py + ct * h
        # guide hole g = (px, py, -h) on segment 2's face, which frame {2} carries
        d = (cb * ax + sb * az - px, ay - py, -sb * ax + cb * az + h)
        d_theta = (sb * ay, -az, cb * ay)
        d_beta = (-sb * ax + cb * az, 0.0 * ax, -cb * ax - sb * az)
        out.append((d, (d_theta, d_beta)))
    return out


def tendon_lengths(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """Free path length (m) of each tendon through the bent soft joint, (3,): right, left, up.

    Symbolic-safe. Tendon j leaves segment 2 through its guide hole
    ``g_j = (r u_j, -h)`` (frame {2}, on the proximal container's face) and is anchored
    on the tip container at ``p_j = (r u_j, h)`` before the bend, ``R_y(beta) R_x(theta)
    p_j`` after it (``u_j`` from :data:`TENDON_DIRECTIONS`); between them it runs
    straight, so its length is ``|R p_j - g_j|`` (``2 h`` when straight), taken with
    :data:`TENDON_PINCH` in quadrature: ``L_j = sqrt(|R p_j - g_j|^2 + TENDON_PINCH^2)``.

    In a single-axis bend by q the pulling tendon spans ``2 (h cos(q/2) - r sin(q/2))``,
    which is 0 at ``q_max = 2 atan(h/r)`` (the rims touch at its hole), and the opposing
    one ``2 (h cos(q/2) + r sin(q/2))``. Every length is positive (at least
    TENDON_PINCH). The paper's map measures the axial projection of the pulling
    tendon's span, ``span cos(q/2)`` (see docs/robot_model.md). ``theta``, ``beta`` : float or array (rad); returns (3,) or
    (3, ...) (numpy) or a 3x1 expression (CasADi).
    """
    lengths = [_path_length(d, xp) for d, _ in _tendon_offsets(robot, theta, beta, xp)]
    return stack_components(xp, *lengths)


def _path_length(d: tuple[Any, Any, Any], xp: Any) -> Any:
    """A tendon's free length (m) for its hole-to-anchor vector ``d``, the pinch in quadrature."""
    return xp.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + TENDON_PINCH**2)


def _moment_arms(d: tuple[Any, Any, Any], derivs: Any, length: Any) -> tuple[Any, Any]:
    """d s / d(theta, beta) (m/rad) of one tendon: ``-(D . dD/dq) / L``."""
    dt, db = derivs
    return (-(d[0] * dt[0] + d[1] * dt[1] + d[2] * dt[2]) / length,
            -(d[0] * db[0] + d[1] * db[1] + d[2] * db[2]) / length)


def _jacobian_of(rows: list[tuple[Any, Any]], xp: Any) -> Any:
    """The (3, 2) Jacobian from its rows (numpy: (3, 2, ...) for array angles)."""
    if xp is np:
        flat = np.broadcast_arrays(*[np.asarray(e, dtype=float) for row in rows for e in row])
        return np.array(flat).reshape((3, 2) + flat[0].shape)
    return xp.vertcat(*[xp.horzcat(*row) for row in rows])


def tendon_shortening(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """Length (m) each tendon has been wound in since the straight pose, (3,). Symbolic-safe.

    ``L_straight - L_j`` with ``L_j`` from :func:`tendon_lengths` and ``L_straight`` its
    value at (0, 0); negative means paid out (the opposing tendon of a turn, or the up
    tendon while the tip droops).
    """
    return straight_tendon_length(robot) - tendon_lengths(robot, theta, beta, xp)


def straight_tendon_length(robot: Robot) -> float:
    """Free length (m) of every tendon at the straight pose: ``sqrt((2h)^2 + TENDON_PINCH^2)``."""
    return math.hypot(2.0 * robot.h, TENDON_PINCH)


def tendon_jacobian(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """d s_j / d(theta, beta), (3, 2) m/rad, of the shortening s = 2h - L. Symbolic-safe.

    These are the tendons' moment arms by virtual work (tension F_j >= 0 gives the
    generalised torque ``J^T F``); at the straight pose ``[[0, r], [0, -r], [-r, 0]]``.
    Computed analytically, ``-(D . dD/dq) / L`` with D the hole-to-anchor vector.
    """
    rows = [_moment_arms(d, derivs, _path_length(d, xp))
            for d, derivs in _tendon_offsets(robot, theta, beta, xp)]
    return _jacobian_of(rows, xp)


def tendon_lengths_and_jacobian(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> tuple[Any, Any]:
    """:func:`tendon_lengths` (3,) m and :func:`tendon_jacobian` (3, 2) m/rad at once, from
    one evaluation of the tendon paths (the simulator's equilibrium needs both at every
    pose it tries). Symbolic-safe; the same numbers as the two functions."""
    lengths, rows = [], []
    for d, derivs in _tendon_offsets(robot, theta, beta, xp):
        length = _path_length(d, xp)
        lengths.append(length)
        rows.append(_moment_arms(d, derivs, length))
    return stack_components(xp, *lengths), _jacobian_of(rows, xp)


def spool_angles(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """Spool angles (rad), (3,), that keep every tendon exactly taut at (theta, beta).

    ``(L_straight - L_j) / r_m`` with :func:`tendon_lengths`, measured from the
    straight calibrated pose, winding positive; negative means paid out. Symbolic-safe.
    """
    return tendon_shortening(robot, theta, beta, xp) / robot.r_m


# ----------------------------------------------------------------------------- device frame
def device_frame(heading: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Axes (3, 3) of frame {2} in world coordinates for a device pointing along ``heading``.

    Columns are the world vectors of {2}'s x (right), y (up) and z (forward) axes, so
    ``world = A @ v2`` and ``v2 = A.T @ world``. The brace keeps the device upright, so y
    is the part of the world's ``up`` orthogonal to the heading (world y stands in when
    the heading is vertical). x is the robot's right as seen from behind it,
    ``x = z cross y``: frame {2} as the paper and the issue name its axes (x right,
    y up, z forward) is *left-handed*, so ``det(A) = -1`` (docs/conventions.md). No
    cross product is ever taken in {2}: the statics use virtual work.
    """
    return device_frames(as_direction(heading, "heading")[None, :], up)[0]


def device_frames(headings: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Batched :func:`device_frame`: (T, 3) non-zero headings -> (T, 3, 3) axes."""
    h = np.asarray(headings, dtype=float)
    if not len(h):
        return np.zeros((0, 3, 3))
    z = h / np.linalg.norm(h, axis=1)[:, None]
    u = np.asarray(up, dtype=float)
    y = u[None, :] - (z @ u)[:, None] * z
    vertical = np.linalg.norm(y, axis=1) < 1e-6 * max(1.0, float(np.linalg.norm(u)))
    if vertical.any():  # heading (nearly) along up: world y (or x) stands in
        zv = z[vertical]
        alt = np.where((np.abs(zv[:, 1]) < 0.9)[:, None], [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
        y[vertical] = alt - np.einsum("ij,ij->i", alt, zv)[:, None] * zv
    y /= np.linalg.norm(y, axis=1)[:, None]
    y -= np.einsum("ij,ij->i", y, z)[:, None] * z  # second Gram-Schmidt pass
    y /= np.linalg.norm(y, axis=1)[:, None]
    x = np.cross(z, y)
    return np.stack((x, y, z), axis=2)


def world_to_device(heading: np.ndarray, vector: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Express a world (3,) vector in frame {2} of a device pointing along ``heading``."""
    return device_frame(heading, up).T @ np.asarray(vector, dtype=float)


def stack_components(xp: Any, *items: Any) -> Any:
    """The components ``items`` (scalars or equal-shape arrays) stacked along a new first
    axis: a numpy array when ``xp`` is numpy, a CasADi column (``vertcat``) otherwise.
    What the symbolic-safe model functions return their vectors with."""
    if xp is np:
        return np.array(np.broadcast_arrays(*[np.asarray(i, dtype=float) for i in items]))
    return xp.vertcat(*items)


_stack = stack_components  # the module's own short name
