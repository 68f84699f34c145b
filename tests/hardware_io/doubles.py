"""A richer test double than FakePort: every telemetry field the wire carries."""

from __future__ import annotations

import dataclasses
import math

from tests.port.fake_port import FakePort
from vineplan import port as P


class SensorPort(FakePort):
    """FakePort plus an IMU sample in every report, a DHT22 reading every 50th, tip-link
    quality, a base encoder that counts the fed material and a brace that follows."""

    counts_per_m = 1000

    def __init__(self) -> None:
        super().__init__()
        self.n = 0
        self.feed_rate = 0.0
        self.released = 0.0
        self.extend = False

    def send(self, command: P.Command) -> None:
        super().send(command)
        if isinstance(command, P.Feed):
            self.feed_rate = command.rate_m_s
        elif isinstance(command, P.Brace):
            self.extend = command.extend
        elif isinstance(command, (P.EStop,)):
            self.feed_rate = 0.0

    def poll(self, timeout_s: float) -> P.Telemetry | None:
        tm = super().poll(timeout_s)
        if tm is None:
            return None
        self.n += 1
        self.released += self.feed_rate * self.period_s
        a = 0.1 * math.sin(0.5 * tm.t)
        imu = P.ImuSample((math.cos(a), 0.0, 0.0, math.sin(a)), (0.0, 0.0, 0.05),
                          (0.01, -0.02, 0.0), (20e-6, 0.0, -40e-6), (3, 3, 2, 1))
        env = P.Environment(17.2, 0.394) if self.n % 50 == 1 else None
        brace = P.BraceState.EXTENDED if self.extend else P.BraceState.RETRACTED
        return dataclasses.replace(
            tm, imu=imu, environment=env, link_quality=0.9, brace=brace,
            released_length_m=self.released,
            encoder_count=round(self.released * self.counts_per_m))
