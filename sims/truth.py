"""Ground truth of the simulator: what the robot really does (tests and logs only).

:class:`Truth` is what :meth:`sims.VineSim.truth` returns and what the recorder writes
as a ``"truth"`` line (vineplan.recording); it never goes through the port.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Truth:
    """Ground truth at time ``t``: tip ``tip_position`` (3,) m and ``tip_heading`` (3,)
    unit in the world; ``pipe`` the tip is in; ``arc_m`` its arc from the start node;
    ``roll`` (rad, positive lifts the device's right side: statics' convention); joint
    angles ``theta``, ``beta`` (rad); ``tensions`` (3,) N; ``spool_angles`` (3,) rad;
    ``released_m`` material released; ``pressure_pa``; ``braced`` (gripping);
    ``blocked`` why the tip stopped (None, "dead_end", "wedged", "pressure"); ``route``
    the pipes entered."""

    t: float
    tip_position: tuple[float, float, float]
    tip_heading: tuple[float, float, float]
    pipe: str
    arc_m: float
    roll: float
    theta: float
    beta: float
    tensions: tuple[float, float, float]
    spool_angles: tuple[float, float, float]
    released_m: float
    pressure_pa: float
    braced: bool
    blocked: str | None
    route: tuple[str, ...]

    def to_record(self) -> dict[str, Any]:
        """Fields of a recording's ``"truth"`` line (vineplan.recording): all but ``t``."""
        # every field is a number, a string, None or a tuple of them: asdict's deep copy
        # would give the same values
        return {name: getattr(self, name) for name in _RECORD_FIELDS}


#: the fields of a truth line, in order (all of Truth's but ``t``)
_RECORD_FIELDS = tuple(f.name for f in dataclasses.fields(Truth) if f.name != "t")
