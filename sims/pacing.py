"""Pacing a simulator to the wall clock: real time, or a fixed multiple of it.

The simulator's clock runs only when polled and never waits. A host that must see it
at a real pace (the virtual serial device, a demo) wraps it in :class:`Paced`: each
``poll`` first lets simulated time catch up with ``factor`` times the wall time since
the start, sleeping as needed, then polls. ``clock`` and ``sleep`` may be injected
(tests), default ``time.monotonic`` and ``time.sleep``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from vineplan import port as P
from vineplan.errors import InvalidInputError

#: simulated seconds the pacer lets pass per wait at most
PACING_QUANTUM_S = 0.005


class Paced:
    """A RobotPort that paces ``port`` (a simulator) to ``factor`` x real time."""

    def __init__(self, port: P.RobotPort, factor: float = 1.0, *,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
            raise InvalidInputError("factor", factor, "a speed-up > 0 (1: real time)")
        self.port, self.factor = port, float(factor)
        self._clock, self._sleep = clock, sleep
        self._wall0, self._sim0 = clock(), port.now()

    @property
    def capabilities(self) -> P.Capabilities:
        return self.port.capabilities

    def send(self, command: P.Command) -> None:
        self.port.send(command)

    def now(self) -> float:
        return self.port.now()

    def close(self) -> None:
        self.port.close()

    def _due(self) -> float:
        """The simulated time the wall clock allows now."""
        return self._sim0 + (self._clock() - self._wall0) * self.factor

    def poll(self, timeout_s: float) -> P.Telemetry | None:
        """As the port's ``poll``, but simulated time never runs ahead of ``factor`` x
        the wall time since the start: it sleeps until the wall clock allows more."""
        timeout = float(timeout_s)
        if not (math.isfinite(timeout) and timeout >= 0):
            raise InvalidInputError("timeout_s", timeout_s, "finite seconds >= 0")
        end = self.port.now() + timeout
        while True:
            now = self.port.now()
            due = self._due()
            if due > now + 1e-12:
                tm = self.port.poll(min(end, due) - now)
                if tm is not None:
                    return tm
            if self.port.now() >= end - 1e-12:
                return None
            wait = (min(end, self.port.now() + PACING_QUANTUM_S) - self._due()) / self.factor
            if wait > 0:
                self._sleep(wait)
