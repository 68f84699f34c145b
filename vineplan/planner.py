"""Branch planner: an exact route search stated and run through OMPL (docs/planner.md).

The route problem in OMPL's terms:

* **State space**: ``ob.DiscreteStateSpace(0, 2M + 1)``. State ``2i`` is pipe ``i``
  travelled from its start node to its end node, ``2i + 1`` the reverse; ``2M`` is the
  virtual *start* (the robot at the start node, not yet in a pipe), ``2M + 1`` the
  virtual *goal* (arrived at the goal node).
* **SpaceInformation**: a state is valid unless its pipe cannot be entered; a motion
  ``s1 -> s2`` is valid iff it is a feasible transition (:mod:`vineplan.feasibility`,
  the junction-fit check of :mod:`vineplan.manoeuvre` run lazily); a custom
  ``ob.MotionValidator``.
* **OptimizationObjective**: ``motionCost(s1, s2)`` is the cost of entering s2's pipe
  from s1 (its length plus, for ``cost="default"``, the penalties); infinite for a
  motion that is not a transition.
* **ProblemDefinition**: start state ``2M``, goal state ``2M + 1``.
* **Planner**: :class:`TransitionGraphPlanner`, an ``ob.Planner`` subclass whose
  ``solve(ptc)`` runs Dijkstra over the transition graph (exact), then checks the
  route-wide limits (tail length, growth pressure); if the cheapest route breaks one,
  an exact resource-constrained label-setting search takes over. OMPL's own planners
  (RRT*, BIT*, ...) run on the same ProblemDefinition: :func:`compare_with_ompl`.
"""

from __future__ import annotations

import heapq
import math
import time
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from vineplan.errors import InfeasibleRouteError, InvalidInputError
from vineplan.feasibility import (
    ACTIVE,
    COMPLIANT,
    KIND_NAMES,
    R_GEOMETRY,
    PipeTable,
    TransitionTable,
    pipe_reason,
    pipe_table,
    route_limits,
    route_reasons,
    route_tension,
    transition_reason,
    transition_table,
)
from vineplan.plan import BranchPlan, Decision
from vineplan.robot import Robot
from vineplan.tolerances import tol


@dataclass(frozen=True)
class CostWeights:
    """Penalties of the ``default`` cost, in metres of pipe: per active steer, per brace,
    and per unit of capstan exponent sum(mu phi) (a factor e of tail tension)."""

    steer: float = 0.5
    brace: float = 1.0
    tension: float = 1.0


COSTS = {"default": CostWeights(), "length": CostWeights(0.0, 0.0, 0.0)}


class UnknownCostError(InvalidInputError):
    """A cost name that :func:`plan_route` does not know."""

    def __init__(self, cost: object):
        super().__init__("cost", cost, f"one of: {', '.join(COSTS)}")
        self.args = (f"Unknown cost {cost!r}. Available: {', '.join(COSTS)}.",)

    def __str__(self) -> str:
        return self.args[0]


# ----------------------------------------------------------------------------- the graph
@dataclass(frozen=True)
class RouteGraph:
    """The transition graph as flat arrays (CSR by source state).

    Edge ``e`` goes ``src[e] -> dst[e]`` with ``cost``, ``length`` (m) and ``capstan``
    (sum mu phi added); ``key`` is the junction-fit key (-1: none), ``transition`` the
    row in ``table`` (-1: a start or goal edge). ``offsets`` (S + 1,) index the edges of
    each source state. ``start_state`` / ``goal_state`` are the virtual states.
    """

    src: np.ndarray
    dst: np.ndarray
    cost: np.ndarray
    length: np.ndarray
    capstan: np.ndarray
    key: np.ndarray
    transition: np.ndarray
    offsets: np.ndarray
    start_state: int
    goal_state: int
    table: TransitionTable
    pipes: PipeTable
    start_node: int
    goal_node: int

    @property
    def n_states(self) -> int:
        return self.goal_state + 1


