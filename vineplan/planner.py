"""Branch planner: an exact route search stated and run through OMPL (docs/planner.md).

The route problem in OMPL's terms (:class:`OmplRouteProblem`):

* **State space**: ``ob.RealVectorStateSpace(3)``; every state of the transition graph
  (:mod:`vineplan.route_search`: directed pipes, a virtual start and goal) has a site in
  space and every point stands for the state of its nearest site (a Voronoi cell).
* **SpaceInformation**: a state is valid unless its pipe cannot be entered; a custom
  ``ob.MotionValidator`` accepts a motion iff its cells form a feasible transition
  (:mod:`vineplan.feasibility`, the junction fit of :mod:`vineplan.manoeuvre` lazily).
* **OptimizationObjective**: ``motionCost(s1, s2)`` is the transition's cost (the pipe
  entered, plus for ``cost="default"`` the penalties); infinite for a non-transition.
* **ProblemDefinition**: the virtual start's site, a ``GoalState`` at the goal's site.
* **Planner**: :class:`TransitionGraphPlanner`, an ``ob.Planner`` subclass whose
  ``solve(ptc)`` runs the exact search of :class:`~vineplan.route_search.RouteSearch`
  (Dijkstra; if the cheapest route breaks the tail or pressure limit, a resource-
  constrained label-setting search). OMPL's own planners (RRT, RRTConnect, RRT*,
  AORRTC, BIT*) run on the same ProblemDefinition: :func:`compare_with_ompl`.
"""

from __future__ import annotations

import math
import time
import weakref
from typing import Any

import numpy as np

from vineplan.errors import InfeasibleRouteError, InvalidInputError, SolverError, UnknownCostError
from vineplan.feasibility import (
    ACTIVE,
    COMPLIANT,
    KIND_NAMES,
    R_GEOMETRY,
    network_ends,
    pipe_reason,
    route_limits,
    route_reasons,
    route_tension,
    transition_reason,
)
from vineplan.plan import BranchPlan, Decision
from vineplan.robot import Robot
from vineplan.route_search import (
    COSTS,
    CostWeights,
    RouteGraph,
    RouteSearch,
    SearchStopped,
    build_graph,
)
from vineplan.tolerances import tol

#: time limit (s) handed to OMPL for the exact search (it normally needs far less)
SOLVE_TIME_LIMIT = 600.0


# ----------------------------------------------------------------------------- OMPL glue
def _ompl():
    import ompl.base as ob
    import ompl.geometric as og

    return ob, og


