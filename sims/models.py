"""The project's device and planner models, as the simulator binds them: one place.

Everything the simulator computes about the robot comes from ``vineplan``:
kinematics (tendon paths, joint cone, device frame, tip direction), statics (tendon,
gravity and stiffness torques, the roll of the unbraced body), growth (capstan tail
tension, growth pressure) and the planner's transition rules (which way on the tip
takes, the rigid tip's play in a pipe). This module is the only place that says
*which* function of the core serves the simulator, so a model change in the core is a
one-line change here and the simulator never keeps a copy.

The one thing added here is an input, not a model: the roll stiffness the statics'
roll model is given at the body's current pressure (:func:`roll_stiffness_at`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vineplan import growth, kinematics, statics, transitions
from vineplan.robot import Robot

# ------------------------------------------------------------------ kinematics
#: tendon shortening s_j = L_straight - L_j (m), (3,): right, left, up; spool angle
#: r_m phi_j = s_j keeps tendon j exactly taut (kinematics.tendon_lengths)
tendon_shortening = kinematics.tendon_shortening
tip_direction = kinematics.tip_direction
#: tilt (rad) of the tip axis from the device axis; the joint cone is tilt <= joint_limit
#: (the test of kinematics.in_joint_cone)
tilt_angle = kinematics.tilt_angle
device_frame = kinematics.device_frame
joint_rotation = kinematics.joint_rotation

# ------------------------------------------------------------------ statics
equilibrium_residual = statics.equilibrium_residual
gravity_moment = statics.gravity_moment
STANDARD_GRAVITY = statics.STANDARD_GRAVITY

#: the body's torsional stiffness is taken to scale with its pressure down to this
#: fraction of the robot's ``roll_stiffness`` (at 0 Pa: a vented body barely resists twist)
VENTED_ROLL_FRACTION = 0.02


def roll_stiffness_at(robot: Robot, pressure_pa: float) -> float:
    """Roll stiffness (N*m/rad) of the unbraced body at body pressure ``pressure_pa``.

    The robot's ``roll_stiffness`` is estimated for the inflated body at its operating
    pressure (docs/robot_model.md). An inflated thin tube resists twist by its wall
    tension, so its torsional (wrinkling) stiffness scales with the pressure; the
    simulator scales it by ``P / P_operating`` (capped at 1, at least
    :data:`VENTED_ROLL_FRACTION`). Estimate, documented in docs/simulator.md: it is why
    the paper vented the body (0 kPa) and braced before steering up (Sec. VII-C), while
    it steered its pressurised maze turns unbraced (Sec. VII-B).
    """
    share = max(VENTED_ROLL_FRACTION, min(1.0, pressure_pa / robot.operating_pressure))
    return robot.roll_stiffness * share


def roll_equilibrium(robot: Robot, theta: float, beta: float, gravity: Any,
                     pipe_diameter: float, pressure_pa: float) -> float:
    """Roll (rad; positive lifts the device's right side, statics' convention) the
    unbraced body settles at for joint angles (theta, beta) under ``gravity`` (3,)
    m/s^2 in the unrolled frame {2}, by :func:`vineplan.statics.roll_equilibrium` with
    the roll stiffness at the body's pressure (:func:`roll_stiffness_at`)."""
    body = robot.with_(roll_stiffness=roll_stiffness_at(robot, pressure_pa))
    return float(statics.roll_equilibrium(body, theta, beta, np.asarray(gravity, dtype=float),
                                          pipe_diameter).roll)


# ------------------------------------------------------------------ growth
def growth_needed_pressure(robot: Robot, capstan_exponent: float, extra_force: float = 0.0) -> float:
    """Pressure (Pa) the body needs to grow: capstan tail tension after bends of
    ``sum(mu phi)`` (growth.tail_tension with friction 1, as the planner's route
    tension) plus ``extra_force`` (N: obstructions, brace drag), through
    :func:`vineplan.growth.growth_pressure`."""
    tension = growth.tail_tension(robot, max(0.0, capstan_exponent), friction=1.0)
    return growth.growth_pressure(robot, tension + max(0.0, extra_force))


# ------------------------------------------------------------------ transition rules
#: largest tilt (rad) of the unsteered rigid tip section in a pipe of a diameter: the
#: walls' cone about the lumen's axis
tip_play = transitions.tip_play
#: which way on the tip takes (the simulator's unsteered tip finds its droop from the
#: same statics as transitions.passive_tip_direction: tests/sims/test_agreement.py)
branch_taken = transitions.branch_taken


def transition_table(network: Any, robot: Robot) -> Any:
    """The planner's table of every transition (:func:`vineplan.feasibility.transition_table`)."""
    from vineplan.feasibility import transition_table as table

    return table(network, robot)


def junction_fits(robot: Robot, turn_deg: int, d_in_mm: int, d_out_mm: int,
                  radius_mm: int = 0) -> bool:
    """Whether the rigid sections get through a junction of that shape (``radius_mm``:
    the bend's centreline radius, 0 sharp): the planner's
    :func:`vineplan.manoeuvre.junction_fits` (imported when first needed: OMPL, fcl)."""
    from vineplan.manoeuvre import junction_fits as fits

    return bool(fits(robot, turn_deg, d_in_mm, d_out_mm, radius_mm).fits)
