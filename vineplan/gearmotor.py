"""The spool gearmotor: what a PWM pulse does to a spool angle, and the pulse for an angle.

One model for the supervisor (which has no spool encoders and turns IK spool angles into
``MotorPWM`` pulses with it, then integrates its own pulses as its estimate) and the
simulator (which turns the same pulses into spool motion). The paper's motors are
Pololu 700:1 plastic planetary gearmotors driven by a DRV8838 at 3.3 V (Sec. V-A), with
a command of motor, PWM duty and duration (Sec. V-B).

Model: a brushed DC motor with a linear torque-speed line, scaled by the duty (average
voltage), behind a gearbox that does not back-drive. Winding in (duty > 0) against a
tendon load torque ``load`` (N*m at the spool, >= 0, resisting winding in)::

    speed = free_speed * (duty - load / stall_torque)      if that is > 0, else 0 (stalled)

Paying out (duty < 0): ``speed = free_speed * duty`` (the load would help, but the
700:1 gearbox does not back-drive, so the motor sets the pace). Below ``min_duty`` in
magnitude the gearbox friction holds the motor still.

>>> gm = Gearmotor(stall_torque=0.013, free_speed=3.35)
>>> round(gm.speed(1.0), 3), gm.speed(0.5, load=0.0065)
(3.35, 0.0)
>>> round(Gearmotor(stall_torque=0.013).speed(1.0), 4)   # 25 rpm
2.618
>>> duty, duration = gm.pulse_for(2.0, duty=0.8)
>>> round(gm.turn(duty, duration), 9)
2.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vineplan.errors import InvalidInputError

#: Free-run spool speed at full duty and 3.3 V, rad/s. Estimate (the simulator's, sims/
#: device.py): Pololu's sub-micro 700:1 plastic planetary gearmotor at about 25 rpm
#: at 3.3 V; 25 rpm = 2.618 rad/s. The paper gives no speed.
FREE_SPEED_RAD_S = 25.0 * 2.0 * math.pi / 60.0

#: Smallest |duty| that turns the motor. 0 by default (the simulator's model has no
#: break-away); a hardware calibration may set it (a 700:1 plastic gearbox's static
#: friction and cogging need some duty to break away: estimate ~0.1).
MIN_DUTY = 0.0


@dataclass(frozen=True)
class Gearmotor:
    """One spool gearmotor. ``stall_torque`` N*m at the spool (full duty), ``free_speed``
    rad/s at the spool (full duty, no load), ``min_duty`` the break-away duty (0..1)."""

    stall_torque: float
    free_speed: float = FREE_SPEED_RAD_S
    min_duty: float = MIN_DUTY

    def __post_init__(self) -> None:
        for name in ("stall_torque", "free_speed"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InvalidInputError(name, v, "a finite number > 0")
        if not 0.0 <= self.min_duty < 1.0:
            raise InvalidInputError("min_duty", self.min_duty, "a fraction in [0, 1)")

    @classmethod
    def of(cls, robot: Any, **changes: float) -> Gearmotor:
        """The gearmotor of a :class:`~vineplan.robot.Robot` (its measured stall torque)."""
        return cls(stall_torque=float(robot.stall_torque), **changes)

    def speed(self, duty: float, load: float = 0.0) -> float:
        """Spool speed (rad/s, positive winding in) at ``duty`` (-1..1) against ``load``
        (N*m at the spool, >= 0: the tendon's pull resists winding in)."""
        _check_duty(duty)
        if duty == 0.0 or abs(duty) < self.min_duty:
            return 0.0
        if duty < 0.0:
            return self.free_speed * duty
        return max(0.0, self.free_speed * (duty - max(0.0, load) / self.stall_torque))

    def stalls(self, duty: float, load: float) -> bool:
        """True if the motor cannot turn at ``duty`` against ``load`` (commanded but still)."""
        return duty > 0.0 and duty >= self.min_duty and self.speed(duty, load) == 0.0

    def turn(self, duty: float, duration_s: float, load: float = 0.0) -> float:
        """Spool angle (rad) one pulse turns: ``speed(duty, load) * duration_s``."""
        if not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise InvalidInputError("duration_s", duration_s, "seconds >= 0")
        return self.speed(duty, load) * duration_s

    def pulse_for(self, angle: float, *, duty: float = 0.8, load: float = 0.0) -> tuple[float, float]:
        """``(duty, duration_s)`` that turns the spool by ``angle`` rad (signed) at |duty|
        against ``load``; ``(0.0, 0.0)`` for a zero angle. Raises InvalidInputError when
        the motor stalls at that duty and load (no duration turns it)."""
        if not math.isfinite(angle):
            raise InvalidInputError("angle", angle, "a finite spool angle, rad")
        if angle == 0.0:
            return 0.0, 0.0
        d = math.copysign(abs(duty), angle)
        v = self.speed(d, load if angle > 0 else 0.0)
        if v == 0.0:
            raise InvalidInputError("duty", duty, f"a duty that turns the motor against "
                                                  f"{load:.3g} N*m (it stalls)")
        return d, abs(angle / v)


def _check_duty(duty: float) -> None:
    if not (isinstance(duty, int | float) and math.isfinite(duty) and -1.0 <= duty <= 1.0):
        raise InvalidInputError("duty", duty, "a number in [-1, 1]")


__all__ = ["FREE_SPEED_RAD_S", "MIN_DUTY", "Gearmotor"]
