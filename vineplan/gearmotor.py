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
magnitude the gearbox friction holds the motor still. The plastic gearbox wears (the
decaying blocked force of Sec. VI-B): ``wear_per_hour`` is the fraction of stall torque
it loses per hour run (0 by default), and :meth:`Gearmotor.available_torque` is the
stall torque after a run time; ``speed(..., torque=)`` takes that (or a jammed
gearbox's 0) in place of the rated ``stall_torque``.

>>> gm = Gearmotor(stall_torque=0.013, free_speed=3.35)
>>> round(gm.speed(1.0), 3), gm.speed(0.5, load=0.0065)
(3.35, 0.0)
>>> round(Gearmotor(stall_torque=0.013).speed(1.0), 4)   # 25 rpm
2.618
>>> duty, duration = gm.pulse_for(2.0, duty=0.8)
>>> round(gm.turn(duty, duration), 9)
2.0
>>> worn = Gearmotor(stall_torque=0.013, wear_per_hour=0.1)
>>> round(worn.available_torque(3600.0), 4)          # an hour run: a tenth lost
0.0117
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vineplan.errors import InvalidInputError

#: Free-run spool speed at full duty and 3.3 V, rad/s. Estimate: Pololu's sub-micro
#: 700:1 plastic planetary gearmotor family at about 25 rpm at 3 V; 25 rpm = 2.618
#: rad/s. The paper gives no speed.
FREE_SPEED_RAD_S = 25.0 * 2.0 * math.pi / 60.0

#: Smallest |duty| that turns the motor. 0 by default (the simulator's model has no
#: break-away); a hardware calibration may set it (a 700:1 plastic gearbox's static
#: friction and cogging need some duty to break away: estimate ~0.1).
MIN_DUTY = 0.0

#: Largest fraction of stall torque the gearbox's wear takes (estimate: the simulator's
#: floor, so a long-run motor keeps a tenth of its torque rather than none).
MAX_WEAR = 0.9


@dataclass(frozen=True)
class Gearmotor:
    """One spool gearmotor. ``stall_torque`` N*m at the spool (full duty, new gearbox),
    ``free_speed`` rad/s at the spool (full duty, no load), ``min_duty`` the break-away
    duty (0..1), ``wear_per_hour`` the fraction of stall torque the gearbox loses per
    hour run (1/h, >= 0; 0: no wear)."""

    stall_torque: float
    free_speed: float = FREE_SPEED_RAD_S
    min_duty: float = MIN_DUTY
    wear_per_hour: float = 0.0

    def __post_init__(self) -> None:
        for name in ("stall_torque", "free_speed"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InvalidInputError(name, v, "a finite number > 0")
        if not 0.0 <= self.min_duty < 1.0:
            raise InvalidInputError("min_duty", self.min_duty, "a fraction in [0, 1)")
        w = self.wear_per_hour
        if not (isinstance(w, int | float) and math.isfinite(w) and w >= 0.0):
            raise InvalidInputError("wear_per_hour", w, "a fraction per hour >= 0")

    @classmethod
    def of(cls, robot: Any, **changes: float) -> Gearmotor:
        """The gearmotor of a :class:`~vineplan.robot.Robot` (its measured stall torque)."""
        return cls(stall_torque=float(robot.stall_torque), **changes)

    def available_torque(self, run_time_s: float = 0.0) -> float:
        """Stall torque (N*m at the spool) after ``run_time_s`` s of running: less
        ``wear_per_hour`` of it per hour, at most :data:`MAX_WEAR` of it lost."""
        wear = min(MAX_WEAR, self.wear_per_hour * run_time_s / 3600.0)
        return self.stall_torque * (1.0 - wear)

    def speed(self, duty: float, load: float = 0.0, *, torque: float | None = None) -> float:
        """Spool speed (rad/s, positive winding in) at ``duty`` (-1..1) against ``load``
        (N*m at the spool, >= 0: the tendon's pull resists winding in). ``torque``: the
        stall torque now (N*m, e.g. :meth:`available_torque`; <= 0 a jammed gearbox,
        which cannot wind in), default ``stall_torque``."""
        _check_duty(duty)
        if duty == 0.0 or abs(duty) < self.min_duty:
            return 0.0
        if duty < 0.0:
            return self.free_speed * duty
        tau = self.stall_torque if torque is None else torque
        if tau <= 0.0:
            return 0.0
        return max(0.0, self.free_speed * (duty - max(0.0, load) / tau))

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


__all__ = ["FREE_SPEED_RAD_S", "MAX_WEAR", "MIN_DUTY", "Gearmotor"]
