"""Helpers for the planner tests: small networks built in code and the exact reference
search (networkx), which shares no search code with the planner."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import networkx as nx
import numpy as np

from vineplan.bends import split_at_vertices
from vineplan.feasibility import route_limits, within_limits
from vineplan.manoeuvre import junction_fits
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.robot import Robot
from vineplan.route_search import COSTS, build_graph

EPANET = ("Net1", "Net2", "Net3", "ky4", "ky10", "Net6")
BUNDLED = ("lab3d", "maze2d", "antigravity", "burrow")


#: wntr's networks holding pipes shorter than their ends' elevation difference (data
#: errors): loaded with check_lengths=False
UNCHECKED_LENGTHS = ("ky10", "Net6")


def load_epanet_network(name: str):
    """One of wntr's networks, as the planner tests and the benchmark load it."""
    from vineplan.network.io import load_network

    return load_network(epanet_path(name), check_lengths=name not in UNCHECKED_LENGTHS)


def epanet_path(name: str) -> Path:
    """A network shipped inside the installed wntr package (never downloaded)."""
    import wntr

    return Path(wntr.__file__).parent / "library" / "networks" / f"{name}.inp"


def star(branches: dict[str, tuple[tuple[float, float, float], float]], *,
         feed_diameter: float = 0.053, feed: tuple[float, float, float] = (-1.0, 0.0, 0.0),
         length: float = 0.3, bend_radius: float | None = None) -> PipeNetwork:
    """A junction J at the origin fed by pipe F from node IN (``feed`` direction reversed),
    with one branch pipe per entry ``name: (direction, diameter)`` to node ``name``;
    ``bend_radius`` (m) J's, None for the default (a tee of 3+ pipes: sharp)."""
    feed_dir = np.asarray(feed, float) / np.linalg.norm(feed)
    nodes = [Node("IN", (length * feed_dir).tolist(), "entry"),
             Node("J", [0.0, 0.0, 0.0], bend_radius=bend_radius)]
    pipes = [Pipe("F", "IN", "J", (), feed_diameter)]
    for name, (direction, diameter) in branches.items():
        d = np.asarray(direction, float) / np.linalg.norm(direction)
        nodes.append(Node(name, (length * d).tolist()))
        pipes.append(Pipe(f"P{name}", "J", name, (), diameter))
    return PipeNetwork("star", nodes, pipes)


def turn_direction(deg: float, plane: str = "left") -> tuple[float, float, float]:
    """Direction of a branch turning ``deg`` from +x: to the left (+y), up (+z) or down (-z)."""
    a = math.radians(deg)
    axis = {"left": (0.0, 1.0, 0.0), "right": (0.0, -1.0, 0.0), "up": (0.0, 0.0, 1.0),
            "down": (0.0, 0.0, -1.0)}[plane]
    return tuple(math.cos(a) * np.array([1.0, 0.0, 0.0]) + math.sin(a) * np.array(axis))


def reference_optimum(network: PipeNetwork, robot: Robot, start: str, goal: str,
                      cost: str = "default", max_paths: int = 20000) -> float | None:
    """Exact optimum by networkx on the same transition graph. None: no route.

    Dijkstra first, with the junction-fit check as a weight function that hides an edge
    (evaluated lazily, the same cached check as the planner's); if that cheapest path
    breaks the tail or pressure limit or passes a tight node twice, Yen's simple paths in
    cost order until one keeps both limits and passes every tight node at most once.
    """
    # the same transition graph: bends inside pipes are vertex nodes (vineplan.bends)
    network = split_at_vertices(network).network
    g = build_graph(network, robot, network.nodes.index(start), network.nodes.index(goal),
                    COSTS[cost])
    keys = g.table.keys
    graph = nx.DiGraph()
    for e, (u, v) in enumerate(zip(g.src.tolist(), g.dst.tolist())):
        graph.add_edge(u, v, cost=float(g.cost[e]), length=float(g.length[e]),
                       capstan=float(g.capstan[e]), key=int(g.key[e]))

    def fits(data: dict) -> bool:
        return data["key"] < 0 or junction_fits(robot, *keys[data["key"]]).fits

    def weight(u: int, v: int, data: dict) -> float | None:
        return data["cost"] if fits(data) else None

    if g.start_state not in graph or g.goal_state not in graph:
        return None
    try:
        path = nx.dijkstra_path(graph, g.start_state, g.goal_state, weight=weight)
    except nx.NetworkXNoPath:
        return None
    limits = route_limits(robot)

    def total(path: list[int], what: str) -> float:
        return sum(graph.edges[u, v][what] for u, v in itertools.pairwise(path))

    def within(path: list[int]) -> bool:
        nodes = [n for n in [g.start_node] + [int(g.exit_node[v]) for v in path[1:-1]]
                 if g.tight[n]]
        return within_limits(limits, total(path, "length"), total(path, "capstan")) and \
            len(set(nodes)) == len(nodes)

    if within(path):
        return total(path, "cost")
    # exact lower bounds: if even the shortest (or least-bending) route breaks a limit,
    # no route keeps it and no simple path needs enumerating
    for what in ("length", "capstan"):
        least = nx.dijkstra_path(graph, g.start_state, g.goal_state,
                                 weight=lambda u, v, d, w=what: d[w] if fits(d) else None)
        if not within_limits(limits, *((total(least, what), 0.0) if what == "length"
                                       else (0.0, total(least, what)))):
            return None
    usable = graph.edge_subgraph([(u, v) for u, v, d in graph.edges(data=True) if fits(d)])
    for n, path in enumerate(nx.shortest_simple_paths(usable, g.start_state, g.goal_state, "cost")):
        if within(path):
            return total(path, "cost")
        if n >= max_paths:
            raise AssertionError("reference search: too many simple paths")
    return None


def reachable_goals(network: PipeNetwork, robot: Robot, start: str, count: int = 3) -> list[str]:
    """Up to ``count`` goal nodes reachable from ``start`` in the transition graph, the
    farthest by reference cost first (networkx), for choosing test cases."""
    original = list(network.nodes)
    network = split_at_vertices(network).network
    s = network.nodes.index(start)
    other = next(i for i in range(len(network.nodes)) if i != s)
    g = build_graph(network, robot, s, other, COSTS["default"])
    graph = nx.DiGraph()
    graph.add_weighted_edges_from(zip(g.src.tolist(), g.dst.tolist(), g.cost.tolist()))
    if g.start_state not in graph:
        return []
    dist = nx.single_source_dijkstra_path_length(graph, g.start_state)
    ids = list(network.nodes)
    best: dict[str, float] = {}
    for state, d in dist.items():
        if state >= g.start_state:
            continue
        node = int(g.exit_node[state])
        if node != s and node < len(original):
            best[ids[node]] = max(best.get(ids[node], 0.0), d)
    return [n for n, _ in sorted(best.items(), key=lambda kv: -kv[1])[:count]]
