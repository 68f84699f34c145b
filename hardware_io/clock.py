"""The shared time-scaled clock of a dry run through the virtual device.

A dry run puts the simulator behind the virtual device (hardware_io.virtual) and the
host's link (hardware_io.link) in one process, both on a clock ``speed`` times the wall
clock, so that all timing (heartbeat periods, the dead man, motor durations, the
supervisor's timeouts) stays in proportion. Two things in that process are not the
robot's time and must not look like it:

- the process stalls (the machine is loaded, the interpreter collects garbage): every
  thread stops, and the first to read a plain scaled clock afterwards sees a jump of
  ``speed`` times the stall, in which neither end could send a heartbeat;
- the simulator behind the device falls behind the scaled clock (a braced steer's joint
  equilibrium): the device is busy computing what its world did and neither reads the
  host's heartbeats nor sends its reports.

A real robot has neither: its world does not wait for the computer. So
:class:`ScaledClock`, shared by both ends, runs at ``speed`` times the wall clock but

- never advances more than ``max_step_s`` wall seconds (times ``speed``) between two
  reads (the rest of a gap is a stall: the clock is frozen through it), and
- never runs more than ``lead_s`` (clock seconds) ahead of the world's progress, which
  the device reports with :meth:`ScaledClock.held_to` after each of its steps.

Both only slow the clock down: the dry run takes longer, nothing happens out of
proportion. A link that is really lost (no heartbeat from the host while the world goes
on, no report from the device) still trips both ends' watchdogs, which count on this
clock. Hardware has no such clock: the link's default is the monotonic clock times
``speed`` (1).

``wall`` may be injected (tests jump it to simulate a stall).

>>> wall = [0.0]
>>> clk = ScaledClock(10.0, max_step_s=0.05, wall=lambda: wall[0])
>>> wall[0] = 0.01; round(clk.now(), 6)         # 10 ms of wall time: 0.1 s of clock
0.1
>>> wall[0] = 30.0; round(clk.now(), 6)         # a 30 s stall counts as 50 ms at most
0.6
>>> round(clk.frozen_s, 6)
29.94
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

from vineplan.errors import InvalidInputError

#: the longest wall gap between two reads taken as running time (s): the device thread
#: reads the clock every 2 ms when idle, the link's threads every few ms; a longer gap
#: is a stall of the process (estimate; a smaller value only slows a dry run)
MAX_STEP_S = 0.05
#: how far (clock s) the clock may run ahead of the world's reported progress: a few of
#: the virtual device's 20 ms steps at x10, well under its dead man (2.5 s of clock)
#: and the host's link silence limit (estimate)
LEAD_S = 0.5


class ScaledClock:
    """``speed`` x the wall clock, frozen through stalls and while the world catches
    up (module docstring). ``now()`` (s since construction) is thread-safe and
    non-decreasing. ``frozen_s``: wall seconds not counted (stalls); ``held_s``: clock
    seconds the world's progress held back."""

    def __init__(self, speed: float = 1.0, *, max_step_s: float = MAX_STEP_S,
                 lead_s: float = LEAD_S, wall: Callable[[], float] = time.monotonic):
        for name, value in (("speed", speed), ("max_step_s", max_step_s), ("lead_s", lead_s)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidInputError(name, value, "a finite number > 0")
        self.speed = float(speed)
        self.max_step_s = float(max_step_s)
        self.lead_s = float(lead_s)
        self._wall = wall
        self._lock = threading.Lock()
        self._last = wall()
        self._t = 0.0
        self._bound = math.inf
        self.frozen_s = 0.0
        self.held_s = 0.0

    def now(self) -> float:
        """Clock time, s."""
        with self._lock:
            w = self._wall()
            dw = max(0.0, w - self._last)
            self._last = w
            if dw > self.max_step_s:
                self.frozen_s += dw - self.max_step_s
                dw = self.max_step_s
            t = self._t + dw * self.speed
            if t > self._bound:
                self.held_s += t - max(self._bound, self._t)
                t = max(self._bound, self._t)
            self._t = t
            return t

    __call__ = now

    def held_to(self, progress: float) -> None:
        """The world has been computed up to clock time ``progress`` (s): the clock may
        run to ``progress + lead_s`` until the next report."""
        with self._lock:
            self._bound = float(progress) + self.lead_s

    def release(self) -> None:
        """No world holds the clock any more (the device stopped)."""
        with self._lock:
            self._bound = math.inf


__all__ = ["LEAD_S", "MAX_STEP_S", "ScaledClock"]
