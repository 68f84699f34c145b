"""The body's air supply: the electronic pressure regulator (Proportion-Air QB3,
paper Sec. VII-A) and leaks.

The regulator drives the body pressure to its set point as a first-order system with
time constant ``tau_s`` (estimate 0.5 s: the body volume fills through the supply
tube). A leak vents the body at ``leak_per_s`` (1/s of the pressure); the regulator's
flow then holds it only at ``sp / (1 + tau leak)``. Both are linear, so any step is
exact (closed form), however long.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Pneumatics:
    tau_s: float = 0.5
    set_point_pa: float = 0.0
    pressure_pa: float = 0.0
    leak_per_s: float = 0.0

    def equilibrium(self) -> float:
        return self.set_point_pa / (1.0 + self.tau_s * self.leak_per_s)

    def advance(self, dt: float) -> None:
        rate = 1.0 / self.tau_s + self.leak_per_s
        eq = self.equilibrium()
        p = eq + (self.pressure_pa - eq) * math.exp(-rate * dt)
        # within a micro-pascal it is at its equilibrium (and stays there: settled)
        self.pressure_pa = eq if abs(p - eq) < 1e-6 else p

    @property
    def settled(self) -> bool:
        return abs(self.pressure_pa - self.equilibrium()) < 1e-6
