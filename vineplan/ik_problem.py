"""The IK's parametric NLP (the *problem*), built once per robot, and the named layout of
its evaluate function, which the solvers (:mod:`vineplan.ik_backends`) read.

Decision variables ``x = [theta, beta, F0/Fmax, F1/Fmax, F2/Fmax]``, parameters
``p = [d_target (3), M g (3)]`` with ``M`` the tip's first mass moment (kg*m, payload
included) and ``g`` gravity in frame {2}. Constraints: the joint cone (tilt
``<= joint_limit``, as the smooth ``cos theta cos beta >= cos q_max`` of
:func:`vineplan.kinematics.joint_cone_margin`), every tendon taut and below the motors'
holding limit (``min_tension <= F <= F_max``), the quasi-static torque balance of the tip
section (:func:`vineplan.statics.equilibrium_residual`) and the antagonist rule
``(F0 - F_min)(F1 - F_min) <= (P - F_min)^2`` (docs/ik.md). Objective:
``|d(theta, beta) - d_target|^2`` first, then least tendon effort (the lexicographic
order is explained in docs/ik.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np

from vineplan.allocation import CasadiOps, least_of, tension_ends
from vineplan.kinematics import joint_cone_margin, spool_angles, tendon_jacobian, tip_direction
from vineplan.robot import Robot
from vineplan.statics import equilibrium_residual, tension_limit

#: weight of the effort term against the direction term (see docs/ik.md): small enough
#: that it moves the angles by far less than tol.angle, the exact least-effort tensions
#: are then recovered by :func:`vineplan.allocation.least_effort_tensions` at the solved angles
EFFORT_WEIGHT = 1e-12
#: the joint box handed to the solvers, beyond the cone (rad): it only keeps theta and
#: beta on their principal branch and is never active where the cone holds
BOX_MARGIN = 0.1
EVALUATE_NAME = "vineplan_ik_evaluate"
#: sizes of x, p and g
NX, NP, NG = 5, 6, 4


class Pose(NamedTuple):
    """What the evaluate function says about the joint angles of one ``x``.

    ``direction`` (3,) unit tip direction, ``spool_angles`` (3,) rad, ``jacobian`` (3, 2)
    tendon moment arms (m/rad), ``needed`` (2,) N*m/rad the tendons must exert for
    balance, ``holds`` whether tensions in bounds can, and ``tensions`` (3,) N the
    least-effort ones (meaningful when ``holds``).
    """

    direction: np.ndarray
    spool_angles: np.ndarray
    jacobian: np.ndarray
    needed: np.ndarray
    holds: bool
    tensions: np.ndarray

    @classmethod
    def from_flat(cls, a: np.ndarray) -> Pose:
        """Read the evaluate function's flat pose output (:data:`POSE_SIZE`,) by name."""
        return cls(a[0:3].copy(), a[3:6].copy(), a[6:12].reshape(2, 3).T.copy(),
                   a[12:14].copy(), bool(a[14] > 0.5), a[15:18].copy())


#: length of the flat pose output: direction 3, spool angles 3, Jacobian 6 (column-major),
#: needed torque 2, holds 1, tensions 3
POSE_SIZE = 18


@dataclass(frozen=True)
class IKProblem:
    """The parametric NLP of one robot as CasADi expressions and numeric bounds.

    ``nlp`` : dict(x, p, f, g) of SX. ``evaluate`` : Function (x, p, lam_x, lam_g) ->
    (``[primal, dual]`` infeasibility of the KKT conditions, the flat :class:`Pose` at x).
    """

    robot: Robot
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    f_max: float
    torque_scale: float
    evaluate: Any


@lru_cache(maxsize=32)
def ik_problem(robot: Robot) -> IKProblem:
    """Build (once per robot) the IK problem from the kinematics and statics modules."""
    import casadi as ca

    f_max = tension_limit(robot)
    torque_scale = f_max * robot.r  # largest torque one tendon can exert, N*m
    # The statics functions are linear in the tip's mass moment M; evaluating them on a
    # copy of the robot whose moment is 1 kg*m lets the parameter carry M g, so payload
    # and gravity are parameters and one solver serves every call.
    unit_moment = robot.with_(tip_mass=1.0, com_distance=1.0)
    x = ca.SX.sym("x", NX)
    p = ca.SX.sym("p", NP)
    theta, beta, f_hat = x[0], x[1], x[2:5]
    target, moment_gravity = p[0:3], p[3:6]
    d = tip_direction(theta, beta, xp=ca)
    residual = equilibrium_residual(unit_moment, theta, beta, f_max * f_hat,
                                    gravity=moment_gravity, payload=0.0, xp=ca)
    f_lo = robot.min_tension / f_max
    g = ca.vertcat(residual / torque_scale, (f_hat[0] - f_lo) * (f_hat[1] - f_lo),
                   joint_cone_margin(robot, theta, beta, xp=ca))
    f = ca.sumsqr(d - target) + EFFORT_WEIGHT * ca.sumsqr(f_hat)
    box = min(robot.joint_limit + BOX_MARGIN, math.pi / 2)
    pre = ((robot.antagonist_pretension - robot.min_tension) / f_max) ** 2
    lbx = np.array([-box, -box, f_lo, f_lo, f_lo])
    ubx = np.array([box, box, 1.0, 1.0, 1.0])
    lbg = np.array([0.0, 0.0, -np.inf, 0.0])
    ubg = np.array([0.0, 0.0, pre, np.inf])

    lam_x, lam_g = ca.SX.sym("lam_x", NX), ca.SX.sym("lam_g", NG)
    primal = ca.vertcat(ca.fmax(0, g - ca.DM(ubg)), ca.fmax(0, ca.DM(lbg) - g),
                        ca.fmax(0, x - ca.DM(ubx)), ca.fmax(0, ca.DM(lbx) - x))
    dual = ca.gradient(f, x) + ca.jtimes(g, x, lam_g, True) + lam_x

    ops = CasadiOps(ca)
    # the pose at x: direction, spool angles, moment arms, tendon torque for balance,
    # whether tensions hold it and the least-effort ones (the second objective level)
    needed = -equilibrium_residual(unit_moment, theta, beta, ca.DM.zeros(3),
                                   gravity=moment_gravity, payload=0.0, xp=ca)
    jac = tendon_jacobian(robot, theta, beta, xp=ca)
    rows = [[jac[i, 0], jac[i, 1]] for i in range(3)]
    ok, tensions = least_of(tension_ends(rows, [needed[0], needed[1]], f_max,
                                         robot.antagonist_pretension, ops, robot.min_tension), ops)
    pose = ca.vertcat(d, spool_angles(robot, theta, beta, xp=ca), ca.vec(jac), needed, ok, *tensions)
    evaluate = ca.Function(EVALUATE_NAME, [x, p, lam_x, lam_g],
                           [ca.vertcat(ca.mmax(primal), ca.mmax(ca.fabs(dual))), ca.densify(pose)])
    return IKProblem(robot, {"x": x, "p": p, "f": f, "g": g}, lbx, ubx, lbg, ubg, f_max,
                     torque_scale, evaluate)


__all__ = ["EFFORT_WEIGHT", "NG", "NP", "NX", "POSE_SIZE", "IKProblem", "Pose", "ik_problem"]