class OmplRouteProblem:
    """The route problem in OMPL's terms (see the module docstring).

    The state space is ``ob.RealVectorStateSpace(3)`` over the network's bounding box:
    every graph state has a *site*, a point in space (a directed pipe: 60 % of the way
    from its entry node to its exit node; the virtual start and goal: their nodes), and
    every point of the box stands for the state of its nearest site (a Voronoi cell).
    So OMPL's sampling planners sample and steer in space and the nearest-neighbour
    structure they build is the network's own, while the graph planner's path is the
    sequence of sites. A motion is valid iff the cells form a feasible transition.
    """

    def __init__(self, graph: RouteGraph, search: RouteSearch, network: Any):
        ob, og = _ompl()
        self.graph, self.search = graph, search
        self.sites = _sites(network, graph)
        self._tree = None
        lo, hi = self.sites.min(axis=0), self.sites.max(axis=0)
        pad = 0.01 * float(np.max(hi - lo)) + 1e-3
        self.space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        for i in range(3):
            bounds.setLow(i, float(lo[i] - pad))
            bounds.setHigh(i, float(hi[i] + pad))
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        # OMPL holds the Python callbacks and subclasses below through shared pointers:
        # they must not refer back to this object strongly, or the cycle outlives the
        # interpreter (nanobind reports it as a leak at exit)
        problem = weakref.proxy(self)
        passable = (graph.pipes.blocked == 0).tolist()
        m2 = 2 * len(passable)

        def valid(st) -> bool:
            k = problem.cell(st)
            return k >= m2 or passable[k // 2]

        self.si.setStateValidityChecker(valid)

        class TransitionMotionValidator(ob.MotionValidator):
            """A motion is valid iff its end cells form a feasible transition."""

            def checkMotion(self, s1, s2, *rest):
                e = problem.edge(problem.cell(s1), problem.cell(s2))
                return e >= 0 and problem.search.edge_ok(e)

        class RouteCostObjective(ob.OptimizationObjective):
            """motionCost(s1, s2): cost of the transition (infinite if there is none)."""

            def stateCost(self, s):
                return ob.Cost(0.0)

            def motionCost(self, s1, s2):
                e = problem.edge(problem.cell(s1), problem.cell(s2))
                return ob.Cost(float(problem.graph.cost[e]) if e >= 0 else math.inf)

            def motionCostHeuristic(self, s1, s2):
                return ob.Cost(0.0)

        self.motion_validator = TransitionMotionValidator(self.si)
        self.si.setMotionValidator(self.motion_validator)
        self.si.setup()
        self.objective = RouteCostObjective(self.si)
        # a SimpleSetup owns the ProblemDefinition: its solve() calls the planner's
        # solve(ptc) from C++, as for any OMPL planner
        self.setup = og.SimpleSetup(self.si)
        self.start = self.state(graph.start_state)
        self.goal = self.state(graph.goal_state)
        self.setup.setStartAndGoalStates(self.start, self.goal)
        self.setup.setOptimizationObjective(self.objective)
        self.pdef = self.setup.getProblemDefinition()

    def solve(self, planner, time_limit: float):
        """Run ``planner`` on this problem through ``SimpleSetup.solve`` (a fresh start:
        earlier solutions are cleared); returns OMPL's PlannerStatus."""
        import ompl.util as ou

        self.setup.clear()
        self.setup.setPlanner(planner)
        level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_WARN)  # no "Info: Solution found" lines on the console
        try:
            return self.setup.solve(float(time_limit))
        finally:
            ou.setLogLevel(level)

    def state(self, k: int):
        """A new OMPL state at the site of graph state ``k``."""
        st = self.space.allocState()
        for i, v in enumerate(self.sites[k].tolist()):
            st[i] = v
        return st

    def cell(self, st) -> int:
        """Graph state of an OMPL state: the nearest site."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.sites)
        return int(self._tree.query((st[0], st[1], st[2]))[1])

    def edge(self, a: int, b: int) -> int:
        """Edge index of the transition a -> b, or -1 (a scan of a's few out-edges)."""
        off, dst = self.search.off, self.search.dst
        if not 0 <= a < len(off) - 1:
            return -1
        for e in range(off[a], off[a + 1]):
            if dst[e] == b:
                return e
        return -1

    def path_states(self) -> list[int]:
        """The graph-state sequence of the problem definition's solution path."""
        path = self.pdef.getSolutionPath()
        if path is None:
            return []
        return [self.cell(path.getState(i)) for i in range(path.getStateCount())]


def _sites(network: Any, graph: RouteGraph) -> np.ndarray:
    """(S, 3) site of every graph state (see :class:`OmplRouteProblem`), m.

    Sites of pipes between the same two nodes would coincide: a tiny offset along z,
    different for every state, keeps them apart.
    """
    pos, start, end = network_ends(network)
    m = len(start)
    entry = np.empty((2 * m, 3))
    exit_ = np.empty((2 * m, 3))
    entry[0::2], exit_[0::2] = pos[start], pos[end]
    entry[1::2], exit_[1::2] = pos[end], pos[start]
    sites = np.vstack((entry + 0.6 * (exit_ - entry), pos[[graph.start_node, graph.goal_node]]))
    extent = float(np.max(np.ptp(pos, axis=0))) if len(pos) > 1 else 1.0
    sites[:, 2] += 1e-7 * max(extent, 1.0) * (np.arange(len(sites)) % 1009)
    return sites


def _make_planner_class():
    ob, og = _ompl()

    class TransitionGraphPlanner(ob.Planner):
        """Exact route planner over the transition graph, an OMPL ``Planner``."""

        def __init__(self, si, problem: OmplRouteProblem, limits: tuple[float, float]):
            super().__init__(si, "TransitionGraphPlanner")
            self.problem = problem
            self.limits = limits
            self.edges: list[int] | None = None
            self.constrained = False

        def solve(self, ptc):
            """``ptc``: the PlannerTerminationCondition SimpleSetup passes (or a time in s
            when called from Python); the search polls it and stops with TIMEOUT."""
            search, graph = self.problem.search, self.problem.graph
            if hasattr(ptc, "eval"):
                search.should_stop = ptc.eval
            else:
                deadline = time.perf_counter() + float(ptc)
                search.should_stop = lambda: time.perf_counter() > deadline
            try:
                edges = self._search(search, graph)
            except SearchStopped:
                return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
            finally:
                search.should_stop = None
            self.edges = edges
            if edges is None:
                return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE)
            path = og.PathGeometric(self.getSpaceInformation())
            states = [graph.start_state] + [int(graph.dst[e]) for e in edges]
            for v in states:
                path.append(self.problem.state(v))
            self.getProblemDefinition().addSolutionPath(path)
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)

        def _search(self, search, graph):
            edges, _, _ = search.dijkstra()
            if edges is not None:
                length = float(graph.length[edges].sum())
                cap = float(graph.capstan[edges].sum())
                if length > self.limits[0] + tol.length or cap > self.limits[1] + 1e-12 or \
                        not search.simple(edges):
                    self.constrained = True
                    edges = search.constrained(*self.limits)
            return edges

    return TransitionGraphPlanner


