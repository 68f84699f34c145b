"""Before/after in one session, shared by the benchmarks' ``--against DIR`` option.

``compare_trees(script, other, rounds, extra)`` runs ``script --one *extra`` alternately
with the code of another tree (``other``, e.g. ``git archive main | tar -x -C DIR``) and
with this tree, ``rounds`` times each; every run prints one JSON line with ``cpu``,
``wall`` (s) and ``simulated`` (s). It prints both trees' ranges, their real-time factors
and the CPU ratio (best against best), and returns 0. ``before_after_cli`` parses the
options of a benchmark that has no others.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path


def compare_trees(script: str, other: str, rounds: int, extra: tuple[str, ...] = ()) -> int:
    here = Path(script).resolve().parents[1]
    runs: dict[str, list[dict]] = {"other": [], "this": []}
    for _ in range(rounds):
        for name, root in (("other", Path(other).resolve()), ("this", here)):
            env = dict(os.environ, PYTHONPATH=str(root))
            out = subprocess.run([sys.executable, script, "--one", *extra], cwd=root, env=env,
                                 capture_output=True, text=True, check=True).stdout
            runs[name].append(json.loads(out.strip().splitlines()[-1]))
    for name in ("other", "this"):
        cpu = [r["cpu"] for r in runs[name]]
        wall = [r["wall"] for r in runs[name]]
        sim_s = runs[name][0]["simulated"]
        print(f"{name:6s}: CPU {min(cpu):.3f}-{max(cpu):.3f} s (x{sim_s / min(cpu):.0f}), "
              f"wall {min(wall):.3f}-{max(wall):.3f} s (x{sim_s / min(wall):.0f})")
    ratio = min(r["cpu"] for r in runs["other"]) / min(r["cpu"] for r in runs["this"])
    print(f"speed-up on CPU (best against best): {ratio:.2f}x")
    return 0


def before_after_cli(script: str, doc: str, one_run: Callable[[], int]) -> int | None:
    """The benchmarks' shared options: ``--against DIR`` (:func:`compare_trees`),
    ``--rounds N`` and the hidden ``--one`` (one run, one JSON line: ``one_run``).
    Returns that exit status, or None for a plain run (the caller's own report)."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--against", metavar="DIR", help="another checkout to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        return one_run()
    if args.against:
        return compare_trees(script, args.against, args.rounds)
    return None
