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

import functools
import math
import time
import weakref
from typing import Any

import numpy as np

from vineplan import steer_ik
from vineplan.errors import InfeasibleRouteError, InvalidInputError, SolverError, UnknownCostError
from vineplan.feasibility import (
    COMPLIANT,
    KIND_NAMES,
    LEVEL_TOLERANCE,
    PASSIVE,
    R_GEOMETRY,
    network_ends,
    pipe_reason,
    route_limits,
    route_reasons,
    route_tension,
    transition_reason,
    within_limits,
)
from vineplan.network.bend_radius import node_bend_radii
from vineplan.ompl_log import ompl_log_level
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
from vineplan.steer_ik import steer_ik_answer

#: time limit (s) handed to OMPL for the exact search (it normally needs far less)
SOLVE_TIME_LIMIT = 600.0


# ----------------------------------------------------------------------------- OMPL glue
def _ompl():
    import ompl.base as ob
    import ompl.geometric as og

    from vineplan.manoeuvre import seed_is_ours

    seed_is_ours()  # OMPL's seed generator starts at the fit seed before any object draws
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
        self._made: dict[tuple[float, float, float], int] = {}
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
        self.setup.clear()
        self.setup.setPlanner(planner)
        with ompl_log_level("warn"):  # no "Info: Solution found" lines on the console
            return self.setup.solve(float(time_limit))

    def state(self, k: int):
        """A new OMPL state at the site of graph state ``k``."""
        st = self.space.allocState()
        site = tuple(self.sites[k].tolist())
        for i, v in enumerate(site):
            st[i] = v
        # remembered, so cell() of this state (the planner's path, start and goal) needs no
        # nearest-site query; a site shared by two states is left to the query
        self._made[site] = k if self._made.get(site, k) == k else -1
        return st

    def cell(self, st) -> int:
        """Graph state of an OMPL state: the nearest site."""
        k = self._made.get((st[0], st[1], st[2]), -1)
        if k >= 0:
            return k  # a state made at a site: that site is at distance 0
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.sites)
        return int(self._tree.query((st[0], st[1], st[2]))[1])

    def edge(self, a: int, b: int) -> int:
        """Edge index of the transition a -> b, or -1 (a scan of a's few out-edges)."""
        off, dst = self.graph.offsets, self.graph.dst
        if not 0 <= a < len(off) - 1:
            return -1
        lo = int(off[a])
        hit = np.flatnonzero(dst[lo:int(off[a + 1])] == b)
        return lo + int(hit[0]) if len(hit) else -1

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
    a, b = np.take(pos, start, axis=0), np.take(pos, end, axis=0)
    sites = np.empty((2 * m + 2, 3))
    sites[0:2 * m:2] = a + 0.6 * (b - a)
    sites[1:2 * m:2] = b + 0.6 * (a - b)
    sites[2 * m:] = pos[[graph.start_node, graph.goal_node]]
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
                if not within_limits(self.limits, length, cap) or not search.simple(edges):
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
def check_options(*, cost: Any = "default", fit_budget: Any = None, fit_time: Any = None,
                  check_ik: Any = True) -> None:
    """Validate the planner's options; raise a :class:`~vineplan.errors.VineplanError`
    naming the option and what is allowed (never a silent default)."""
    if not isinstance(cost, str) or cost not in COSTS:
        raise UnknownCostError(cost, tuple(COSTS))
    if fit_time is not None:
        raise InvalidInputError("fit_time", fit_time, "nothing: the junction fit is deterministic "
                                "and has no time budget (use fit_budget, a number of states)")
    if fit_budget is not None and (isinstance(fit_budget, bool) or not isinstance(fit_budget, int)
                                   or fit_budget <= 0):
        raise InvalidInputError("fit_budget", fit_budget, "a positive whole number of states")
    if not isinstance(check_ik, bool):
        raise InvalidInputError("check_ik", check_ik, "True or False")


