"""Route-planning benchmark (issue 5).

For EPANET's Net3, ky4, ky10, Net6 (shipped inside the installed wntr package) and a
generated 100,000-pipe grid: load time, plan time (:func:`vineplan.plan_route`, all of
it: feasibility tables, graph, OMPL problem, search) and the time of an exact reference
search on the same transition graph (scipy's csgraph Dijkstra where no junction-fit
check is pending, else networkx with the check as a lazy weight), whose optimum the
plan must equal. Start: among the first candidate nodes, the one reaching the most
states; goal: the farthest node it reaches.

Robot: the paper's device (models/robots/default.yaml) first; where its limits (5 m tail,
61 mm brace, 15 kPa) leave no route, the documented long-reach variant
(models/robots/long_reach.yaml) is used and the output says so. Feasibility checks are
never switched off. The grid has 100 mm pipes (at the default 53 mm the rigid sections
cannot turn 90 deg, so no corner of a grid could be reached).

Each case is planned *cold* (a fresh process's state: no junction-fit thresholds in
memory, read again from disk: the table the package ships for the bundled robots' tip
device, and the user cache) and then *warm* (a replan: same network, thresholds in
memory, the feasibility tables and the IK answers of the steers remembered). The fast IK's
compiled solver is on disk in both (its first compilation is not timed here:
benchmarks/bench_ik.py) and loaded once per process before the cases (importing CasADi and
the IK, building the problem, loading the library): that load is printed on its own, and
per case the cold plan with it added, what a fresh process's first plan costs. Targets on
a 2-core machine: Net6 <= 0.5 s; ky4 and ky10 cold <= 0.5 s and warm <= 50 ms; the
100,351-pipe grid cold, feasibility tables included, <= 0.5 s. The reference planner's
agreement is printed for every case.

Every plan time is printed as wall time and as the process's CPU time (on a machine
shared with other work the CPU time is what the plan itself cost; the wall time includes
waiting for a core), and as a ratio to a *baseline* measured in the same run: a fixed
numpy/Python workload of about the planner's mix (:func:`baseline_s`), so figures from
runs under different load compare. Targets are judged on the wall time (and, said
separately, on the CPU time). The last lines are ``<case>_cold_s: N`` /
``<case>_warm_s: N`` (wall) and ``<case>_cold_cpu_s: N``; exit status 1 if a wall-time
target is missed or a cost differs from the reference.

    .venv/bin/python benchmarks/bench_plan.py
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from pathlib import Path

#: (cold, warm) targets in s; None: no target
TARGETS = {"Net3": (None, None), "ky4": (0.5, 0.05), "ky10": (0.5, 0.05), "Net6": (0.5, None),
           "grid100k": (0.5, None)}
CANDIDATE_STARTS = 8


def baseline_s(repeats: int = 5) -> float:
    """Seconds of a fixed workload (best of ``repeats``): numpy over 400,000 elements
    (trigonometry, a gather, a sort) and a 100,000-step Python loop, about the planner's
    mix. The unit the benchmark's ratios are in."""
    import numpy as np

    rng = np.random.default_rng(1)
    x = rng.random(400_000)
    idx = rng.integers(0, len(x), len(x))
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        y = np.arctan2(np.sin(x), np.cos(x))[idx]
        np.sort(y)
        acc = 0.0
        for v in range(100_000):
            acc += v * 0.5
        best = min(best, time.perf_counter() - t0)
    return best


