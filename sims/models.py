"""The project's device and planner models, as the simulator binds them: one place.

Everything the simulator computes about the robot comes from ``vineplan``:
kinematics (tendon paths, device frame, tip direction), statics (tendon, gravity and
stiffness torques, roll), growth (capstan tail tension, growth pressure) and the
planner's transition rules (which branch the tip takes). This module is the only place
that says *which* function of the core serves the simulator, so a model change in the
core is a one-line change here and the simulator never keeps a copy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vineplan import feasibility, growth, kinematics, statics
from vineplan.robot import Robot

# ------------------------------------------------------------------ kinematics
#: tendon shortening s_j (m), (3,): the length wound in to keep tendon j taut at
#: (theta, beta); r_m phi_j = s_j. (device-ik's ``tendon_lengths``: L_straight - L.)
def tendon_shortening(robot: Robot, theta: Any, beta: Any, xp: Any = np) -> Any:
    """Length (m) each tendon (right, left, up) is shortened at (theta, beta), (3,)."""
    return kinematics.tendon_shortening(robot, theta, beta, xp)


tip_direction = kinematics.tip_direction
device_frame = kinematics.device_frame


def in_joint_cone(robot: Robot, theta: float, beta: float) -> bool:
    """Whether (theta, beta) lies within the distal joint's limit (the rigid sections
    touch at ``joint_limit``): the tip's bend from the axis is at most the limit."""
    fn = getattr(kinematics, "in_joint_cone", None)
    if fn is not None:
        return bool(fn(robot, theta, beta))
    return bend_angle(theta, beta) <= robot.joint_limit + 1e-9


def bend_angle(theta: float, beta: float) -> float:
    """Angle (rad) between the tip direction and the device axis: acos(cos t cos b)."""
    return math.acos(max(-1.0, min(1.0, math.cos(theta) * math.cos(beta))))


# ------------------------------------------------------------------ statics
equilibrium_residual = statics.equilibrium_residual
gravity_moment = statics.gravity_moment
STANDARD_GRAVITY = statics.STANDARD_GRAVITY

#: torsional stiffness of the unbraced everted body about its axis (N*m/rad).
#: Estimate: a thin LDPE tube offers little twist resistance; chosen so the tip's own
#: weight (m c g = 0.0115 N*m) rolls the body over once the tip is raised beyond
#: about 25 deg, as the paper needed the brace to steer up (Sec. V-A, VII-C).
ROLL_STIFFNESS = 0.005


def roll_equilibrium(robot: Robot, theta: float, beta: float, gravity: Any,
                     pipe_diameter: float, roll0: float = 0.0) -> float:
    """Roll angle (rad, right-handed about the heading) the unbraced body settles at.

    ``gravity`` : (3,) m/s^2 in frame {2} of the unrolled device. Uses the statics
    module's ``roll_equilibrium`` when it exists; until then the local minimum of the
    potential ``k_roll phi^2 / 2 - M g . R(phi) d`` nearest ``roll0`` (M from
    :func:`vineplan.statics.gravity_moment`).
    """
    fn = getattr(statics, "roll_equilibrium", None)
    if fn is not None:
        return float(fn(robot, theta, beta, gravity, pipe_diameter))
    m = statics.gravity_moment(robot)
    d = kinematics.tip_direction(theta, beta)
    gx, gy = float(gravity[0]), float(gravity[1])
    dx, dy = float(d[0]), float(d[1])
    k = ROLL_STIFFNESS
    # rolling the device by phi about its z axis turns the tip's lateral offset (dx, dy)
    # of frame {2}; gravity stays put: U(phi) = k phi^2/2 - m g . (R(phi) (dx, dy))
    # Frame {2} is left-handed (x = z cross y), so a right-handed roll about z by phi
    # maps (x, y) -> (x cos phi + y sin phi, -x sin phi + y cos phi) in {2} components.

    def grad(phi: float) -> float:
        c, s = math.cos(phi), math.sin(phi)
        ex, ey = dx * c + dy * s, -dx * s + dy * c
        dex, dey = -dx * s + dy * c, -dx * c - dy * s
        return k * phi - m * (gx * dex + gy * dey)

    def hess(phi: float, h: float = 1e-6) -> float:
        return (grad(phi + h) - grad(phi - h)) / (2 * h)

    phi = roll0
    for _ in range(60):  # damped Newton, falling downhill where the Hessian is negative
        g = grad(phi)
        hh = hess(phi)
        step = -g / hh if hh > 1e-6 else -math.copysign(0.2, g if g != 0 else 1.0)
        step = max(-0.2, min(0.2, step))
        phi += step
        if abs(step) < 1e-10:
            break
    return max(-math.pi, min(math.pi, phi))


# ------------------------------------------------------------------ growth
def growth_needed_pressure(robot: Robot, capstan_exponent: float, extra_force: float = 0.0) -> float:
    """Pressure (Pa) the body needs to grow: capstan tail tension after bends of
    ``sum(mu phi)`` (growth.tail_tension with friction 1, as the planner's route
    tension) plus ``extra_force`` (N: obstructions, brace drag), through
    :func:`vineplan.growth.growth_pressure`."""
    tension = growth.tail_tension(robot, max(0.0, capstan_exponent), friction=1.0)
    return growth.growth_pressure(robot, tension + max(0.0, extra_force))


# ------------------------------------------------------------------ transition rules
passive_limit = feasibility.passive_limit


def branch_taken(robot: Robot, tip_direction: np.ndarray, branch_headings: np.ndarray,
                 branch_diameters: np.ndarray) -> int | None:
    """Which way on the tip takes at a node: index into ``branch_headings``, or None.

    ``tip_direction`` (3,) unit, world; ``branch_headings`` (B, 3) unit, world, each
    leaving the node; ``branch_diameters`` (B,) m. The planner's rule
    (``feasibility.branch_taken``) when it exists; until then: the way on whose heading
    is nearest the tip direction, taken if the device fits the pipe and the turn from
    the tip is within the tip's passive conformance; None (wedged) otherwise.
    """
    fn = getattr(feasibility, "branch_taken", None)
    if fn is not None:
        out = fn(robot, tip_direction, branch_headings, branch_diameters)
        return None if out is None else int(out)
    h = np.asarray(branch_headings, dtype=float)
    if not len(h):
        return None
    cosang = np.clip(h @ np.asarray(tip_direction, dtype=float), -1.0, 1.0)
    best = int(np.argmax(cosang))
    angle = math.acos(float(cosang[best]))
    if float(branch_diameters[best]) < robot.outer_diameter or angle > passive_limit(robot):
        return None
    return best


def passive_tip_direction(robot: Robot, heading: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """World direction (3,) of the unsteered tip arriving along ``heading``: the
    planner's ``feasibility.passive_tip_direction`` when it exists, else the heading
    (the pipe wall holds the unsteered tip on the axis)."""
    fn = getattr(feasibility, "passive_tip_direction", None)
    if fn is not None:
        return np.asarray(fn(robot, heading, gravity), dtype=float)
    h = np.asarray(heading, dtype=float)
    return h / np.linalg.norm(h)
