"""`vineplan replay DIR [--json]`: redraw a mission's pictures and print its summary from
its ``log.jsonl`` alone (the network is named in the log's meta line)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TextIO

from vineplan.cli.mission import format_summary


def register(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("replay", help="redraw a mission's pictures and print its summary from its log")
    r.add_argument("dir", metavar="DIR", help="a mission's output folder (with log.jsonl)")
    r.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    r.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO | None = None) -> int:
    from vineplan.errors import ModelFileError
    from vineplan.mission_plot import plot_mission, summary_of
    from vineplan.network.io import load_network
    from vineplan.recording import read_recording

    out = sys.stdout if out is None else out
    folder = Path(args.dir)
    log = folder / "log.jsonl"
    if not log.is_file():
        raise ModelFileError(log, None, "file not found (expected a mission folder with log.jsonl)")
    records = list(read_recording(log))
    meta = next((r for r in records if r["type"] == "meta"), None)
    if meta is None:
        raise ModelFileError(log, "line 1", "a meta line naming the network")
    network = load_network(meta.get("network_source") or meta["network"])
    summary = summary_of(records)
    pictures = plot_mission(records, network, folder)
    if args.json:
        print(json.dumps({**summary, "pictures": [str(p) for p in pictures]}), file=out)
    else:
        print(format_summary(summary), file=out)
        print(f"  pictures           : {', '.join(str(p) for p in pictures)}", file=out)
    return 0
