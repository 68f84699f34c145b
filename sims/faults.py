"""Faults to inject, at a time or at an arc length of the tip: scheduled events.

Each fault is a frozen description with ``at_t`` (s, simulated) or ``at_arc`` (m of tip
arc from the start), whichever comes first (neither: at the start). When it falls due
the simulator calls :meth:`FaultSpec.apply`, which changes one component through its
own public state or wraps it (the IMU); the physics has no fault flags of its own.
How each shows in the telemetry, as it would on the hardware:

========================  ==================================================================
``MotorStall(m)``         the gearbox jams: commanded motor m reports ``stalled`` and
                          ``Fault.MOTOR_STALL``, the tip does not move (IMU unchanged)
``TendonSnap(m)``         tendon m carries nothing: its motor runs free (never stalls), the
                          tip relaxes towards the pipe axis / its droop (IMU)
``PressureLeak(rate)``    body pressure falls below the set point (``PRESSURE_LOW``),
                          growth stops (released length stops increasing)
``ImuFrozen()``           the IMU sample stops changing (``IMU_STALE`` after 0.1 s)
``ImuNan()``              non-finite IMU numbers (``IMU_STALE`` at once)
``EncoderSlip(f)``        the encoder counts only ``1 - f`` of the material released: the
                          released length falls behind the commanded feed
``Obstruction(len, N)``   sand or rocks over ``len`` m ahead of the tip resist growth: the
                          released length stalls unless the pressure beats it
``TipWedged()``           the tip jams at the next node it reaches: growth stops there
``BraceNoGrip()``         the brace extends but does not hold: the body still rolls (IMU)
========================  ==================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vineplan.errors import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    from sims.sim import VineSim


@dataclass(frozen=True)
class FaultSpec:
    """Base: when the fault falls due (``at_t`` s or ``at_arc`` m; neither: at once)."""

    at_t: float | None = None
    at_arc: float | None = None

    def due(self, t: float, arc: float) -> bool:
        if self.at_t is None and self.at_arc is None:
            return True
        return ((self.at_t is not None and t + 1e-12 >= self.at_t)
                or (self.at_arc is not None and arc + 1e-12 >= self.at_arc))

    def apply(self, sim: VineSim) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def name(self) -> str:
        return type(self).__name__


def _motor(m: int) -> int:
    if not isinstance(m, int) or isinstance(m, bool) or not 0 <= m <= 2:
        raise InvalidInputError("motor", m, "0 (right), 1 (left) or 2 (up)")
    return m


@dataclass(frozen=True)
class MotorStall(FaultSpec):
    motor: int = 0

    def __post_init__(self) -> None:
        _motor(self.motor)

    def apply(self, sim: VineSim) -> None:
        sim.device.motors[self.motor].torque_scale = 0.0


@dataclass(frozen=True)
class TendonSnap(FaultSpec):
    motor: int = 0

    def __post_init__(self) -> None:
        _motor(self.motor)

    def apply(self, sim: VineSim) -> None:
        sim.device.motors[self.motor].tendon_intact = False


@dataclass(frozen=True)
class PressureLeak(FaultSpec):
    """Leak rate (1/s of the body pressure); 10/s holds only a sixth of the set point."""

    leak_per_s: float = 10.0

    def apply(self, sim: VineSim) -> None:
        sim.pneumatics.leak_per_s = float(self.leak_per_s)


@dataclass(frozen=True)
class ImuFrozen(FaultSpec):
    def apply(self, sim: VineSim) -> None:
        from sims.sensors import FrozenImu

        sim.imu = FrozenImu(sim.imu)


@dataclass(frozen=True)
class ImuNan(FaultSpec):
    def apply(self, sim: VineSim) -> None:
        from sims.sensors import NanImu

        sim.imu = NanImu(sim.imu)


@dataclass(frozen=True)
class EncoderSlip(FaultSpec):
    fraction: float = 0.3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fraction) and 0.0 <= self.fraction <= 1.0):
            raise InvalidInputError("fraction", self.fraction, "a fraction in [0, 1]")

    def apply(self, sim: VineSim) -> None:
        sim.encoder.slip = float(self.fraction)


@dataclass(frozen=True)
class Obstruction(FaultSpec):
    """Sand or rocks over ``length_m`` of the route from the tip (when due)."""

    length_m: float = 0.05
    resistance_n: float = 10.0

    def apply(self, sim: VineSim) -> None:
        s = sim.world.tip_arc
        sim.add_obstruction(s, s + float(self.length_m), float(self.resistance_n))


@dataclass(frozen=True)
class TipWedged(FaultSpec):
    """The next junction the tip reaches (from when due) jams it, whatever the steer."""

    def apply(self, sim: VineSim) -> None:
        world = sim.world

        def wedged(node, leg, tip_direction, headings, diameters):
            return None

        world.decide = wedged


@dataclass(frozen=True)
class BraceNoGrip(FaultSpec):
    def apply(self, sim: VineSim) -> None:
        sim.brace.can_grip = False


FAULT_TYPES: dict[str, type[FaultSpec]] = {
    t.__name__: t for t in (MotorStall, TendonSnap, PressureLeak, ImuFrozen, ImuNan,
                            EncoderSlip, Obstruction, TipWedged, BraceNoGrip)
}
