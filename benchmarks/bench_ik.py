"""Benchmark of the IK solver: 1000 warm-started targets along a smooth sweep.

Per call median and p99 for each backend, for scipy's SLSQP on the same problem (what a
user would write instead: the same objective and constraints in numpy, finite-difference
gradients, warm-started from the previous answer) and for the numpy closed form of the
direction formula (the floor: no statics, no limits). Run: ``python benchmarks/bench_ik.py``.
Since issue 9 solve_ik answers by the closed form clipped onto the joint cone wherever
that pose holds in equilibrium; the figures say how many targets needed the NLP and
what those cost.
The first call of each backend (building, and for "fast" compiling or loading the cached
library) is excluded from the figures. Targets: ipopt median <= 1.5 ms, fast median
<= 100 us, fast >= 10x quicker than SLSQP.
Then :data:`N_COLD` cold solves of random directions (no warm start, the planner's and the
CLI's case): medians over all and over the targets not reached (the multi-start path),
and for "fast" the same unreached targets without its IPOPT solve from the seed
(``search(..., cross_check=False)``, the strategy before issue 8's fuzz run), so the
cross-check's cost is a ratio measured in the same run.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import minimize

import vineplan
from vineplan.ik import EFFORT_WEIGHT, normalised_target, solve_ik
from vineplan.ik_backends import engine, search
from vineplan.kinematics import (
    joint_angles_from_direction,
    joint_cone_margin,
    spool_angles,
    tip_direction,
)
from vineplan.statics import HORIZONTAL_GRAVITY, equilibrium_residual, gravity_moment, tension_limit

N = 1000
#: cold solves of random directions (seeded)
N_COLD = 200


def sweep(n: int = N) -> np.ndarray:
    """(n, 3) smooth path of target directions; part of it leaves the workspace."""
    s = np.linspace(0.0, 2.0 * math.pi, n)
    theta = 0.8 * np.sin(2.0 * s)          # up to 46 deg down: beyond the passive droop
    beta = 1.0 * np.cos(3.0 * s)           # up to 57 deg sideways: beyond the joint limit
    return tip_direction(theta, beta).T


def stats(times: list[float]) -> tuple[float, float]:
    t = np.asarray(times) * 1e6
    return float(np.median(t)), float(np.percentile(t, 99))


def bench_backend(robot, targets, backend: str) -> tuple[list[float], list]:
    sol = solve_ik(robot, targets[0], backend=backend)  # build / load, not timed
    times, sols = [], []
    for d in targets:
        t0 = time.perf_counter()
        sol = solve_ik(robot, d, backend=backend, warm_start=sol)
        times.append(time.perf_counter() - t0)
        sols.append(sol)
    return times, sols


def bench_slsqp(robot, targets) -> tuple[list[float], np.ndarray]:
    f_max = tension_limit(robot)
    scale = f_max * robot.r
    lo = robot.min_tension / f_max
    pre = ((robot.antagonist_pretension - robot.min_tension) / f_max) ** 2
    lim = robot.joint_limit
    bounds = [(-lim, lim), (-lim, lim), (lo, 1), (lo, 1), (lo, 1)]
    cons = [
        {"type": "eq", "fun": lambda x: equilibrium_residual(robot, x[0], x[1], f_max * x[2:5]) / scale},
        {"type": "ineq", "fun": lambda x: pre - (x[2] - lo) * (x[3] - lo)},
        {"type": "ineq", "fun": lambda x: joint_cone_margin(robot, x[0], x[1])},
    ]
    x = np.array([0.0, 0.0, lo, lo, 0.1])
    times, out = [], []
    for d in targets:
        def objective(x, d=d):
            return float(np.sum((tip_direction(x[0], x[1]) - d) ** 2) + EFFORT_WEIGHT * np.sum(x[2:5] ** 2))
        t0 = time.perf_counter()
        res = minimize(objective, x, method="SLSQP", bounds=bounds, constraints=cons,
                       options={"ftol": 1e-12, "maxiter": 200})
        times.append(time.perf_counter() - t0)
        x = res.x
        out.append(tip_direction(x[0], x[1]))
    return times, np.array(out)


def bench_cold(robot, n: int = N_COLD) -> None:
    """Cold solves of ``n`` seeded random directions; prints medians (us) per backend."""
    targets = np.random.default_rng(20261214).normal(size=(n, 3))
    unreached, times = {}, {}
    for backend in ("ipopt", "fast"):
        solve_ik(robot, targets[0], backend=backend)  # build / load, not timed
        ts, missed = [], []
        for d in targets:
            t0 = time.perf_counter()
            sol = solve_ik(robot, d, backend=backend)
            ts.append(time.perf_counter() - t0)
            missed.append(not sol.reachable)
        times[backend], unreached[backend] = np.array(ts) * 1e6, np.array(missed)
    fast, plain = engine(robot, "fast"), []
    for d in targets[unreached["fast"]]:  # the same search without the IPOPT cross-check
        target = normalised_target(d)
        p = np.concatenate([target, gravity_moment(robot, 0.0) * HORIZONTAL_GRAVITY])
        t0 = time.perf_counter()
        search(fast, target, p, None, cross_check=False)
        plain.append(time.perf_counter() - t0)
    plain_med = float(np.median(plain)) * 1e6 if plain else math.nan
    print(f"cold: {n} random directions, {int(unreached['fast'].sum())} not reached")
    for backend in ("ipopt", "fast"):
        t, m = times[backend], unreached[backend]
        print(f"  {backend}: median {np.median(t):.0f} us, not reached {np.median(t[m]):.0f} us")
    fast_missed = float(np.median(times["fast"][unreached["fast"]]))
    print(f"  fast not reached without the IPOPT cross-check: {plain_med:.0f} us "
          f"(ratio with/without {fast_missed / plain_med:.2f}x)")


def bench_closed_form(robot, targets) -> list[float]:
    times = []
    for d in targets:
        t0 = time.perf_counter()
        theta, beta = joint_angles_from_direction(d)
        spool_angles(robot, theta, beta)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    robot = vineplan.load_robot()
    targets = sweep()
    rows = {}
    ipopt_t, ipopt_s = bench_backend(robot, targets, "ipopt")
    fast_t, fast_s = bench_backend(robot, targets, "fast")
    slsqp_t, slsqp_d = bench_slsqp(robot, targets)
    closed_t = bench_closed_form(robot, targets)
    for name, t in (("ipopt", ipopt_t), ("fast", fast_t), ("slsqp", slsqp_t), ("closed_form", closed_t)):
        rows[name] = stats(t)
    agree = max(float(np.max(np.abs(a.direction - b.direction))) for a, b in zip(ipopt_s, fast_s, strict=True))
    reached = sum(s.reachable for s in ipopt_s)
    # the closed form (clipped onto the cone) decides where it holds in equilibrium; the
    # solvers run on the rest (statics-limited targets: droop, torque, contact points)
    solved = sum(s.solver_state is not None and bool(np.any(s.solver_state[1])) for s in ipopt_s)
    slsqp_worse = sum(
        float(np.dot(dd, s.target)) < float(np.dot(s.direction, s.target)) - 1e-6
        for dd, s in zip(slsqp_d, ipopt_s, strict=True))
    print(f"IK benchmark: {N} warm-started targets on a smooth sweep ({reached} reachable, "
          f"{solved} needed the NLP, the rest the closed form on the cone), robot {robot.name}")
    for name, sols in (("ipopt", ipopt_s), ("fast", fast_s)):
        ts = np.array(ipopt_t if name == "ipopt" else fast_t) * 1e6
        nlp = np.array([bool(np.any(s.solver_state[1])) for s in sols])
        if nlp.any():
            print(f"  {name}: median {np.median(ts[nlp]):.0f} us where the NLP ran, "
                  f"{np.median(ts[~nlp]):.0f} us for the closed form")
    print(f"{'solver':<14}{'median_us':>12}{'p99_us':>12}")
    for name, (med, p99) in rows.items():
        print(f"{name:<14}{med:>12.1f}{p99:>12.1f}")
    print(f"ipopt vs fast: largest direction difference {agree:.2e}")
    print(f"slsqp answers worse than ipopt by > 1e-6 in cos(error): {slsqp_worse}")
    print(f"ratio slsqp/fast: {rows['slsqp'][0] / rows['fast'][0]:.1f}x, "
          f"ipopt/fast: {rows['ipopt'][0] / rows['fast'][0]:.1f}x, "
          f"fast/closed_form: {rows['fast'][0] / rows['closed_form'][0]:.1f}x")
    print(f"targets: ipopt median <= 1500 us: {rows['ipopt'][0] <= 1500}; "
          f"fast median <= 100 us: {rows['fast'][0] <= 100}; "
          f"fast >= 10x quicker than slsqp: {rows['slsqp'][0] >= 10 * rows['fast'][0]}")
    for name in ("ipopt", "fast", "slsqp", "closed_form"):
        print(f"{name}_median_us: {rows[name][0]:.0f}")
    bench_cold(robot)


if __name__ == "__main__":
    main()
