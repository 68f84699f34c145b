"""Command line: thin edges that parse, call the library and print.

Each sub-command lives in its own module ``vineplan.cli.<name>`` (``-`` in a command's
name is ``_`` in its module's) exposing
``register(subparsers)`` (adds its parser and sets ``func``). ``main(argv)`` returns
the exit status and turns every :class:`vineplan.VineplanError` into one clear line
on stderr (exit 2) instead of a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from vineplan.errors import VineplanError

COMMANDS = ("demo", "workspace", "ik", "network", "plan", "sim", "ports", "serve-virtual", "teleop",
            "mission", "replay")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vineplan",
        description="Planning and steering controller for the externally steered vine robot.",
    )
    parser.add_argument("--robot", metavar="FILE.yaml", default=None,
                        help="robot model file (default: the paper's device, bundled)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"vineplan.cli.{name.replace('-', '_')}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except VineplanError as exc:
        print(f"vineplan {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `vineplan ... | head`
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