def build_graph(network: Any, robot: Robot, start: int, goal: int, weights: CostWeights,
                table: TransitionTable | None = None, pipes: PipeTable | None = None) -> RouteGraph:
    """The transition graph from node index ``start`` to node index ``goal``."""
    pipes = pipe_table(network, robot) if pipes is None else pipes
    table = transition_table(network, robot, pipes) if table is None else table
    m = len(pipes.length)
    s_state, g_state = 2 * m, 2 * m + 1
    passable = pipes.blocked == 0
    pipe_cap = pipes.friction * pipes.internal_turn
    ok = (table.blocked == 0) & passable[table.src // 2] & passable[table.dst // 2]
    t_idx = np.flatnonzero(ok)
    p_out = table.dst[t_idx] // 2
    active = (table.kind[t_idx] == ACTIVE) | (table.kind[t_idx] == COMPLIANT)
    t_cap = table.capstan[t_idx] + pipe_cap[p_out]
    t_cost = (pipes.length[p_out] + weights.steer * active + weights.brace * table.brace[t_idx]
              + weights.tension * t_cap)
    start_arr, end_arr = network._start, network._end
    # start edges: into every passable pipe at the start node, leaving it
    leave_fwd = np.flatnonzero((start_arr == start) & passable)
    leave_rev = np.flatnonzero((end_arr == start) & passable)
    s_dst = np.concatenate((2 * leave_fwd, 2 * leave_rev + 1))
    s_pipe = s_dst // 2
    # goal edges: from every state entering the goal node
    g_src = np.concatenate((2 * np.flatnonzero((end_arr == goal) & passable),
                            2 * np.flatnonzero((start_arr == goal) & passable) + 1))
    src = np.concatenate((table.src[t_idx], np.full(len(s_dst), s_state), g_src))
    dst = np.concatenate((table.dst[t_idx], s_dst, np.full(len(g_src), g_state)))
    cost = np.concatenate((t_cost, pipes.length[s_pipe] + weights.tension * pipe_cap[s_pipe],
                           np.zeros(len(g_src))))
    length = np.concatenate((pipes.length[p_out], pipes.length[s_pipe], np.zeros(len(g_src))))
    capstan = np.concatenate((t_cap, pipe_cap[s_pipe], np.zeros(len(g_src))))
    key = np.concatenate((table.geometry_key[t_idx], np.full(len(s_dst) + len(g_src), -1)))
    trans = np.concatenate((t_idx, np.full(len(s_dst) + len(g_src), -1)))
    order = np.argsort(src, kind="stable")
    src, dst, cost, length, capstan, key, trans = (a[order] for a in (src, dst, cost, length, capstan, key, trans))
    offsets = np.searchsorted(src, np.arange(g_state + 2)).astype(np.int64)
    return RouteGraph(src, dst, cost, length, capstan, key, trans, offsets, s_state, g_state,
                      table, pipes, int(start), int(goal))


# ----------------------------------------------------------------------------- the search
class _Search:
    """Exact searches over a :class:`RouteGraph` with lazy junction-fit checks."""

    def __init__(self, graph: RouteGraph, robot: Robot, fit_time: float | None):
        self.g = graph
        self.robot = robot
        self.fit_time = fit_time
        self.key_status: list[int] = [-1] * len(graph.table.keys)  # -1 unknown, 0 no, 1 yes
        self.key_detail: list[str] = [""] * len(graph.table.keys)
        self.fit_checks = 0
        self.dst = graph.dst.tolist()
        self.cost = graph.cost.tolist()
        self.key = graph.key.tolist()
        self.off = graph.offsets.tolist()

    def edge_ok(self, e: int) -> bool:
        k = self.key[e]
        if k < 0:
            return True
        status = self.key_status[k]
        if status < 0:
            from vineplan.manoeuvre import TIME_BUDGET, junction_fits

            res = junction_fits(self.robot, *self.g.table.keys[k],
                                time_budget=self.fit_time or TIME_BUDGET)
            status = self.key_status[k] = int(res.fits)
            self.key_detail[k] = res.detail
            self.fit_checks += 1
        return status == 1

    def dijkstra(self) -> tuple[list[int] | None, list[float], list[int]]:
        """Cheapest path start -> goal (edge list), ignoring the route-wide limits.

        Junction-fit checks are lazy (as in LazyPRM): an edge that needs one is pushed
        unchecked and checked only when its label is popped, i.e. only if it can lie on
        a cheapest route; a label that fails is dropped and the state stays open.
        """
        n = self.g.n_states
        dist = [math.inf] * n
        via = [-1] * n
        s, goal = self.g.start_state, self.g.goal_state
        dist[s] = 0.0
        heap: list[tuple[float, int, int]] = [(0.0, s, -1)]
        done = [False] * n
        dst, cost, off, key = self.dst, self.cost, self.off, self.key
        while heap:
            d, u, e_in = heapq.heappop(heap)
            if done[u]:
                continue
            if e_in >= 0 and key[e_in] >= 0 and not self.edge_ok(e_in):
                continue
            done[u] = True
            dist[u] = d
            via[u] = e_in
            if u == goal:
                break
            for e in range(off[u], off[u + 1]):
                v = dst[e]
                nd = d + cost[e]
                if nd < dist[v] and not done[v]:
                    if key[e] < 0:
                        dist[v] = nd  # an unchecked label never lowers the bound
                    heapq.heappush(heap, (nd, v, e))
        if not done[goal]:
            return None, [d if ok else math.inf for d, ok in zip(dist, done)], via
        edges = []
        u = goal
        while u != s:
            e = via[u]
            edges.append(e)
            u = int(self.g.src[e])
        return edges[::-1], dist, via

    def _bounds(self, weights: np.ndarray) -> list[float]:
        """Least sum of ``weights`` from each state to the goal (reverse Dijkstra), every
        junction-fit check assumed to pass (an optimistic bound)."""
        g = self.g
        order = np.argsort(g.dst, kind="stable")
        rsrc = g.src[order].tolist()
        rw = weights[order].tolist()
        roff = np.searchsorted(g.dst[order], np.arange(g.n_states + 1)).tolist()
        best = [math.inf] * g.n_states
        best[g.goal_state] = 0.0
        heap = [(0.0, g.goal_state)]
        while heap:
            d, v = heapq.heappop(heap)
            if d > best[v]:
                continue
            for i in range(roff[v], roff[v + 1]):
                u = rsrc[i]
                nd = d + rw[i]
                if nd < best[u]:
                    best[u] = nd
                    heapq.heappush(heap, (nd, u))
        return best

    def constrained(self, max_length: float, max_capstan: float) -> list[int] | None:
        """Exact cheapest path within the route-wide limits: label setting with Pareto
        dominance on (cost, length, capstan) and pruning by exact lower bounds."""
        g = self.g
        lb_len = self._bounds(g.length)
        lb_cap = self._bounds(g.capstan)
        length, capstan = g.length.tolist(), g.capstan.tolist()
        s, goal = g.start_state, g.goal_state
        if lb_len[s] > max_length + tol.length or lb_cap[s] > max_capstan + 1e-12:
            return None
        labels: list[tuple[float, float, float, int, int, int]] = []  # cost, len, cap, state, edge, parent
        front: dict[int, list[tuple[float, float, float]]] = {}
        heap = [(0.0, 0)]
        labels.append((0.0, 0.0, 0.0, s, -1, -1))
        dst, cost, off = self.dst, self.cost, self.off
        while heap:
            c, li = heapq.heappop(heap)
            _, ln, cp, u, _, _ = labels[li]
            pareto = front.setdefault(u, [])
            if any(a <= c and b <= ln and k <= cp for a, b, k in pareto):
                continue
            pareto.append((c, ln, cp))
            if u == goal:
                edges = []
                while labels[li][4] >= 0:
                    edges.append(labels[li][4])
                    li = labels[li][5]
                return edges[::-1]
            for e in range(off[u], off[u + 1]):
                v = dst[e]
                nl, nc = ln + length[e], cp + capstan[e]
                if nl + lb_len[v] > max_length + tol.length or nc + lb_cap[v] > max_capstan + 1e-12:
                    continue
                nk = c + cost[e]
                if any(a <= nk and b <= nl and k <= nc for a, b, k in front.get(v, ())):
                    continue
                if not self.edge_ok(e):
                    continue
                labels.append((nk, nl, nc, v, e, li))
                heapq.heappush(heap, (nk, len(labels) - 1))
        return None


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

    def __init__(self, graph: RouteGraph, search: _Search, network: Any):
        ob, _og = _ompl()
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
        self.pdef = ob.ProblemDefinition(self.si)
        self.start = self.state(graph.start_state)
        self.goal = self.state(graph.goal_state)
        self.pdef.setStartAndGoalStates(self.start, self.goal)
        self.pdef.setOptimizationObjective(self.objective)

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
    pos = network._pos
    start, end = network._start, network._end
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

        def solve(self, ptc):  # ptc: PlannerTerminationCondition or a time (s)
            search, graph = self.problem.search, self.problem.graph
            edges, _, _ = search.dijkstra()
            if edges is not None:
                length = float(graph.length[edges].sum())
                cap = float(graph.capstan[edges].sum())
                if length > self.limits[0] + tol.length or cap > self.limits[1] + 1e-12:
                    self.constrained = True
                    edges = search.constrained(*self.limits)
            self.edges = edges
            if edges is None:
                return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE)
            path = og.PathGeometric(self.getSpaceInformation())
            states = [graph.start_state] + [int(graph.dst[e]) for e in edges]
            for v in states:
                path.append(self.problem.state(v))
            self.getProblemDefinition().addSolutionPath(path)
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)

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
        raise UnknownCostError(cost)
    s_idx = network.nodes.index(start)
    g_idx = network.nodes.index(goal)
    if s_idx == g_idx:
        raise InvalidInputError("goal", goal, "a node other than the start")
    t0 = time.perf_counter()
    graph = build_graph(network, robot, s_idx, g_idx, COSTS[cost])
    search = _Search(graph, robot, fit_time)
    problem = OmplRouteProblem(graph, search, network)
    planner = planner_class()(problem.si, problem, route_limits(robot))
    planner.setProblemDefinition(problem.pdef)
    planner.setup()
    t1 = time.perf_counter()
    status = planner.solve(60.0)
    t2 = time.perf_counter()
    ob, _ = _ompl()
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


