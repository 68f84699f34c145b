"""OMPL's console log level, set for a block and restored after (one place for it).

>>> with ompl_log_level("none"):
...     pass
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

#: level names accepted by :func:`ompl_log_level`
LEVELS = ("dev2", "dev1", "debug", "info", "warn", "error", "none")


@contextmanager
def ompl_log_level(level: str = "none") -> Iterator[None]:
    """Run the block with OMPL's log level ``level`` (one of :data:`LEVELS`), then restore
    the previous level, also on error. ``"warn"`` hides OMPL's "Info: ..." lines."""
    import ompl.util as ou

    if level not in LEVELS:
        from vineplan.errors import InvalidInputError

        raise InvalidInputError("level", level, f"one of {', '.join(LEVELS)}")
    previous = ou.getLogLevel()
    ou.setLogLevel(getattr(ou, f"LOG_{level.upper()}"))
    try:
        yield
    finally:
        ou.setLogLevel(previous)


__all__ = ["LEVELS", "ompl_log_level"]
