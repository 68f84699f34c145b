"""Growth of the everting body: tail tension through bends and the pressure it needs.

Pure functions of the robot model. A vine robot grows when the pressure force at the
tip, ``P A_b / 2`` (paper Sec. IV-B), beats the eversion threshold and the tension of
the tail material dragged through the already-grown body. Each bend of total angle
``phi`` multiplies the tail tension by the capstan factor ``exp(mu phi)``.
"""

from __future__ import annotations

import math

from vineplan.errors import InvalidInputError
from vineplan.robot import Robot


def tail_tension(robot: Robot, total_turn: float, friction: float | None = None) -> float:
    """Tail tension (N) at the tip after bends summing to ``total_turn`` (rad).

    Capstan model ``T = T0 exp(mu * total_turn)``, T0 the robot's ``tail_base_tension``,
    ``mu`` = ``friction`` or the robot's ``wall_friction``.
    """
    mu = robot.wall_friction if friction is None else float(friction)
    if not math.isfinite(total_turn) or total_turn < 0:
        raise InvalidInputError("total_turn", total_turn, "a finite angle >= 0 rad")
    if not math.isfinite(mu) or mu < 0:
        raise InvalidInputError("friction", friction, "a finite coefficient >= 0")
    return robot.tail_base_tension * math.exp(mu * total_turn)


def growth_pressure(robot: Robot, tension: float) -> float:
    """Pressure (Pa) the body needs to grow against a tail tension (N).

    ``P = P_yield + 2 T / A_b`` (from ``F_p = P A_b / 2``).
    """
    if not math.isfinite(tension) or tension < 0:
        raise InvalidInputError("tension", tension, "a finite tension >= 0 N")
    return robot.yield_pressure + 2.0 * tension / robot.body_area


def max_total_turn(robot: Robot, friction: float | None = None) -> float:
    """Largest accumulated bending (rad) the robot can grow through at ``max_pressure``."""
    mu = robot.wall_friction if friction is None else float(friction)
    t_max = (robot.max_pressure - robot.yield_pressure) * robot.body_area / 2.0
    if t_max <= robot.tail_base_tension:
        return 0.0
    if mu == 0:
        return math.inf
    return math.log(t_max / robot.tail_base_tension) / mu