def route_problem(network: Any, robot: Robot, start: str, goal: str, cost: str = "default",
                  fit_budget: int | None = None) -> tuple[RouteGraph, RouteSearch, OmplRouteProblem]:
    """The one construction of the route problem (graph, search, OMPL problem) that
    :func:`plan_route`, :func:`compare_with_ompl` and :func:`benchmark_with_ompl` share.

    Raises :class:`~vineplan.errors.UnknownIdError` (with near matches) for an unknown
    start or goal, :class:`UnknownCostError` for an unknown cost and
    :class:`InvalidInputError` when the goal is the start.
    """
    check_options(cost=cost, fit_budget=fit_budget)
    s_idx = network.nodes.index(start)
    g_idx = network.nodes.index(goal)
    if s_idx == g_idx:
        raise InvalidInputError("goal", goal, "a node other than the start")
    split = split_network(network)          # bends inside pipes become vertex nodes
    pipes, table = feasibility_tables(split.network, robot)
    graph = _graph(split.network, robot, s_idx, g_idx, cost, table, pipes)
    search = RouteSearch(graph, robot, fit_budget)
    problem = OmplRouteProblem(graph, search, split.network)
    problem.split = split
    return graph, search, problem


_SPLITS: list[tuple[Any, Any]] = []
#: the last few route graphs, by (transition table, start, goal, cost): a replan of the
#: same route reuses its graph (an entry holds its table, so the table's id stays unique)
_GRAPHS: list[tuple[tuple[int, int, int, str], RouteGraph]] = []
_GRAPHS_KEPT = 2


def _graph(network: Any, robot: Robot, start: int, goal: int, cost: str, table: Any,
           pipes: Any) -> RouteGraph:
    """:func:`build_graph` for node indices ``start`` -> ``goal``, remembered for the last
    few routes (the graph is a function of the tables, the ends and the cost alone)."""
    key = (id(table), start, goal, cost)
    for k, graph in _GRAPHS:
        if k == key and graph.table is table:
            return graph
    graph = build_graph(network, robot, start, goal, COSTS[cost], table, pipes)
    _GRAPHS.insert(0, (key, graph))
    del _GRAPHS[_GRAPHS_KEPT:]
    return graph


def split_network(network: Any):
    """:func:`vineplan.bends.split_at_vertices` of ``network``, remembered for the last
    few networks (held weakly)."""
    from vineplan.bends import split_at_vertices

    for ref, split in _SPLITS:
        if ref() is network:
            return split
    split = split_at_vertices(network)
    _SPLITS.insert(0, (weakref.ref(network), split))
    del _SPLITS[_TABLES_KEPT:]
    return split


#: the feasibility tables of the last few (network, robot) pairs: a replan on the same
#: network (a PipeNetwork is immutable) reuses them
_TABLES: list[tuple[Any, Robot, Any, Any]] = []
_TABLES_KEPT = 4


def clear_caches() -> None:
    """Forget the remembered feasibility tables, droops and IK answers (the state of a
    fresh process; the junction-fit thresholds: :func:`vineplan.manoeuvre.clear_memory_cache`)."""
    _TABLES.clear()
    _SPLITS.clear()
    _GRAPHS.clear()
    _DROOPS.clear()
    _roll_reference.cache_clear()
    steer_ik.clear_caches()


def feasibility_tables(network: Any, robot: Robot) -> tuple[Any, Any]:
    """``(PipeTable, TransitionTable)`` of ``network`` for ``robot``, computed once per
    pair and kept for the last few pairs (held weakly: a dropped network is forgotten)."""
    from vineplan.feasibility import pipe_table, transition_table

    for ref, rob, pipes, table in _TABLES:
        if ref() is network and rob == robot:
            return pipes, table
    pipes = pipe_table(network, robot)
    table = transition_table(network, robot, pipes)
    _TABLES.insert(0, (weakref.ref(network), robot, pipes, table))
    del _TABLES[_TABLES_KEPT:]
    return pipes, table


