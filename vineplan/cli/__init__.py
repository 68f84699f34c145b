"""Command line: thin edges that parse, call the library and print.

Each sub-command lives in its own module ``vineplan.cli.<name>`` (``-`` in a command's
name is ``_`` in its module's) exposing
``register(subparsers)`` (adds its parser and sets ``func``). ``main(argv)`` returns
the exit status and turns every :class:`vineplan.VineplanError` into one clear line
on stderr (exit 2) instead of a traceback.

Shared conventions: numbers may be negative anywhere (``vineplan ik -0.1 0 1``,
``--gravity 0 -1e1 0``); ``--robot NAME|FILE.yaml`` is accepted before or after the
sub-command; progress of slow steps (reading an EPANET file, compiling the fast IK,
planning on a large network) goes to stderr as ``vineplan: ...`` lines when stderr is a
terminal, or always with ``VINEPLAN_PROGRESS=1`` (never with ``VINEPLAN_PROGRESS=0``).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence
from typing import Any

from vineplan.errors import VineplanError

#: the sub-commands, each a module of vineplan.cli ("-" in a name is "_" in its module)
COMMANDS = (
    "demo",
    "workspace",
    "ik",
    "network",
    "plan",
    "robots",
    "sensitivity",
    "sim",
    "localize",
    "ports",
    "serve-virtual",
    "teleop",
    "mission",
    "replay",
)
#: sub-commands that do not use a robot model (so take no --robot)
NO_ROBOT = (
    "network",
    "robots",
    "ports",
    "teleop",
)
#: environment variable forcing progress messages on (1) or off (0)
PROGRESS_ENV = "VINEPLAN_PROGRESS"

ROBOT_HELP = ("robot model: a bundled name (see `vineplan robots`) or a YAML file "
              "(default: the paper's device)")


class NumberFriendlyParser(argparse.ArgumentParser):
    """An ArgumentParser that reads ``-1e1``, ``-0.1`` or ``-inf`` as a number, not an option.

    argparse itself only recognises ``-1`` and ``-.5`` as numbers, so ``--gravity 0 -1e1 0``
    fails; no option of ours looks like a number, so every token that parses as a float
    is an argument.
    """

    def _parse_optional(self, arg_string: str) -> Any:  # argparse's hook for "is it an option?"
        if _is_number(arg_string):
            return None
        return super()._parse_optional(arg_string)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def build_parser() -> argparse.ArgumentParser:
    parser = NumberFriendlyParser(
        prog="vineplan",
        description="Planning and steering controller for the externally steered vine robot.",
    )
    parser.add_argument("--robot", metavar="NAME|FILE.yaml", default=None, help=ROBOT_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"vineplan.cli.{name.replace('-', '_')}").register(sub)
    for name, command in sub.choices.items():
        if name in NO_ROBOT:
            continue
        try:  # after the sub-command too; SUPPRESS keeps a value given before it
            command.add_argument("--robot", metavar="NAME|FILE.yaml", default=argparse.SUPPRESS,
                                 help=ROBOT_HELP)
        except argparse.ArgumentError:  # the command declares its own --robot
            pass
    return parser


def progress_wanted(stream: Any = None) -> bool:
    """Whether to show progress: ``$VINEPLAN_PROGRESS`` if set, else stderr is a terminal."""
    flag = os.environ.get(PROGRESS_ENV, "").strip()
    if flag:
        return flag not in ("0", "no", "false")
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


class _StderrHandler(logging.Handler):
    """Writes to whatever ``sys.stderr`` is at the time (pytest's capture replaces it)."""

    def emit(self, record: logging.LogRecord) -> None:
        print(f"vineplan: {record.getMessage()}", file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    log = logging.getLogger("vineplan")
    handler = _StderrHandler(logging.INFO)
    level = log.level
    if progress_wanted():
        log.addHandler(handler)
        log.setLevel(logging.INFO)
    try:
        return int(args.func(args) or 0)
    except VineplanError as exc:
        print(f"vineplan {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `vineplan ... | head`
        return 0
    finally:
        log.removeHandler(handler)
        log.setLevel(level)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
