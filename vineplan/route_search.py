"""The transition graph of a route problem and exact searches over it.

The graph's states are directed pipes (``2i``: pipe ``i`` start -> end, ``2i + 1``: the
reverse) plus a virtual start and goal; its edges are the feasible transitions of
:mod:`vineplan.feasibility` as flat CSR arrays (no per-edge objects), each with its cost,
length and capstan exponent. :class:`RouteSearch` runs Dijkstra with lazy junction-fit
checks and, where the route-wide limits bind, an exact resource-constrained label-setting
search. :mod:`vineplan.planner` runs them through OMPL's Planner interface.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vineplan.feasibility import (
    ACTIVE,
    COMPLIANT,
    PipeTable,
    TransitionTable,
    network_ends,
    pipe_table,
    transition_table,
    within_limits,
)
from vineplan.robot import Robot


@dataclass(frozen=True)
class CostWeights:
    """Penalties of the ``default`` cost, in metres of pipe: per active steer, per brace,
    and per unit of capstan exponent sum(mu phi) (a factor e of tail tension)."""

    steer: float = 0.5
    brace: float = 1.0
    tension: float = 1.0


COSTS = {"default": CostWeights(), "length": CostWeights(0.0, 0.0, 0.0)}


# ----------------------------------------------------------------------------- the graph
@dataclass(frozen=True)
class RouteGraph:
    """The transition graph as flat arrays (CSR by source state).

    Edge ``e`` goes ``src[e] -> dst[e]`` with ``cost``, ``length`` (m) and ``capstan``
    (sum mu phi added); ``key`` is the junction-fit key (-1: none), ``transition`` the
    row in ``table`` (-1: a start or goal edge). ``offsets`` (S + 1,) index the edges of
    each source state. ``start_state`` / ``goal_state`` are the virtual states,
    ``start_node`` / ``goal_node`` their node indices; ``exit_node`` (S,) the node each
    state leads to (-1 for the virtual states); ``tight`` (N,) bool, the nodes a route may
    pass only once (:func:`tight_nodes`).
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
    exit_node: np.ndarray
    tight: np.ndarray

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
    _, start_arr, end_arr = network_ends(network)
    # start edges: into every passable pipe at the start node, leaving it
    leave_fwd = np.flatnonzero((start_arr == start) & passable)
    leave_rev = np.flatnonzero((end_arr == start) & passable)
    s_dst = np.concatenate((2 * leave_fwd, 2 * leave_rev + 1))
    s_pipe = s_dst // 2
    # goal edges: from every state entering the goal node
    g_src = np.concatenate((2 * np.flatnonzero((end_arr == goal) & passable),
                            2 * np.flatnonzero((start_arr == goal) & passable) + 1))
    # CSR by source state: the table's rows are sorted by src already; each goal edge goes
    # after the transitions out of its source state, the start edges (source 2M) last
    g_src = np.sort(g_src, kind="stable")
    t_src = table.src[t_idx]
    at = np.searchsorted(t_src, g_src, side="right")
    n_s = len(s_dst)

    def column(transitions: np.ndarray, goal_edges: Any, start_edges: Any) -> np.ndarray:
        return np.concatenate((np.insert(transitions, at, goal_edges), np.broadcast_to(start_edges, n_s)))

    src = column(t_src, g_src, s_state)
    dst = column(table.dst[t_idx], g_state, s_dst)
    cost = column(t_cost, 0.0, pipes.length[s_pipe] + weights.tension * pipe_cap[s_pipe])
    length = column(pipes.length[p_out], 0.0, pipes.length[s_pipe])
    capstan = column(t_cap, 0.0, pipe_cap[s_pipe])
    key = column(table.geometry_key[t_idx], -1, -1)
    trans = column(t_idx, -1, -1)
    # node each state leads to (-1 for the virtual start and goal)
    exit_node = np.concatenate((np.column_stack((end_arr, start_arr)).ravel(), [-1, -1]))
    offsets = np.searchsorted(src, np.arange(g_state + 2)).astype(np.int64)
    return RouteGraph(src, dst, cost, length, capstan, key, trans, offsets, s_state, g_state,
                      table, pipes, int(start), int(goal), exit_node,
                      tight_nodes(network, robot, pipes))