def plan_route(network: Any, robot: Robot, start: str, goal: str, *, cost: str = "default",
               fit_budget: int | None = None, check_ik: bool = True,
               fit_time: Any = None) -> BranchPlan:
    """The exact cheapest feasible route from node ``start`` to node ``goal``.

    ``cost``: ``"default"`` (length plus penalties per active steer, per brace and for
    the tail-tension growth, :data:`COSTS`) or ``"length"``. ``fit_budget``: states the
    junction-fit sampling search may add (default
    :data:`vineplan.manoeuvre.STATE_BUDGET`; a count, never a time, so the answer does
    not depend on the machine). ``fit_time`` is no longer accepted (a clear error).
    ``check_ik``: confirm each steer's target with :func:`vineplan.ik.solve_ik` when that
    module is available. Raises :class:`~vineplan.errors.UnknownIdError` (with near
    matches) for an unknown start or goal, :class:`InvalidInputError` for an unknown cost
    or a bad option, :class:`InfeasibleRouteError` listing what blocked when no route exists.
    """
    check_options(cost=cost, fit_budget=fit_budget, fit_time=fit_time, check_ik=check_ik)
    t0 = time.perf_counter()
    graph, search, problem = route_problem(network, robot, start, goal, cost, fit_budget)
    planner = planner_class()(problem.si, problem, route_limits(robot))
    t1 = time.perf_counter()
    status = problem.solve(planner, SOLVE_TIME_LIMIT)
    t2 = time.perf_counter()
    ob, _ = _ompl()
    if status.getStatus() == ob.PlannerStatus.TIMEOUT:
        raise SolverError(f"route search from {start!r} to {goal!r} stopped at OMPL's time limit "
                          f"({SOLVE_TIME_LIMIT:g} s)")
    if planner.edges is None or status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        raise InfeasibleRouteError(start, goal, blocked_reasons(problem.split, robot, graph, search,
                                                                planner.constrained))
    plan = _branch_plan(problem.split, robot, graph, search, planner.edges, start, goal, cost,
                        t2 - t1, check_ik)
    plan.stats.update({"setup_s": t1 - t0, "junction_fit_checks": search.fit_checks,
                       "constrained_search": planner.constrained,
                       "ompl_path_cost": problem.pdef.getSolutionPath().cost(problem.objective).value()})
    return plan


def blocked_reasons(split: Any, robot: Robot, graph: RouteGraph, search: RouteSearch,
                    constrained: bool, limit: int = 12) -> list[tuple[str, str]]:
    """(element, reason) for what blocked the routes the search reached; ``split`` the
    :class:`~vineplan.bends.SplitNetwork` the graph was built on."""
    network = split.network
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
            name = split.pipe_of(pipes.ids[i])
            if why and name not in seen:
                seen.add(name)
                out.append((f"pipe {name}", why))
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
            out.append((split.label(node_ids[int(table.node[t])]), why))
        if len(out) >= limit:
            break
    if not out:
        out.append(("network", "the goal is not connected to the start"))
    return out


