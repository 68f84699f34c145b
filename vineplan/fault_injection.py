"""Fault injection for dry runs: ``KIND@SECONDS`` specs and a port wrapper for link faults.

Robot faults (a stalled motor, a snapped tendon, a pressure leak, a frozen IMU) belong to
the simulator's world and are handed to it; link faults (the link drops, the host's
heartbeat stops, bit flips on the line) sit between the host and any port, so
:class:`LinkFaults` wraps one. Times are on the port's clock (s).

>>> parse_inject("link-drop@12.5")
('link-drop', 12.5)
>>> parse_inject("gremlins@3")
Traceback (most recent call last):
...
vineplan.errors.InvalidInputError: inject='gremlins@3': expected KIND@SECONDS with KIND one of link-drop, heartbeat-stop, line-noise, motor-stall, tendon-snap, pressure-leak, imu-freeze
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from vineplan import port as P
from vineplan.errors import InvalidInputError, LinkError

LINK_FAULTS = ("link-drop", "heartbeat-stop", "line-noise")
ROBOT_FAULTS = ("motor-stall", "tendon-snap", "pressure-leak", "imu-freeze")
FAULT_KINDS = LINK_FAULTS + ROBOT_FAULTS

#: the state each injected fault is documented to end a mission in (docs/supervisor.md)
EXPECTED_END = {
    "link-drop": "safe", "heartbeat-stop": "safe", "line-noise": "done",
    "motor-stall": "aborted", "tendon-snap": "aborted", "pressure-leak": "aborted",
    "imu-freeze": "aborted",
}


def parse_inject(text: str) -> tuple[str, float]:
    """``"KIND@SECONDS"`` -> (kind, seconds); an InvalidInputError names what is allowed."""
    kind, _, at = str(text).partition("@")
    expected = f"KIND@SECONDS with KIND one of {', '.join(FAULT_KINDS)}"
    try:
        seconds = float(at)
    except ValueError:
        raise InvalidInputError("inject", text, expected) from None
    if kind not in FAULT_KINDS or not math.isfinite(seconds) or seconds < 0:
        raise InvalidInputError("inject", text, expected)
    return kind, seconds


class LinkFaults:
    """A :class:`~vineplan.port.RobotPort` wrapper that breaks the link at given times.

    ``faults`` : {kind: port time (s)} for kinds in :data:`LINK_FAULTS`. From its time on,
    ``link-drop`` loses every command (``send`` raises LinkError) and every report (the
    robot behind keeps running on its own clock); ``heartbeat-stop`` swallows the host's
    Heartbeat commands; ``line-noise`` flips bits for ``noise_window_s``: a CRC-checked
    frame with a flip is dropped (``drop_rate`` of the reports) and, rarely
    (``corrupt_rate``), a flipped pressure field gets through as NaN. Other attributes
    (``truth``, ...) pass through to the wrapped port.
    """

    def __init__(self, port: P.RobotPort, faults: dict[str, float] | None = None, *,
                 seed: int = 0, noise_window_s: float = 2.0, drop_rate: float = 0.3,
                 corrupt_rate: float = 0.05):
        faults = dict(faults or {})
        for kind in faults:
            if kind not in LINK_FAULTS:
                raise InvalidInputError("fault", kind, f"one of {', '.join(LINK_FAULTS)}")
        self.inner, self.faults = port, faults
        self.rng = np.random.default_rng(seed)
        self.noise_window_s, self.drop_rate, self.corrupt_rate = noise_window_s, drop_rate, corrupt_rate
        self.dropped = False  # set by hand (tests) or by a link-drop time

    def _on(self, kind: str) -> bool:
        t = self.faults.get(kind)
        if t is None or self.inner.now() < t:
            return False
        return kind != "line-noise" or self.inner.now() < t + self.noise_window_s

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    @property
    def capabilities(self) -> P.Capabilities:
        return self.inner.capabilities

    def now(self) -> float:
        return self.inner.now()

    def close(self) -> None:
        self.inner.close()

    def send(self, command: P.Command) -> None:
        P.check_command(command)
        if self.dropped or self._on("link-drop"):
            raise LinkError(f"link dropped (t={self.inner.now():.3f} s)")
        if isinstance(command, P.Heartbeat) and self._on("heartbeat-stop"):
            return
        self.inner.send(command)

    def poll(self, timeout_s: float) -> P.Telemetry | None:
        tm = self.inner.poll(timeout_s)
        if tm is None:
            return None
        if self.dropped or self._on("link-drop"):
            return None
        if self._on("line-noise"):
            u = self.rng.random()
            if u < self.drop_rate:
                return None
            if u < self.drop_rate + self.corrupt_rate:
                return dataclasses.replace(tm, pressure_pa=math.nan)
        return tm


__all__ = ["EXPECTED_END", "FAULT_KINDS", "LINK_FAULTS", "ROBOT_FAULTS", "LinkFaults",
           "parse_inject"]