def reference_cost(network, robot, start: str, goal: str) -> tuple[float | None, float]:
    """(optimum or None, seconds): exact search on the same transition graph."""
    import networkx as nx
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from vineplan.bends import split_at_vertices
    from vineplan.feasibility import route_limits, within_limits
    from vineplan.manoeuvre import junction_fits
    from vineplan.route_search import COSTS, build_graph

    t0 = time.perf_counter()
    network = split_at_vertices(network).network  # bends inside pipes are vertex nodes too
    g = build_graph(network, robot, network.nodes.index(start), network.nodes.index(goal),
                    COSTS["default"])
    if (g.key < 0).all():
        # duplicate (src, dst) pairs cannot occur: one transition per ordered pipe pair
        w = csr_matrix((g.cost + 1e-300, (g.src, g.dst)), shape=(g.n_states, g.n_states))
        dist, pred = dijkstra(w, indices=g.start_state, return_predecessors=True)
        best = float(dist[g.goal_state])
        if not math.isfinite(best):
            return None, time.perf_counter() - t0
        path, v = [], g.goal_state
        while v != g.start_state:
            path.append((int(pred[v]), v))
            v = int(pred[v])
        # the edge of each (pred, state) step: searched in pred's CSR row
        idx = []
        for a, b in path:
            row = np.arange(g.offsets[a], g.offsets[a + 1])
            idx.append(int(row[g.dst[row] == b][0]))
        length, cap = float(g.length[idx].sum()), float(g.capstan[idx].sum())
    else:
        graph = nx.DiGraph()
        for e, (u, v) in enumerate(zip(g.src.tolist(), g.dst.tolist())):
            graph.add_edge(u, v, cost=float(g.cost[e]), key=int(g.key[e]), e=e)

        def weight(u, v, data):
            k = data["key"]
            return data["cost"] if k < 0 or junction_fits(robot, *g.table.keys[k]).fits else None

        try:
            nodes = nx.dijkstra_path(graph, g.start_state, g.goal_state, weight=weight)
        except nx.NetworkXNoPath:
            return None, time.perf_counter() - t0
        idx = [graph.edges[a, b]["e"] for a, b in itertools.pairwise(nodes)]
        best = float(g.cost[idx].sum())
        length, cap = float(g.length[idx].sum()), float(g.capstan[idx].sum())
    if not within_limits(route_limits(robot), length, cap):
        best = float("nan")  # the cheapest route breaks a route-wide limit: not comparable here
    return best, time.perf_counter() - t0


