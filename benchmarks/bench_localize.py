"""Localization benchmark (issue 14): update cost of each estimator and accuracy figures.

Streams: the synthetic BNO055-like stream (vineplan.synthetic, 100 Hz, 2 cm/s) through
the laboratory 3D pipe system (lab3d) and the burrow, seeds 0..4. Prints, per
estimator, the CPU time per update (the least and the median of 5 passes: the least is
the one the other jobs of a shared machine disturbed least; the target is checked on
it) and its ratio to a baseline
measured in the same run (one 3x3 matrix-vector product in numpy per sample, the floor
of any per-sample numpy work), the updates per second and the margin over the IMU's
100 Hz; then the accuracy: position error against ground truth and the paper's tracking
error (mean, std), the right-pipe fraction. Target: the map matcher <= 100 us per update
(keeps up with 100 Hz at >= 100x margin) in CPU time of this process, which the other
jobs on a shared machine do not inflate as they do wall time (both are printed); exit
status 1 if missed.

    .venv/bin/python benchmarks/bench_localize.py
    .venv/bin/python benchmarks/bench_localize.py --against /tmp/mainref   # before/after

``--against DIR``: another checkout of the project (e.g. ``git archive main | tar -x -C
/tmp/mainref``); the map matcher's passes over both streams are run alternately with
that code and this, ``--rounds`` times each (benchmarks/against.py), and the CPU ratio
printed: a before/after that the machine's load does not bias.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

TARGET_US = 100.0
IMU_HZ = 100.0
SEEDS = range(5)


PASSES = 5


def per_update_us(make, telemetry, passes: int = PASSES) -> tuple[float, float, float]:
    """(least CPU, median CPU, median wall) microseconds per update over ``passes`` runs
    of the stream.

    CPU time (time.process_time) is this process's own: it does not count the time the
    other jobs on a shared machine take the cores, which wall time does."""
    cpu, wall = [], []
    for _ in range(passes):
        est = make()
        c0, w0 = time.process_time(), time.perf_counter()
        for tm in telemetry:
            est.update(tm)
        cpu.append((time.process_time() - c0) / len(telemetry) * 1e6)
        wall.append((time.perf_counter() - w0) / len(telemetry) * 1e6)
    return min(cpu), statistics.median(cpu), statistics.median(wall)


def baseline_us(telemetry, passes: int = PASSES) -> float:
    """CPU microseconds per sample of one 3x3 matrix-vector product in numpy (least of
    ``passes``)."""
    r = np.eye(3)
    times = []
    for _ in range(passes):
        c0 = time.process_time()
        for tm in telemetry:
            r @ np.asarray(tm.imu.orientation[1:])
        times.append((time.process_time() - c0) / len(telemetry) * 1e6)
    return min(times)


def main() -> int:
    from vineplan.localization import make_estimator
    from vineplan.localization_eval import Stream, localize
    from vineplan.network import load_network
    from vineplan.synthetic import synthetic_stream

    lab, burrow = load_network("lab3d"), load_network("burrow")
    stream = synthetic_stream(lab, seed=0)
    burrow_stream = synthetic_stream(burrow, seed=0)
    base = baseline_us(stream.telemetry)
    print(f"stream: lab3d, {len(stream.telemetry)} samples at {IMU_HZ:g} Hz; "
          f"baseline {base:.2f} us CPU per sample")
    rows = {
        "dead-reckoning (fused)": (lambda: make_estimator("dead-reckoning", lab), stream),
        "dead-reckoning (tip)": (lambda: make_estimator(
            "dead-reckoning", lab, tip_chord_m=0.0883, channel_diameter_m=0.05), stream),
        "dead-reckoning (tip, est.)": (lambda: make_estimator(
            "dead-reckoning", lab, tip_chord_m=0.0883, channel_diameter_m="estimate"), stream),
        "dead-reckoning (ahrs)": (lambda: make_estimator("dead-reckoning", lab, orientation="ahrs"),
                                  stream),
        "map (256 particles)": (lambda: make_estimator("map", lab, seed=0), stream),
        "map (128 particles)": (lambda: make_estimator("map", lab, seed=0, n_particles=128), stream),
        "map, burrow polyline": (lambda: make_estimator("map", burrow, seed=0), burrow_stream),
    }
    cost = {}
    for name, (make, s) in rows.items():
        us, med, wall = per_update_us(make, s.telemetry)
        cost[name] = us
        print(f"  {name:26s}: {us:7.1f} us CPU/update ({us / base:5.1f}x baseline; median "
              f"{med:6.1f}, wall {wall:6.1f} us), "
              f"{1e6 / us:7.0f} updates/s, {1e6 / us / IMU_HZ:5.0f}x the IMU rate")

    print("accuracy, mean over seeds 0..4 (errors in mm):")
    for net_name in ("lab3d", "burrow"):
        net = load_network(net_name)
        for method, opts in (("dead-reckoning", {}), ("map", {"seed": 0})):
            evs = []
            for seed in SEEDS:
                s = synthetic_stream(net, seed=seed)
                r = localize(Stream(s.telemetry, s.truth), method, net, **opts)
                evs.append(r.evaluation)
            def m(f: str, evs: list = evs) -> float:
                return statistics.mean(getattr(e, f) for e in evs) * 1e3
            right = (f", right pipe {statistics.mean(e.right_pipe_fraction for e in evs) * 100:.2f} %"
                     if evs[0].right_pipe_fraction is not None else "")
            print(f"  {net_name:7s} {method:15s}: error {m('mean_error_m'):6.2f} mean, "
                  f"{m('std_error_m'):6.2f} std, {m('max_error_m'):6.2f} max; tracking "
                  f"{m('mean_tracking_error_m'):6.2f} mean, {m('std_tracking_error_m'):6.2f} std{right}")

    us = max(cost["map (256 particles)"], cost["map, burrow polyline"])
    print(f"map_us_per_update: {us:.1f}")
    print(f"map_ratio_to_baseline: {us / base:.1f}")
    ok = us <= TARGET_US
    print(f"target <= {TARGET_US:g} us CPU per update (>= 100x the IMU's 100 Hz): "
          f"{'met' if ok else 'MISSED'}")
    return 0 if ok else 1


def one_run() -> int:
    """One timed pass of the map matcher over the lab3d and the burrow streams in this
    process (the least of 3), as a JSON line (for --against)."""
    import json

    from vineplan.localization import make_estimator
    from vineplan.network import load_network
    from vineplan.synthetic import synthetic_stream

    cpu = wall = simulated = 0.0
    for name in ("lab3d", "burrow"):
        net = load_network(name)
        tel = synthetic_stream(net, seed=0).telemetry
        best = None
        for _ in range(3):
            est = make_estimator("map", net, seed=0)
            c0, w0 = time.process_time(), time.perf_counter()
            for tm in tel:
                est.update(tm)
            run = (time.process_time() - c0, time.perf_counter() - w0)
            best = run if best is None or run[0] < best[0] else best
        cpu, wall, simulated = cpu + best[0], wall + best[1], simulated + tel[-1].t - tel[0].t
    print(json.dumps({"cpu": cpu, "wall": wall, "simulated": simulated}))
    return 0


def cli() -> int:
    from against import before_after_cli

    status = before_after_cli(__file__, __doc__, one_run)
    return main() if status is None else status


if __name__ == "__main__":
    sys.exit(cli())