def tight_nodes(network: Any, robot: Robot, pipes: PipeTable) -> np.ndarray:
    """(N,) bool: nodes where the device cannot pass beside the body already grown
    through them, i.e. some pipe there is narrower than ``body_diameter +
    outer_diameter``. A route passes such a node at most once."""
    n = len(network.nodes)
    narrowest = np.full(n, np.inf)
    _, start, end = network_ends(network)
    np.minimum.at(narrowest, start, pipes.diameter)
    np.minimum.at(narrowest, end, pipes.diameter)
    return narrowest < robot.body_diameter + robot.outer_diameter


# ----------------------------------------------------------------------------- the search
class SearchStopped(Exception):
    """The search's termination condition fired (OMPL's ptc); not a user-facing error."""


class RouteSearch:
    """Exact searches over a :class:`RouteGraph` with lazy junction-fit checks."""

    #: most partial-path labels the constrained search may create before giving up
    label_budget = 2_000_000
    #: polled every 4096 steps; returning True stops the search with SearchStopped
    should_stop: Any = None

    def __init__(self, graph: RouteGraph, robot: Robot, fit_budget: int | None = None):
        self.g = graph
        self.robot = robot
        self.fit_budget = fit_budget
        self.key_status: list[int] = [-1] * len(graph.table.keys)  # -1 unknown, 0 no, 1 yes
        self.key_detail: list[str] = [""] * len(graph.table.keys)
        self.fit_checks = 0

    # the graph's arrays as Python lists, for the Python searches (made on first use: the
    # compiled search on a graph without junction-fit checks never needs them)
    @functools.cached_property
    def dst(self) -> list[int]:
        return self.g.dst.tolist()

    @functools.cached_property
    def cost(self) -> list[float]:
        return self.g.cost.tolist()

    @functools.cached_property
    def key(self) -> list[int]:
        return self.g.key.tolist()

    @functools.cached_property
    def off(self) -> list[int]:
        return self.g.offsets.tolist()

    def _poll(self) -> None:
        if self.should_stop is not None and self.should_stop():
            raise SearchStopped

    def edge_ok(self, e: int) -> bool:
        """Whether edge ``e`` passes its junction-fit check (checked once per key)."""
        k = self.key[e]
        return True if k < 0 else self.edge_ok_key(k)

    def edge_ok_key(self, k: int) -> bool:
        """Whether junction-fit key ``k`` fits (checked once, then remembered)."""
        status = self.key_status[k]
        if status < 0:
            from vineplan.manoeuvre import STATE_BUDGET, junction_fits

            res = junction_fits(self.robot, *self.g.table.keys[k],
                                budget=self.fit_budget or STATE_BUDGET)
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
        if not len(self.g.table.keys):
            return self._dijkstra_scipy()
        n = self.g.n_states
        dist = [math.inf] * n
        via = [-1] * n
        s, goal = self.g.start_state, self.g.goal_state
        dist[s] = 0.0
        heap: list[tuple[float, int, int]] = [(0.0, s, -1)]
        done = [False] * n
        dst, cost, off, key = self.dst, self.cost, self.off, self.key
        steps = 0
        while heap:
            d, u, e_in = heapq.heappop(heap)
            steps += 1
            if not steps & 4095:
                self._poll()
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

    def _dijkstra_scipy(self) -> tuple[list[int] | None, list[float], list[int]]:
        """:meth:`dijkstra` where no edge waits for a junction-fit check: scipy's compiled
        Dijkstra on the same CSR graph (the same optimum; ties may pick another route of
        equal cost, always the same one)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra

        self._poll()  # the termination condition is honoured before the compiled search
        g = self.g
        n = g.n_states
        # one edge per (src, dst) pair (one transition per ordered pipe pair); zero-cost
        # edges must stay edges in the sparse matrix
        w = csr_matrix((g.cost + 1e-300, g.dst, g.offsets), shape=(n, n))
        dist, pred = dijkstra(w, indices=g.start_state, return_predecessors=True)
        dist_list = dist.tolist()
        if not math.isfinite(dist[g.goal_state]):
            return None, dist_list, [-1] * n
        states = [g.goal_state]
        while states[-1] != g.start_state:
            states.append(int(pred[states[-1]]))
        states.reverse()
        edges = []
        off = g.offsets
        for a, b in itertools.pairwise(states):
            row = np.arange(off[a], off[a + 1])
            edges.append(int(row[g.dst[row] == b][0]))
        return edges, dist_list, [-1] * n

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

    def simple(self, edges: list[int]) -> bool:
        """Whether a path (edge list) passes no tight node twice (:func:`tight_nodes`)."""
        tight = self.g.tight
        seen = {self.g.start_node}
        for e in edges:
            node = int(self.g.exit_node[self.g.dst[e]])
            if node < 0 or not tight[node]:
                continue
            if node in seen:
                return False
            seen.add(node)
        return True

    def constrained(self, max_length: float, max_capstan: float) -> list[int] | None:
        """Exact cheapest path within the route-wide limits passing no tight node twice.

        A* over partial paths, the heuristic being the exact cost-to-go of the
        unconstrained problem (reverse Dijkstra, every junction fit assumed to pass:
        admissible), pruned by exact lower bounds on the remaining length and capstan
        exponent; a label at a state is dominated by one with no more cost, length,
        capstan and a subset of its visited nodes. Worst case exponential (the
        elementary-path constraint); ``label_budget`` bounds it, then SolverError.
        """
        from vineplan.errors import SolverError

        g = self.g
        h = self._bounds(g.cost)
        lb_len = self._bounds(g.length)
        lb_cap = self._bounds(g.capstan)
        length, capstan = g.length.tolist(), g.capstan.tolist()
        # only tight nodes enter the visited sets; the others may be passed again
        exit_node = np.where(np.r_[g.tight, False][g.exit_node], g.exit_node, -1).tolist()
        s, goal = g.start_state, g.goal_state
        limits = (max_length, max_capstan)
        if h[s] == math.inf or not within_limits(limits, lb_len[s], lb_cap[s]):
            return None
        # label: cost, length, capstan, state, edge in, parent label, visited nodes
        labels: list[tuple[float, float, float, int, int, int, frozenset]] = [
            (0.0, 0.0, 0.0, s, -1, -1, frozenset((g.start_node,)))]
        front: dict[int, list[int]] = {}
        heap = [(h[s], 0)]
        dst, cost, off = self.dst, self.cost, self.off
        steps = 0
        while heap:
            _, li = heapq.heappop(heap)
            steps += 1
            if not steps & 4095:
                self._poll()
            c, ln, cp, u, _, _, seen = labels[li]
            if u == goal:
                edges = []
                while labels[li][4] >= 0:
                    edges.append(labels[li][4])
                    li = labels[li][5]
                return edges[::-1]
            kept = front.setdefault(u, [])
            if any(labels[k][0] <= c and labels[k][1] <= ln and labels[k][2] <= cp
                   and labels[k][6] <= seen for k in kept):
                continue
            kept.append(li)
            for e in range(off[u], off[u + 1]):
                v = dst[e]
                node = exit_node[v]
                if (node >= 0 and node in seen) or h[v] == math.inf:
                    continue
                nl, nc = ln + length[e], cp + capstan[e]
                if not within_limits(limits, nl + lb_len[v], nc + lb_cap[v]):
                    continue
                if not self.edge_ok(e):
                    continue
                nk = c + cost[e]
                labels.append((nk, nl, nc, v, e, li, seen | {node} if node >= 0 else seen))
                heapq.heappush(heap, (nk + h[v], len(labels) - 1))
            if len(labels) > self.label_budget:
                raise SolverError(f"route search exceeded {self.label_budget} labels looking for a "
                                  "node-simple route within the tail and pressure limits")
        return None


__all__ = ["COSTS", "CostWeights", "RouteGraph", "RouteSearch", "SearchStopped", "build_graph",
           "tight_nodes"]