def pick_pair(network, robot) -> tuple[str, str]:
    """Start reaching the most states among the first candidates; goal farthest from it."""
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from vineplan.route_search import COSTS, build_graph

    ids = list(network.nodes)
    best = (-1, ids[0], ids[-1])
    step = max(1, len(ids) // CANDIDATE_STARTS)
    for k in range(0, len(ids), step)[:CANDIDATE_STARTS]:
        other = (k + 1) % len(ids)
        g = build_graph(network, robot, k, other, COSTS["default"])
        w = csr_matrix((g.cost + 1e-300, (g.src, g.dst)), shape=(g.n_states, g.n_states))
        dist = dijkstra(w, indices=g.start_state)[: g.start_state]
        reach = dist < math.inf
        if reach.sum() > best[0]:
            far = int(np.argmax(np.where(reach, dist, -1.0)))
            node = int(g.exit_node[far])
            best = (int(reach.sum()), ids[k], ids[node])
    return best[1], best[2]


def main() -> int:
    import wntr

    import vineplan
    from vineplan.manoeuvre import clear_memory_cache
    from vineplan.network.generators import grid_network_with_pipes
    from vineplan.network.io import load_network
    from vineplan.planner import clear_caches, plan_route
    from vineplan.robot import bundled_robot_path, load_robot

    default = load_robot()
    long_reach = load_robot(bundled_robot_path("long_reach"))
    library = Path(wntr.__file__).parent / "library" / "networks"
    # ky10 and Net6 hold pipes shorter than their ends' elevation difference (data errors,
    # docs/networks.md): loaded as drawn, and the output says so
    unchecked = ("ky10", "Net6")
    cases = [(n, lambda n=n: load_network(library / f"{n}.inp", check_lengths=n not in unchecked))
             for n in ("Net3", "ky4", "ky10", "Net6")]
    cases.append(("grid100k", lambda: grid_network_with_pipes(100_000, diameter=0.1)))
    base = baseline_s()
    print(f"baseline workload: {base * 1e3:.1f} ms (ratios below are in this unit)")
    t0 = time.perf_counter()
    from vineplan.ik_backends import engine

    engine(long_reach, "fast")  # the robot every case below plans with (the first: the imports)
    ik_load = time.perf_counter() - t0
    engine(default, "fast")
    print(f"IK solver load: {ik_load:.3f} s (once per process: CasADi and the IK imported, the "
          f"problem built, the compiled fast solver loaded; not in the cold figures)")
    times: dict[str, tuple[float, float]] = {}
    cpus: dict[str, tuple[float, float]] = {}
    iks: dict[str, float] = {}
    steered: dict[str, bool] = {}  # whether the plan has steers for the IK to confirm
    all_equal = True
    for name, load in cases:
        t0 = time.perf_counter()
        net = load()
        load_s = time.perf_counter() - t0
        robot, note = default, "default robot (paper device)"
        if name == "grid100k":
            start, goal = "n0_0", list(net.nodes)[-1]
        else:
            start, goal = pick_pair(net, long_reach)
        try:
            plan_route(net, default, start, goal, check_ik=False)
        except vineplan.InfeasibleRouteError as exc:
            robot = long_reach
            why = "; ".join(f"{el}: {r}" for el, r in exc.blocked[:2])
            note = f"LONG-REACH robot (models/robots/long_reach.yaml): the default robot has no route ({why[:150]})"
        clear_memory_cache()  # cold: a fresh process's state (thresholds read from disk again,
        clear_caches()        # no tables, droops or IK answers remembered)
        runs, cpu = [], []
        plan, cost = None, None
        ik_cold = ik_cpu = 0.0
        for _ in range(2):  # cold, then warm (a replan)
            c0 = time.process_time()
            t0 = time.perf_counter()
            try:
                plan = plan_route(net, robot, start, goal)
                cost = plan.cost
                if not runs:
                    ik_cold, ik_cpu = plan.stats["ik_s"], plan.stats.get("ik_cpu_s", math.nan)
            except vineplan.InfeasibleRouteError as exc:
                plan, cost = None, None
                if not runs:
                    note += f"; no route for this robot either: {str(exc)[:150]}"
            runs.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        ref, ref_s = reference_cost(net, robot, start, goal)
        equal = (cost is None and ref is None) or (
            cost is not None and ref is not None and math.isclose(cost, ref, rel_tol=1e-9, abs_tol=1e-9))
        all_equal &= equal
        times[name] = (runs[0], runs[1])
        cpus[name] = (cpu[0], cpu[1])
        iks[name] = ik_cold
        steered[name] = plan is not None and bool(plan.steers)
        print(f"{name}: {len(net.nodes)} nodes, {len(net.pipes)} pipes; {start} -> {goal}")
        print(f"  robot            : {note}")
        print(f"  load             : {load_s:.3f} s"
              + (" (check_lengths=False: the file holds pipes shorter than their drop)"
                 if name in unchecked else "")
              + (f", xy scale {net.xy_scale:.4g} m per drawing unit" if net.xy_scale else ""))
        if plan is not None:
            print(f"  plan cold / warm : {runs[0]:.3f} s / {runs[1]:.3f} s (cold: IK confirmation of the "
                  f"steers {ik_cold:.3f} s, the rest {runs[0] - ik_cold:.3f} s; search {plan.time_s:.3f} s, "
                  f"{len(plan.pipes)} pipes, {plan.length_m:.1f} m, {len(plan.steers)} steers of "
                  f"{len(plan.decisions)} decisions, {plan.braces} braces, "
                  f"{plan.stats['junction_fit_checks']} junction-fit keys checked)")
        else:
            print(f"  plan cold / warm : {runs[0]:.3f} s / {runs[1]:.3f} s (no route)")
        print(f"  CPU cold / warm  : {cpu[0]:.3f} s / {cpu[1]:.3f} s (cold: IK {ik_cpu:.3f} s, the rest "
              f"{cpu[0] - ik_cpu:.3f} s); wall in baselines: cold "
              f"{runs[0] / base:.1f}, warm {runs[1] / base:.2f}")
        print(f"  reference search : {ref_s:.3f} s (plan cold / reference: {runs[0] / ref_s:.2f})")
        print(f"  cost             : {cost} (reference {ref}): "
              f"{'AGREES' if equal else 'DIFFERENT'} with the reference planner")
    ok = all_equal
    print("targets:")
    for name, (cold_t, warm_t) in TARGETS.items():
        cold, warm = times[name]
        if steered[name]:
            print(f"  {name} cold without the IK confirmation: {cold - iks[name]:.3f} s; with the "
                  f"IK solver's load (a fresh process's first plan): {cold + ik_load:.3f} s")
        for label, got, used, want in (("cold", cold, cpus[name][0], cold_t),
                                       ("warm", warm, cpus[name][1], warm_t)):
            if want is None:
                continue
            met = got <= want
            ok &= met
            print(f"  {name} {label} {got:.3f} s <= {want} s: {'met' if met else 'MISSED'} "
                  f"(CPU {used:.3f} s: {'met' if used <= want else 'MISSED'})")
    print(f"  costs {'all agree' if all_equal else 'do NOT all agree'} with the reference planner")
    print(f"baseline_s: {base:.4f}")
    for name, (cold, warm) in times.items():
        print(f"{name}_cold_s: {cold:.4f}")
        print(f"{name}_warm_s: {warm:.4f}")
        print(f"{name}_cold_cpu_s: {cpus[name][0]:.4f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
