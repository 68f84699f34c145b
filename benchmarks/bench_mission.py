"""Mission benchmark (issue 13): the paper's 2D maze mission, end to end.

In-process (``vineplan mission maze2d --sim``: planner, IK, supervisor and simulator in
one process, the simulator's clock advancing only in ``poll``) and through the virtual
serial device (``--virtual``: the simulator behind the pty, the real link code, a clock
scaled by ``--speed``). For each: wall time (s), simulated mission time (s) and their
ratio, the real-time factor. Real time (factor 1) is the baseline; the target is an
in-process factor >= 200 end to end. The virtual device is paced to the wall clock, so
its factor is at most its time scale: it shows the overhead that remains.

Runs each case ``--repeat`` times (default 3) and keeps the best (the machine is shared).
The in-process case is also measured at a 10 Hz telemetry rate (the simulator's default
is 50 Hz) to show where the time goes. Last line: ``inprocess_realtime_factor: N``;
exit status 1 if the target is missed.

    .venv/bin/python benchmarks/bench_mission.py
    .venv/bin/python benchmarks/bench_mission.py --against /tmp/mainref   # before/after

``--against DIR``: another checkout of the project: the in-process mission with that
code and with this one, alternated ``--rounds`` times in subprocesses (the same machine
state for both); CPU and wall time of each and their ratio.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

TARGET_FACTOR = 200.0


def in_process(workdir: Path, telemetry_period_s: float | None = None) -> tuple[float, float, float]:
    """(wall s, simulated s, plan s) of one maze mission, planning included."""
    from sims import SensorConfig, VineSim
    from sims.device import installed_spool_angles
    from vineplan.mission import run_mission
    from vineplan.network.io import load_network
    from vineplan.planner import plan_route
    from vineplan.robot import load_robot
    from vineplan.supervisor import SupervisorConfig

    t0 = time.perf_counter()
    robot, network = load_robot(), load_network("maze2d")
    plan = plan_route(network, robot, "IN", "GOAL")
    t1 = time.perf_counter()
    sensors = None if telemetry_period_s is None else SensorConfig(telemetry_period_s=telemetry_period_s)
    sim = VineSim(robot, network, start="IN", seed=0, sensors=sensors)
    summary = run_mission(plan, robot, network, sim, workdir / "log.jsonl",
                          config=SupervisorConfig(spool_start=installed_spool_angles(robot)),
                          truth=lambda: sim.truth().to_record())
    wall = time.perf_counter() - t0
    if not summary.success:
        raise SystemExit(f"in-process mission failed: {summary}")
    return wall, summary.sim_time_s, t1 - t0


def virtual(workdir: Path, speed: float) -> tuple[float, float]:
    """(wall s, simulated s) of the maze mission through the virtual device (CLI path)."""
    import contextlib
    import io
    import json

    from vineplan.cli import main

    buf = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        status = main(["mission", "maze2d", "--goal", "GOAL", "--virtual", "--speed", str(speed),
                       "--out", str(workdir), "--json"])
    wall = time.perf_counter() - t0
    summary = json.loads(buf.getvalue().strip().splitlines()[-1])
    if status != 0:
        raise SystemExit(f"virtual mission failed: {summary}")
    return wall, summary["sim_time_s"]


def against(other: str, rounds: int, repeat: int) -> int:
    """Alternate this code and the code in ``other`` (in-process mission); print both."""
    from against import compare_trees

    return compare_trees(__file__, other, rounds, ("--repeat", str(repeat)))


def one_run(repeat: int) -> int:
    """The in-process mission ``repeat`` times in this process: the best as a JSON line."""
    import json

    best = None
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            c0 = time.process_time()
            wall, sim_s, _plan = in_process(Path(tmp))
            cpu = time.process_time() - c0
            if best is None or cpu < best["cpu"]:
                best = {"cpu": cpu, "wall": wall, "simulated": sim_s}
    print(json.dumps(best))
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--speed", type=float, default=10.0, help="virtual device time scale")
    ap.add_argument("--no-virtual", action="store_true")
    ap.add_argument("--against", metavar="DIR", help="another checkout to compare with")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        return one_run(args.repeat)
    if args.against:
        return against(args.against, args.rounds, args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        runs = [in_process(work) for _ in range(args.repeat)]
        wall, sim_s, plan_s = min(runs)
        factor = sim_s / wall
        print(f"in-process  : {sim_s:8.2f} s simulated in {wall:6.3f} s wall "
              f"(plan {plan_s:.3f} s) -> x{factor:6.1f} real time (baseline x1)")
        runs10 = [in_process(work, 0.1) for _ in range(args.repeat)]
        w10, s10, p10 = min(runs10)
        print(f"  at 10 Hz telemetry: {s10:8.2f} s simulated in {w10:6.3f} s wall "
              f"(plan {p10:.3f} s) -> x{s10 / w10:6.1f}")
        if not args.no_virtual:
            vw, vs = min(virtual(work, args.speed) for _ in range(max(1, args.repeat - 2)))
            print(f"virtual x{args.speed:g} : {vs:8.2f} s simulated in {vw:6.3f} s wall "
                  f"-> x{vs / vw:6.1f} real time (at most x{args.speed:g}: paced to the wall clock)")
    print(f"target      : in-process >= x{TARGET_FACTOR:g} -> {'met' if factor >= TARGET_FACTOR else 'MISSED'}")
    print(f"inprocess_realtime_factor: {factor:.1f}")
    return 0 if factor >= TARGET_FACTOR else 1


if __name__ == "__main__":
    sys.exit(main())
