"""`vineplan sim NETWORK --script FILE [--out FILE.jsonl] [--seed N] [--start NODE[:PIPE]]`.

Runs a scripted list of timed port commands (docs/simulator.md) against the kinematic
simulator (:class:`sims.VineSim`) on NETWORK, and writes the recording (telemetry,
commands, truth as JSON lines, vineplan.recording). ``--script`` takes a file or a
bundled script name (``maze2d_teleop``, ``antigravity_brace``: the paper's
teleoperation sequences). The simulator is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from vineplan.errors import InvalidInputError
from vineplan.network.io import bundled_networks, load_network
from vineplan.robot import load_robot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="run a scripted command list on the simulator and record it")
    p.add_argument("network", metavar="NETWORK",
                   help=f"network file or bundled name ({', '.join(bundled_networks())})")
    p.add_argument("--script", required=True, metavar="FILE",
                   help="JSON-lines script of timed port commands, or a bundled script name "
                        "(maze2d_teleop, antigravity_brace)")
    p.add_argument("--out", metavar="FILE.jsonl", default=None,
                   help="recording to write (default: out/sim_<network>.jsonl)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--start", metavar="NODE[:PIPE]", default=None,
                   help="start node, with the pipe where it has several (default: the entry)")
    p.add_argument("--truth-period", type=float, default=0.1, metavar="S",
                   help="seconds between truth lines in the recording (default 0.1)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def _start(text: str | None) -> Any:
    if text is None:
        return None
    node, _, pipe = text.partition(":")
    if not node:
        raise InvalidInputError("--start", text, "NODE or NODE:PIPE")
    return (node, pipe) if pipe else node


def run(args: argparse.Namespace, network: Any = None, robot: Any = None) -> int:
    """Run the command; ``network`` and ``robot`` may be injected."""
    from sims import VineSim
    from sims.script import load_script, run_script, script_path

    robot = load_robot(getattr(args, "robot", None)) if robot is None else robot
    network = load_network(args.network) if network is None else network
    script = load_script(script_path(args.script))
    out = Path(args.out) if args.out else Path("out") / f"sim_{network.name}.jsonl"
    sim = VineSim(robot, network, start=_start(args.start), seed=args.seed, recorder=out,
                  truth_period_s=args.truth_period)
    try:
        reports = run_script(sim, script)
        truth = sim.truth()
    finally:
        sim.close()
    summary = {
        "network": network.name, "script": str(args.script), "seed": args.seed,
        "simulated_s": round(truth.t, 6), "reports": reports, "route": list(truth.route),
        "pipe": truth.pipe, "arc_m": round(truth.arc_m, 6),
        "released_m": round(truth.released_m, 6), "blocked": truth.blocked,
        "roll_deg": round(float(truth.roll) * 180.0 / 3.141592653589793, 3),
        "recording": str(out),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"Simulated {summary['simulated_s']:.3f} s on {network.name} ({reports} telemetry "
              f"reports, seed {args.seed})")
        print(f"  route     : {' '.join(truth.route)}")
        print(f"  tip       : pipe {truth.pipe}, arc {truth.arc_m:.4f} m, released "
              f"{truth.released_m:.4f} m, roll {summary['roll_deg']:.1f} deg"
              + (f", stopped: {truth.blocked}" if truth.blocked else ""))
        print(f"  recording : {out}")
    return 0
