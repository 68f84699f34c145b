"""The bracing mechanism in rigid segment 2 (paper Sec. V-A, Fig. 5c).

Three legs driven through a rotation-to-linear mechanism extend to the pipe wall; it
takes ``extend_time_s`` to extend and ``retract_time_s`` to retract (estimate 5 s
each: the paper's Fig. 10 sequence braces between t = 0 and t = 10 s and steers at
t = 20 s). Extended, it grips when the pipe's inner diameter is within its reach
(from the shell's ``outer_diameter`` to the extended ``brace_diameter``, 61 mm, paper
Sec. V-A). While it grips, the body cannot roll; it drags on the wall while the body
grows (``drag_n``, estimate 1.0 N: the paper grew braced at 5.5 kPa, Fig. 10, so the
drag is below the 5.4 N the pressure gives).
"""

from __future__ import annotations

from dataclasses import dataclass

from vineplan.port import BraceState
from vineplan.robot import Robot


@dataclass
class Brace:
    """State of the brace; ``progress`` 0 (retracted) .. 1 (extended)."""

    robot: Robot
    extend_time_s: float = 5.0
    retract_time_s: float = 5.0
    drag_n: float = 1.0
    progress: float = 0.0
    target: bool = False
    can_grip: bool = True          # False: the brace-fails-to-grip fault

    def command(self, extend: bool) -> None:
        self.target = bool(extend)

    def advance(self, dt: float) -> None:
        if self.target and self.progress < 1.0:
            self.progress = min(1.0, self.progress + dt / self.extend_time_s)
        elif not self.target and self.progress > 0.0:
            self.progress = max(0.0, self.progress - dt / self.retract_time_s)

    def next_event(self, t: float) -> float:
        """Time the brace reaches its commanded state (inf: it is there)."""
        if self.target and self.progress < 1.0:
            return t + (1.0 - self.progress) * self.extend_time_s
        if not self.target and self.progress > 0.0:
            return t + self.progress * self.retract_time_s
        return float("inf")

    @property
    def state(self) -> BraceState:
        if self.target:
            return BraceState.EXTENDED if self.progress >= 1.0 else BraceState.EXTENDING
        return BraceState.RETRACTED if self.progress <= 0.0 else BraceState.RETRACTING

    def grips(self, pipe_diameter: float) -> bool:
        """Whether the extended legs hold the wall of a pipe of ``pipe_diameter`` (m)."""
        return (self.can_grip and self.target and self.progress >= 1.0
                and self.robot.outer_diameter <= pipe_diameter <= self.robot.brace_diameter)

    def drag(self, pipe_diameter: float) -> float:
        """Axial force (N) the brace opposes growth with."""
        return self.drag_n if self.grips(pipe_diameter) else 0.0