_PLANNER_CLASS = None


def planner_class():
    """The :class:`TransitionGraphPlanner` class (an ``ompl.base.Planner`` subclass)."""
    global _PLANNER_CLASS
    if _PLANNER_CLASS is None:
        _PLANNER_CLASS = _make_planner_class()
    return _PLANNER_CLASS


# ----------------------------------------------------------------------------- public API
def plan_route(network: Any, robot: Robot, start: str, goal: str, *, cost: str = "default",
               fit_time: float | None = None, check_ik: bool = True) -> BranchPlan:
    """The exact cheapest feasible route from node ``start`` to node ``goal``.

    ``cost``: ``"default"`` (length plus penalties per active steer, per brace and for
    the tail-tension growth, :data:`COSTS`) or ``"length"``. ``fit_time``: time budget
    (s) per junction-fit search (default :data:`vineplan.manoeuvre.TIME_BUDGET`).
    ``check_ik``: confirm each decision's target with :func:`vineplan.ik.solve_ik` when
    that module is available. Raises :class:`~vineplan.errors.UnknownIdError` (with
    near matches) for an unknown start or goal, :class:`InvalidInputError` for an
    unknown cost, :class:`InfeasibleRouteError` listing what blocked when no route exists.
    """
    if cost not in COSTS:
        raise UnknownCostError(cost, COSTS)
    s_idx = network.nodes.index(start)
    g_idx = network.nodes.index(goal)
    if s_idx == g_idx:
        raise InvalidInputError("goal", goal, "a node other than the start")
    t0 = time.perf_counter()
    graph = build_graph(network, robot, s_idx, g_idx, COSTS[cost])
    search = RouteSearch(graph, robot, fit_time)
    problem = OmplRouteProblem(graph, search, network)
    planner = planner_class()(problem.si, problem, route_limits(robot))
    t1 = time.perf_counter()
    status = problem.solve(planner, SOLVE_TIME_LIMIT)
    t2 = time.perf_counter()
    ob, _ = _ompl()
    if status.getStatus() == ob.PlannerStatus.TIMEOUT:
        raise SolverError(f"route search from {start!r} to {goal!r} stopped at OMPL's time limit "
                          f"({SOLVE_TIME_LIMIT:g} s)")
    if planner.edges is None or status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        raise InfeasibleRouteError(start, goal, blocked_reasons(network, robot, graph, search,
                                                                planner.constrained))
    states = problem.path_states()
    plan = _branch_plan(network, robot, graph, search, planner.edges, states, start, goal, cost,
                        t2 - t1, check_ik)
    plan.stats.update({"setup_s": t1 - t0, "junction_fit_checks": search.fit_checks,
                       "constrained_search": planner.constrained,
                       "ompl_path_cost": problem.pdef.getSolutionPath().cost(problem.objective).value()})
    return plan