def blocked_reasons(network: Any, robot: Robot, graph: RouteGraph, search: _Search,
                    constrained: bool, limit: int = 12) -> list[tuple[str, str]]:
    """(element, reason) for what blocked the routes the search reached."""
    edges, dist, _ = search.dijkstra()
    reached = np.array([d < math.inf for d in dist[: graph.start_state]] + [True, False])
    out: list[tuple[str, str]] = []
    table, pipes = graph.table, graph.pipes
    node_ids = list(network.nodes)
    if edges is not None or constrained:
        length = float(graph.length[edges].sum()) if edges else math.inf
        cap = float(graph.capstan[edges].sum()) if edges else math.inf
        why = route_reasons(robot, length, cap) if edges else []
        out.append(("route", "; ".join(why) if why else "every route breaks the tail-length or "
                    "growth-pressure limit"))
    # pipes that could not be entered from reached nodes
    seen: set[str] = set()
    start_node = network._start
    end_node = network._end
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
        why = _reason_with(robot, table, pipes, t, code, detail)
        if why:
            out.append((node_ids[int(table.node[t])], why))
        if len(out) >= limit:
            break
    if not out:
        out.append(("network", "the goal is not connected to the start"))
    return out


def _reason_with(robot: Robot, table: TransitionTable, pipes: PipeTable, t: int, code: int,
                 detail: str) -> str | None:
    if code == R_GEOMETRY:
        from dataclasses import replace

        forced = replace(table, blocked=np.where(np.arange(len(table)) == t, R_GEOMETRY, table.blocked))
        return transition_reason(robot, forced, pipes, t, detail)
    return transition_reason(robot, table, pipes, t)


