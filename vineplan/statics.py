"""Quasi-static force model of the tip section (paper Sec. IV-B, "Force Analysis").

The torque balance of the distal (active) joint, written as generalised torques on the
joint angles (theta, beta) by virtual work (N*m per rad of joint angle):

    Q_tendon + Q_gravity + Q_stiffness = 0
    Q_tendon    = J(q)^T F          J = d s / d q, the tendon moment arms (kinematics)
    Q_gravity   = M g . d d / d q   M = m_tip c + m_payload r_eff   (kg*m)
    Q_stiffness = -k q

Assumptions, as the paper states them for steering: slow joint motion (centrifugal
F_c ~ 0, damping ~ 0), slow growth while steering (propulsion F_p ~ 0), no contact with
the environment while the tip turns (F_e ~ 0). Unlike the paper's force-limit estimate
we keep the joint's rotational stiffness k: it is small against the tendons but it is
what, with gravity, decides how far the tip can droop passively (there is no down
tendon). Symbolic-safe functions accept ``xp=casadi`` and are used by the IK solver.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.kinematics import _stack, tendon_jacobian
from vineplan.robot import Robot

#: standard gravity (m/s^2), ISO 80000-3
STANDARD_GRAVITY = 9.80665

#: default gravity in frame {2}: device horizontal and upright, so gravity is along -y
HORIZONTAL_GRAVITY = np.array([0.0, -STANDARD_GRAVITY, 0.0])


def tendon_moment_arm(robot: Robot, q: Any) -> Any:
    """Moment arm (m) of the pulling tendon in a single-axis bend by ``q`` (rad), ``ds/dq``.

    From the tendon's geometric path (:func:`~vineplan.kinematics.tendon_lengths`): it
    spans ``S(q) = 2 (h cos(q/2) - r sin(q/2))``, so for a rigid straight path
    ``ds/dq = h sin(q/2) + r cos(q/2)`` (``r`` when straight, ``sqrt(h^2 + r^2)`` at the
    joint limit), times ``S / L``, the pinch's share (1 except within a few tenths of a
    millimetre of the contact at the limit); the joint torque is ``tau = F ds/dq``.
    Float or array in, same out. It is the right tendon's entry of
    :func:`~vineplan.kinematics.tendon_jacobian` at ``(0, q)``. (The paper's map
    ``h (1 - cos q) + r sin q`` would give ``h sin q + r cos q``: it takes the tendon's
    axial projection, docs/robot_model.md.)
    """
    arm = tendon_jacobian(robot, 0.0, np.asarray(q, dtype=float))[0, 1]
    return float(arm) if np.ndim(arm) == 0 else arm


def tension_limit(robot: Robot, derating: float | None = None) -> float:
    """Largest holding tension (N) per tendon: ``stall_torque * derating / r_m``.

    ``derating`` in (0, 1] defaults to the robot's ``torque_derating``; 1.0 gives the
    blocked force at stall.
    """
    d = robot.torque_derating if derating is None else float(derating)
    if not (0.0 < d <= 1.0):
        raise InvalidInputError("derating", derating, "a fraction in (0, 1]")
    return robot.stall_torque * d / robot.spool_radius


def predicted_blocked_force(robot: Robot) -> float:
    """Tendon force (N) at stall torque, Eq. (blockedforce) ``tau_m = r_m F_t`` (paper: 7.40 N)."""
    return robot.stall_torque / robot.spool_radius


def motor_torques(robot: Robot, tensions: Any) -> np.ndarray:
    """Holding torque at each spool (N*m), (3,), for tendon tensions (3,) N."""
    return robot.spool_radius * np.asarray(tensions, dtype=float)


def propulsive_force(robot: Robot, pressure: float | None = None) -> float:
    """Propulsive force at the tip (N): ``F_p = P_b A_b / 2`` (paper Sec. IV-B).

    ``pressure`` (Pa) defaults to the robot's operating pressure (paper: 5.5 kPa).
    """
    p = robot.operating_pressure if pressure is None else float(pressure)
    if not np.isfinite(p) or p < 0:
        raise InvalidInputError("pressure", pressure, "a finite pressure >= 0 Pa")
    return 0.5 * p * robot.body_area


def gravity_moment(robot: Robot, payload: float = 0.0) -> float:
    """First moment of the tip's mass about the distal joint, ``m c + m_p r_eff`` (kg*m)."""
    return robot.tip_mass * robot.com_distance + float(payload) * robot.r_eff


def gravity_torque(robot: Robot, theta: Any, beta: Any, gravity: Any = None,
                   payload: float = 0.0, xp: Any = np) -> Any:
    """Generalised gravity torque (N*m/rad), (2,) on (theta, beta). Symbolic-safe.

    ``gravity`` : (3,) m/s^2 in frame {2} (default :data:`HORIZONTAL_GRAVITY`);
    ``payload`` : extra mass (kg) carried at the tip (r_eff from the joint).
    """
    g = HORIZONTAL_GRAVITY if gravity is None else gravity
    m = gravity_moment(robot, payload)
    ct, st, cb, sb = xp.cos(theta), xp.sin(theta), xp.cos(beta), xp.sin(beta)
    # d d/d theta and d d/d beta, with d = [sb ct, -st, cb ct]
    q_theta = m * (g[0] * (-sb * st) + g[1] * (-ct) + g[2] * (-cb * st))
    q_beta = m * (g[0] * (cb * ct) + g[2] * (-sb * ct))
    return _stack(xp, q_theta, q_beta)


def stiffness_torque(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """Generalised torque of the silicone joint's rotational stiffness, ``-k q``, (2,). Symbolic-safe."""
    k = robot.joint_stiffness
    return _stack(xp, -k * theta, -k * beta)


def tendon_torque(robot: Robot, theta: Any, beta: Any, tensions: Any, xp: Any = np) -> Any:
    """Generalised torque of the tendons, ``J^T F``, (2,) N*m/rad. Symbolic-safe.

    ``tensions`` : (3,) N, tendon 0 right, 1 left, 2 up; tendons only pull (F >= 0).
    """
    jac = tendon_jacobian(robot, theta, beta, xp)
    if xp is np:
        return jac.T @ np.asarray(tensions, dtype=float)
    return jac.T @ tensions


def equilibrium_residual(robot: Robot, theta: Any, beta: Any, tensions: Any,
                         gravity: Any = None, payload: float = 0.0, xp: Any = np) -> Any:
    """Net generalised torque (2,) N*m/rad; zero in quasi-static equilibrium. Symbolic-safe."""
    return (tendon_torque(robot, theta, beta, tensions, xp)
            + gravity_torque(robot, theta, beta, gravity, payload, xp)
            + stiffness_torque(robot, theta, beta, xp))


def validate_gravity(gravity: Any) -> np.ndarray:
    """Check a gravity vector in frame {2}: (3,), finite. Zero is allowed (no gravity)."""
    if gravity is None:
        return HORIZONTAL_GRAVITY.copy()
    try:
        g = np.asarray(gravity, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError("gravity", gravity, "a 3-vector in m/s^2") from None
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InvalidInputError("gravity", gravity, "a finite 3-vector in m/s^2, frame {2}")
    return g