def explain_route(network: Any, robot: Robot, start: str, goal: str, *, cost: str = "default",
                  nodes: int = 3) -> list[tuple[str, str, str]]:
    """Why no route reaches ``goal``: at the ``nodes`` junctions the search reached that are
    nearest the goal (fewest pipes away), every candidate branch with its blocking reason.

    Returns ``(node, "from_pipe->to_pipe", reason)`` rows; the reason is ``"open"`` for a
    branch that is feasible (the route is then blocked further on, or by a route-wide
    limit). For ``vineplan plan --explain``.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path

    graph, search, problem = route_problem(network, robot, start, goal, cost)
    split = problem.split
    network = split.network
    _, dist, _ = search.dijkstra()
    table, pipes = graph.table, graph.pipes
    reached = np.array([d < math.inf for d in dist[: graph.start_state]], dtype=bool)
    _, start_arr, end_arr = network_ends(network)
    n = len(network.nodes)
    adj = coo_matrix((np.ones(2 * len(start_arr)), (np.r_[start_arr, end_arr], np.r_[end_arr, start_arr])),
                     shape=(n, n)).tocsr()
    hops = shortest_path(adj, unweighted=True, indices=graph.goal_node)
    at = np.unique(table.node[reached[table.src]]) if len(table) else np.zeros(0, dtype=int)
    at = at[np.isfinite(hops[at])]
    nearest = at[np.argsort(hops[at], kind="stable")][:nodes]
    node_ids = list(network.nodes)
    rows: list[tuple[str, str, str]] = []
    for node in nearest.tolist():
        for t in np.flatnonzero((table.node == node) & reached[table.src]).tolist():
            p_in, p_out = pipes.ids[table.src[t] // 2], pipes.ids[table.dst[t] // 2]
            why = pipe_reason(robot, pipes, int(table.dst[t] // 2))
            if why is None:
                k = int(table.geometry_key[t])
                if table.blocked[t] == 0 and k >= 0 and not search.edge_ok_key(k):
                    why = transition_reason(robot, table, pipes, t, search.key_detail[k], R_GEOMETRY)
                else:
                    why = transition_reason(robot, table, pipes, t)
            rows.append((split.label(node_ids[node]), f"{split.pipe_of(p_in)}->{split.pipe_of(p_out)}",
                         why or "open"))
    return rows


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


def _branch_plan(split: Any, robot: Robot, graph: RouteGraph, search: RouteSearch, edges: list[int],
                 start: str, goal: str, cost_name: str, solve_time: float,
                 check_ik: bool) -> BranchPlan:
    """The plan of the route ``edges`` (the planner's own edge list: the pipes are those
    edges' states, never looked up from positions), named in the original network's ids
    (``split``: the :class:`~vineplan.bends.SplitNetwork` the graph was built on)."""
    network = split.network
    table, pipes = graph.table, graph.pipes
    node_ids = list(network.nodes)
    route_states = [int(graph.dst[e]) for e in edges[:-1]]       # the last edge enters the goal
    pipe_ids = tuple(p for k, p in enumerate(split.pipe_of(pipes.ids[s // 2]) for s in route_states)
                     if k == 0 or split.pipe_of(pipes.ids[route_states[k - 1] // 2]) != p)
    nodes = [start] + [n for n in (node_ids[int(graph.exit_node[s])] for s in route_states)
                       if split.vertex_of(n) is None]
    positions = network.arrays.positions
    radii = node_bend_radii(network)
    rows = []          # (transition, node, visit, distance, pressure) of each decision
    segment_pressures = []
    visits: dict[str, int] = {start: 1}
    distance = 0.0
    capstan = 0.0
    total_turn = 0.0
    for e in edges:
        t = int(graph.transition[e])
        if t >= 0:
            total_turn += float(table.turn[t])
            node = node_ids[int(table.node[t])]
            visits[node] = visits.get(node, 0) + 1
            if table.kind[t] != PASSIVE or table.turn[t] > LEVEL_TOLERANCE:
                _, before = route_tension(robot, capstan)
                segment_pressures.append(before)
                # pressure to grow on past this bend: bends so far plus this turn
                _, pressure = route_tension(robot, capstan + float(table.capstan[t]))
                rows.append((t, node, visits[node], distance, pressure))
        capstan += float(graph.capstan[e])
        distance += float(graph.length[e])
    # the unsteered tip's droop at each decision, the ones not yet known in one batch
    droops = _droops(robot, [_droop_request(split, table, pipes, d[0], d[1]) for d in rows])
    decisions = [_decision(split, robot, table, pipes, *d, positions, radii, droop)
                 for d, droop in zip(rows, droops)]
    total_turn += float(sum(pipes.internal_turn[s // 2] for s in route_states))
    t_ik, c_ik = time.perf_counter(), time.process_time()
    if check_ik:
        ways = [_ways_on(split, table, pipes, d[0], d[1]) if table.kind[d[0]] == COMPLIANT else None
                for d in rows]
        decisions = steer_ik.confirm_with_ik(robot, decisions, ways)
    t_ik, c_ik = time.perf_counter() - t_ik, time.process_time() - c_ik
    tension, pressure = route_tension(robot, capstan)
    segment_pressures.append(pressure)
    return BranchPlan(start, goal, cost_name, float(graph.cost[edges].sum()),
                      float(graph.length[edges].sum()), tuple(nodes), pipe_ids, tuple(decisions),
                      total_turn, capstan, tension, pressure, "TransitionGraphPlanner", solve_time,
                      robot.name, {"ik_s": t_ik, "ik_cpu_s": c_ik}, tuple(segment_pressures), network.name)


def _ways_on(split: Any, table: Any, pipes: Any, t: int, node: str
             ) -> tuple[tuple[tuple[float, float, float], ...], tuple[float, ...], int]:
    """``(headings (k, 3) unit world, diameters (k,) m, index of the planned way)`` of every
    way on from transition row ``t``'s incoming state at ``node``: the candidates among
    which feasibility's selection rule (:func:`vineplan.transitions.branches_taken`)
    picks the branch a steered tip enters."""
    from vineplan.errors import NetworkValidationError

    lo = int(np.searchsorted(table.src, table.src[t], side="left"))   # rows sorted by src
    hi = int(np.searchsorted(table.src, table.src[t], side="right"))
    heads = []
    for r in range(lo, hi):
        try:
            heads.append(split.network.heading_leaving(pipes.ids[int(table.dst[r]) // 2], node))
        except NetworkValidationError:   # no drawn extent (a pump): feasibility's placeholder
            heads.append(np.array([0.0, 0.0, 1.0]))
    return (tuple(tuple(float(v) for v in h) for h in heads),
            tuple(float(pipes.diameter[int(table.dst[r]) // 2]) for r in range(lo, hi)), t - lo)


def _droop_request(split: Any, table: Any, pipes: Any, t: int, node: str
                   ) -> tuple[tuple[float, float, float], float | None]:
    """``(incoming heading, diameter guiding the tip or None)`` of the unsteered tip's droop
    at transition row ``t`` (at node ``node``): with one way on the pipe still guides it."""
    i_in = int(table.src[t]) // 2
    h_in = split.network.heading_entering(pipes.ids[i_in], node)
    ways = int(np.searchsorted(table.src, table.src[t], side="right")
               - np.searchsorted(table.src, table.src[t], side="left"))   # rows sorted by src
    return tuple(float(v) for v in h_in), float(pipes.diameter[i_in]) if ways == 1 else None


def _decision(split: Any, robot: Robot, table: Any, pipes: Any, t: int, node: str, visit: int,
              distance: float, pressure: float, positions: np.ndarray, radii: np.ndarray,
              droop: float) -> Decision:
    """The :class:`Decision` of transition row ``t`` reached at arc length ``distance`` (m);
    ``positions`` (N, 3) m and ``radii`` (N,) m the split network's nodes and bend radii;
    ``droop`` (rad) the unsteered tip's there (:func:`_droops` of :func:`_droop_request`)."""
    network = split.network
    from vineplan.transitions import tip_play

    i_in, i_out = int(table.src[t]) // 2, int(table.dst[t]) // 2
    p_in, p_out = pipes.ids[i_in], pipes.ids[i_out]
    h_in = network.heading_entering(p_in, node)
    h_out = network.heading_leaving(p_out, node)
    d_in, d_out = float(pipes.diameter[i_in]), float(pipes.diameter[i_out])
    kind = KIND_NAMES[int(table.kind[t])]
    # what the unsteered tip does here: the passive way on from the same incoming state
    lo = int(np.searchsorted(table.src, table.src[t], side="left"))   # rows sorted by src
    hi = int(np.searchsorted(table.src, table.src[t], side="right"))
    same = lo + np.flatnonzero(table.kind[lo:hi] == PASSIVE)
    ways = hi - lo
    if ways == 1 and droop >= tip_play(robot, d_in) - 1e-9 and droop > 0:
        lead = f"unsteered, the tip droops {math.degrees(droop):.3g} deg (as far as the pipe allows)"
    else:
        lead = f"unsteered, the tip droops {math.degrees(droop):.3g} deg"
    if len(same):
        taken = split.pipe_of(pipes.ids[int(table.dst[same[0]]) // 2])
        behaviour = f"{lead} and enters {taken} by itself"
        if taken == split.pipe_of(p_out) and same[0] == t:
            behaviour += "; no steer"
    else:
        behaviour = f"{lead} and is not clearly guided into any way on (wedged or ambiguous)"
    r_eff, spacing = robot.r_eff, robot.joint_spacing
    return Decision(
        node, split.pipe_of(p_in), split.pipe_of(p_out), round(distance, 9), float(table.turn[t]),
        tuple(round(float(v), 12) for v in table.direction[t]), bool(table.brace[t]),
        round(pressure, 6), kind, float(table.theta[t]), float(table.beta[t]), "", None,
        visit=visit, site="node" if split.vertex_of(node) is None else "vertex",
        steer_start_m=round(max(distance - d_in / 2.0, 0.0), 9),
        release_m=round(distance + r_eff + spacing + d_out / 2.0, 9),
        passive_behaviour=behaviour,
        position=tuple(float(v) for v in positions[int(table.node[t])]),
        diameter_in_m=d_in, diameter_out_m=d_out,
        heading_in=tuple(float(v) for v in h_in), heading_out=tuple(float(v) for v in h_out),
        roll_reference=_roll_reference(tuple(float(v) for v in h_in)),
        bend_radius_m=float(radii[int(table.node[t])]))


@functools.lru_cache(maxsize=4096)
def _roll_reference(heading: tuple[float, float, float]) -> tuple[float, float, float]:
    """The world vector of frame {2}'s y (:func:`vineplan.kinematics.device_frame`) for an
    incoming heading, remembered (a replan asks again)."""
    from vineplan.kinematics import device_frame

    return tuple(float(v) for v in device_frame(np.array(heading))[:, 1])


#: droops already computed, by (robot, heading, diameter): a replan asks again
_DROOPS: dict[tuple[Robot, tuple[float, float, float], float | None], float] = {}
_DROOPS_KEPT = 4096


def _droops(robot: Robot, requests: list[tuple[tuple[float, float, float], float | None]]
            ) -> list[float]:
    """:func:`vineplan.transitions.passive_droop` (rad) of each ``(heading, diameter)``
    request, remembered; those not yet known are computed in one batched
    :func:`~vineplan.transitions.passive_droops` call (row by row the same bisection)."""
    from vineplan.kinematics import as_direction
    from vineplan.transitions import passive_droops, tip_play

    if len(_DROOPS) > _DROOPS_KEPT:
        _DROOPS.clear()
    missing = [r for r in dict.fromkeys(requests) if (robot, *r) not in _DROOPS]
    if missing:
        heads = np.array([as_direction(np.array(h), "heading") for h, _ in missing])
        # no diameter: a free droop (bounded by the joint limit alone, as passive_droop)
        limit = np.array([math.inf if d is None else tip_play(robot, d) for _, d in missing])
        for r, v in zip(missing, passive_droops(robot, heads, None, limit).tolist()):
            _DROOPS[(robot, *r)] = v
    return [_DROOPS[(robot, *r)] for r in requests]


def compare_with_ompl(network: Any, robot: Robot, start: str, goal: str, *,
                      cost: str = "default", planners: tuple[str, ...] = ("RRTstar", "BITstar"),
                      time_limit: float = 1.0) -> dict[str, dict[str, Any]]:
    """Run OMPL's own planners on the same ProblemDefinition as :func:`plan_route`.

    Returns ``{planner: {"solved", "exact", "cost", "time_s", "states"}}``, the
    project's :class:`TransitionGraphPlanner` included. OMPL's PRM/PRM* are not offered:
    they grow their roadmap in a second thread, which deadlocks on the Python
    callbacks of this problem (validity, motion validator, objective). ``time_limit`` is
    OMPL's own budget for its sampling planners (their answers are timed experiments,
    not plans); the project's planner does not depend on it.
    """
    import ompl.geometric as og

    graph, _, problem = route_problem(network, robot, start, goal, cost)
    results: dict[str, dict[str, Any]] = {}
    with ompl_log_level("none"):
        for name in ("TransitionGraphPlanner", *planners):
            planner = _planner_named(name, problem, graph, robot, og)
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
    return results


def _planner_named(name: str, problem: OmplRouteProblem, graph: RouteGraph, robot: Robot, og: Any):
    """The project's planner or OMPL's planner ``name`` on ``problem``."""
    if name == "TransitionGraphPlanner":
        return planner_class()(problem.si, problem, route_limits(robot))
    if not isinstance(name, str) or not hasattr(og, name):
        raise InvalidInputError("planners", name, "names of ompl.geometric planners, e.g. RRTConnect")
    planner = getattr(og, name)(problem.si)
    if hasattr(planner, "setRange"):
        # a step is one transition to any state: no index-space steering
        planner.setRange(float(graph.n_states))
    return planner


def benchmark_with_ompl(network: Any, robot: Robot, start: str, goal: str, log_path: str, *,
                        cost: str = "default", planners: tuple[str, ...] = ("RRTConnect", "RRTstar"),
                        time_limit: float = 1.0, runs: int = 3) -> str:
    """``ompl.tools.Benchmark`` of :class:`TransitionGraphPlanner` and OMPL's ``planners``
    on the route problem's SimpleSetup; writes OMPL's log (for ``ompl_benchmark_statistics``
    / Planner Arena) to ``log_path`` and returns it. Paths are not simplified."""
    import ompl.geometric as og
    import ompl.tools as ot

    graph, _, problem = route_problem(network, robot, start, goal, cost)
    bench = ot.Benchmark(problem.setup, f"{network.name}: {start} -> {goal} ({cost})")
    for name in ("TransitionGraphPlanner", *planners):
        bench.addPlanner(_planner_named(name, problem, graph, robot, og))
    request = ot.Request()
    request.maxTime, request.runCount = float(time_limit), int(runs)
    request.displayProgress, request.simplify = False, False
    request.saveConsoleOutput = False  # else OMPL writes a .console file into the cwd
    with ompl_log_level("none"):
        bench.benchmark(request)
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
    "check_options",
    "clear_caches",
    "compare_with_ompl",
    "explain_route",
    "feasibility_tables",
    "plan_route",
    "planner_class",
    "route_problem",
    "steer_ik_answer",
]