def blocked_reasons(network: Any, robot: Robot, graph: RouteGraph, search: RouteSearch,
                    constrained: bool, limit: int = 12) -> list[tuple[str, str]]:
    """(element, reason) for what blocked the routes the search reached."""
    edges, dist, _ = search.dijkstra()
    reached = np.array([d < math.inf for d in dist[: graph.start_state]] + [True, False])
    out: list[tuple[str, str]] = []
    table, pipes = graph.table, graph.pipes
    node_ids = list(network.nodes)
    if edges is not None or constrained:
        why = []
        if edges:
            why = route_reasons(robot, float(graph.length[edges].sum()),
                                float(graph.capstan[edges].sum()))
            twice = _tight_revisit(graph, edges)
            if twice is not None:
                why.append(f"the cheapest route passes {node_ids[twice]} twice, too narrow for the "
                           f"device beside the body (< {(robot.body_diameter + robot.outer_diameter) * 1e3:.3g} mm)")
        out.append(("route", "; ".join(why) + ("; " if why else "") + "no other route keeps the "
                    "tail-length and growth-pressure limits and passes tight nodes once"))
    # pipes that could not be entered from reached nodes
    seen: set[str] = set()
    _, start_node, end_node = network_ends(network)
    reached_nodes = set()
    for st in np.flatnonzero(reached[: graph.start_state]):
        i = st // 2
        reached_nodes.add(int(end_node[i] if st % 2 == 0 else start_node[i]))
    reached_nodes.add(graph.start_node)
    for i in np.flatnonzero(pipes.blocked != 0):
        if int(start_node[i]) in reached_nodes or int(end_node[i]) in reached_nodes:
            why = pipe_reason(robot, pipes, int(i))
            if why and pipes.ids[i] not in seen:
                seen.add(pipes.ids[i])
                out.append((pipes.ids[i], why))
    # transitions out of reached states that were blocked
    rows = np.flatnonzero(reached[table.src] & ((table.blocked != 0) | (table.geometry_key >= 0)))
    for t in rows.tolist():
        k = int(table.geometry_key[t])
        detail = ""
        if table.blocked[t] == 0:
            if k < 0 or search.key_status[k] != 0:
                continue
            detail = search.key_detail[k]
            code = R_GEOMETRY
        else:
            code = int(table.blocked[t])
        why = transition_reason(robot, table, pipes, t, detail, code)
        if why:
            out.append((node_ids[int(table.node[t])], why))
        if len(out) >= limit:
            break
    if not out:
        out.append(("network", "the goal is not connected to the start"))
    return out


def _tight_revisit(graph: RouteGraph, edges: list[int]) -> int | None:
    """The first tight node the path passes a second time, or None."""
    seen = {graph.start_node}
    for e in edges:
        node = int(graph.exit_node[graph.dst[e]])
        if node >= 0 and graph.tight[node]:
            if node in seen:
                return node
            seen.add(node)
    return None