def _branch_plan(network: Any, robot: Robot, graph: RouteGraph, search: _Search, edges: list[int],
                 states: list[int], start: str, goal: str, cost_name: str, solve_time: float,
                 check_ik: bool) -> BranchPlan:
    table, pipes = graph.table, graph.pipes
    node_ids = list(network.nodes)
    route_states = states[1:-1]
    pipe_ids = tuple(pipes.ids[s // 2] for s in route_states)
    nodes = [start]
    for s in route_states:
        i = s // 2
        nodes.append(node_ids[int(network._end[i] if s % 2 == 0 else network._start[i])])
    decisions = []
    distance = 0.0
    capstan = 0.0
    total_turn = 0.0
    for e in edges:
        t = int(graph.transition[e])
        if t >= 0:
            total_turn += float(table.turn[t])
        capstan += float(graph.capstan[e])
        if t >= 0 and table.kind[t] in (ACTIVE, COMPLIANT):
            _, pressure = route_tension(robot, capstan)
            p_in, p_out = pipes.ids[table.src[t] // 2], pipes.ids[table.dst[t] // 2]
            decisions.append(Decision(
                node_ids[int(table.node[t])], p_in, p_out, round(distance, 9), float(table.turn[t]),
                tuple(round(float(v), 9) for v in table.direction[t]), bool(table.brace[t]),
                round(pressure, 6), KIND_NAMES[int(table.kind[t])], float(table.theta[t]),
                float(table.beta[t]), ""))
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
    """Ask the IK solver about each decision's target (only the final plan's few)."""
    try:
        from vineplan.ik import solve_ik
    except ImportError:
        return decisions
    from dataclasses import replace

    from vineplan.kinematics import world_to_device
    from vineplan.statics import STANDARD_GRAVITY

    out = []
    for d in decisions:
        heading = network.heading_entering(d.from_pipe, d.junction)
        gravity = world_to_device(heading, np.array([0.0, 0.0, -STANDARD_GRAVITY]))
        try:
            sol = solve_ik(robot, np.array(d.tip_direction), gravity=gravity)
            status = f"{'reachable' if sol.reachable else 'unreachable'} ({sol.status})"
        except Exception as exc:  # noqa: BLE001 - report, do not fail the plan
            status = f"ik failed: {exc}"
        out.append(replace(d, ik_status=status))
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
    search = _Search(graph, robot, None)
    problem = OmplRouteProblem(graph, search, network)
    results: dict[str, dict[str, Any]] = {}
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        for name in ("TransitionGraphPlanner", *planners):
            problem.pdef.clearSolutionPaths()
            if name == "TransitionGraphPlanner":
                planner = planner_class()(problem.si, problem, route_limits(robot))
            else:
                planner = getattr(og, name)(problem.si)
                if hasattr(planner, "setRange"):
                    # a step is one transition to any state: no index-space steering
                    planner.setRange(float(graph.n_states))
            planner.setProblemDefinition(problem.pdef)
            planner.setup()
            t0 = time.perf_counter()
            status = planner.solve(time_limit)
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


__all__ = [
    "COSTS",
    "CostWeights",
    "OmplRouteProblem",
    "RouteGraph",
    "UnknownCostError",
    "blocked_reasons",
    "build_graph",
    "compare_with_ompl",
    "plan_route",
    "planner_class",
]