def _branch_plan(network: Any, robot: Robot, graph: RouteGraph, search: RouteSearch, edges: list[int],
                 states: list[int], start: str, goal: str, cost_name: str, solve_time: float,
                 check_ik: bool) -> BranchPlan:
    table, pipes = graph.table, graph.pipes
    node_ids = list(network.nodes)
    route_states = states[1:-1]
    pipe_ids = tuple(pipes.ids[s // 2] for s in route_states)
    nodes = [start] + [node_ids[int(graph.exit_node[s])] for s in route_states]
    decisions = []
    distance = 0.0
    capstan = 0.0
    total_turn = 0.0
    for e in edges:
        t = int(graph.transition[e])
        if t >= 0:
            total_turn += float(table.turn[t])
        if t >= 0 and table.kind[t] in (ACTIVE, COMPLIANT):
            # pressure to grow on through this junction: bends so far plus this turn
            _, pressure = route_tension(robot, capstan + float(table.capstan[t]))
            p_in, p_out = pipes.ids[table.src[t] // 2], pipes.ids[table.dst[t] // 2]
            decisions.append(Decision(
                node_ids[int(table.node[t])], p_in, p_out, round(distance, 9), float(table.turn[t]),
                tuple(round(float(v), 9) for v in table.direction[t]), bool(table.brace[t]),
                round(pressure, 6), KIND_NAMES[int(table.kind[t])], float(table.theta[t]),
                float(table.beta[t]), ""))
        capstan += float(graph.capstan[e])
        distance += float(graph.length[e])
    total_turn += float(sum(pipes.internal_turn[s // 2] for s in route_states))
    if check_ik:
        decisions = _confirm_with_ik(robot, network, decisions)
    tension, pressure = route_tension(robot, capstan)
    return BranchPlan(start, goal, cost_name, float(graph.cost[edges].sum()),
                      float(graph.length[edges].sum()), tuple(nodes), pipe_ids, tuple(decisions),
                      total_turn, capstan, tension, pressure, "TransitionGraphPlanner", solve_time,
                      robot.name, {})


def _confirm_with_ik(robot: Robot, network: Any, decisions: list[Decision]) -> list[Decision]:
    """Ask the IK solver about each decision's target (only the final plan's few), with
    its compiled ``fast`` backend (IPOPT would cost ~30 ms a decision), and keep the
    spool angles it returns as the decision's command."""
    from dataclasses import replace

    from vineplan.errors import VineplanError
    from vineplan.ik import solve_ik
    from vineplan.kinematics import world_to_device
    from vineplan.statics import STANDARD_GRAVITY

    out = []
    for d in decisions:
        heading = network.heading_entering(d.from_pipe, d.junction)
        gravity = world_to_device(heading, np.array([0.0, 0.0, -STANDARD_GRAVITY]))
        try:
            sol = solve_ik(robot, np.array(d.tip_direction), gravity=gravity, backend="fast")
        except VineplanError as exc:  # e.g. no C compiler for the fast backend: report it
            out.append(replace(d, ik_status=f"ik failed: {exc}"))
            continue
        status = f"{'reachable' if sol.reachable else 'unreachable'} ({sol.status})"
        spools = tuple(float(a) for a in sol.spool_angles)
        out.append(replace(d, ik_status=status, spool_angles=spools))
    return out


def compare_with_ompl(network: Any, robot: Robot, start: str, goal: str, *,
                      cost: str = "default", planners: tuple[str, ...] = ("RRTstar", "BITstar"),
                      time_limit: float = 1.0) -> dict[str, dict[str, Any]]:
    """Run OMPL's own planners on the same ProblemDefinition as :func:`plan_route`.

    Returns ``{planner: {"solved", "exact", "cost", "time_s", "states"}}``, the
    project's :class:`TransitionGraphPlanner` included. OMPL's PRM/PRM* are not offered:
    they grow their roadmap in a second thread, which deadlocks on the Python
    callbacks of this problem (validity, motion validator, objective).
    """
    import ompl.geometric as og
    import ompl.util as ou

    s_idx, g_idx = network.nodes.index(start), network.nodes.index(goal)
    graph = build_graph(network, robot, s_idx, g_idx, COSTS[cost])
    search = RouteSearch(graph, robot, None)
    problem = OmplRouteProblem(graph, search, network)
    results: dict[str, dict[str, Any]] = {}
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        for name in ("TransitionGraphPlanner", *planners):
            if name == "TransitionGraphPlanner":
                planner = planner_class()(problem.si, problem, route_limits(robot))
            else:
                planner = getattr(og, name)(problem.si)
                if hasattr(planner, "setRange"):
                    # a step is one transition to any state: no index-space steering
                    planner.setRange(float(graph.n_states))
            t0 = time.perf_counter()
            status = problem.solve(planner, time_limit)
            dt = time.perf_counter() - t0
            exact = problem.pdef.hasExactSolution()
            path = problem.pdef.getSolutionPath() if problem.pdef.hasSolution() else None
            results[name] = {
                "solved": bool(exact),
                "status": status.asString(),
                "cost": path.cost(problem.objective).value() if (path is not None and exact) else math.inf,
                "time_s": dt,
                "states": problem.path_states() if exact else [],
            }
    finally:
        ou.setLogLevel(level)
    return results


def benchmark_with_ompl(network: Any, robot: Robot, start: str, goal: str, log_path: str, *,
                        cost: str = "default", planners: tuple[str, ...] = ("RRTConnect", "RRTstar"),
                        time_limit: float = 1.0, runs: int = 3) -> str:
    """``ompl.tools.Benchmark`` of :class:`TransitionGraphPlanner` and OMPL's ``planners``
    on the route problem's SimpleSetup; writes OMPL's log (for ``ompl_benchmark_statistics``
    / Planner Arena) to ``log_path`` and returns it. Paths are not simplified."""
    import ompl.geometric as og
    import ompl.tools as ot
    import ompl.util as ou

    if cost not in COSTS:
        raise UnknownCostError(cost, COSTS)
    graph = build_graph(network, robot, network.nodes.index(start), network.nodes.index(goal),
                        COSTS[cost])
    problem = OmplRouteProblem(graph, RouteSearch(graph, robot, None), network)
    bench = ot.Benchmark(problem.setup, f"{network.name}: {start} -> {goal} ({cost})")
    bench.addPlanner(planner_class()(problem.si, problem, route_limits(robot)))
    for name in planners:
        planner = getattr(og, name)(problem.si)
        if hasattr(planner, "setRange"):
            planner.setRange(float(graph.n_states))
        bench.addPlanner(planner)
    request = ot.Request()
    request.maxTime, request.runCount = float(time_limit), int(runs)
    request.displayProgress, request.simplify = False, False
    request.saveConsoleOutput = False  # else OMPL writes a .console file into the cwd
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        bench.benchmark(request)
    finally:
        ou.setLogLevel(level)
    bench.saveResultsToFile(str(log_path))
    return str(log_path)


__all__ = [
    "COSTS",
    "CostWeights",
    "OmplRouteProblem",
    "RouteGraph",
    "UnknownCostError",
    "benchmark_with_ompl",
    "blocked_reasons",
    "build_graph",
    "compare_with_ompl",
    "plan_route",
    "planner_class",
]
