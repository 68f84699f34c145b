"""The centreline of a route through a pipe network, parametrised by arc length.

A route is a sequence of pipe ids, each sharing a node with the next; the robot enters
the first pipe at ``start`` (a node id: by default the network's entry node, or the end
of the first pipe not shared with the second). :class:`RoutePath` is the polyline of the
route's centrelines end to end with the cumulative arc length of its points: the synthetic
sensor streams move a tip along it, the evaluation measures the paper's tracking error
against it, and the mapping compares reconstructed extents with it.

>>> from vineplan.network import load_network
>>> path = route_path(load_network("lab3d"))
>>> path.pipes, round(path.length, 6)
(('P1', 'P2', 'P3', 'P4', 'P5', 'P6'), 1.2)
>>> path.position_at(0.3).round(4).tolist()
[0.2707, 0.0707, 0.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.network.model import NODE_KINDS, PipeNetwork
from vineplan.tolerances import tol


@dataclass(frozen=True)
class RoutePath:
    """A route's centreline.

    ``points`` (n, 3) m, world frame; ``arc`` (n,) m, cumulative arc length from the
    start (``arc[0] == 0``); ``segment_pipe`` (n - 1,) index into ``pipes`` of the pipe
    each segment belongs to; ``pipes`` the route's pipe ids; ``nodes`` the route's node
    ids, ``len(pipes) + 1`` of them, from the start node.
    """

    points: np.ndarray
    arc: np.ndarray
    segment_pipe: np.ndarray
    pipes: tuple[str, ...]
    nodes: tuple[str, ...]

    @property
    def length(self) -> float:
        """Total arc length, m (the drawn centreline's)."""
        return float(self.arc[-1])

    def _segment(self, s: np.ndarray) -> np.ndarray:
        """Index of the segment holding arc ``s``; a point at a node belongs to the segment
        that arrives there (so the heading turns just after a node)."""
        i = np.searchsorted(self.arc, s, side="left") - 1
        return np.clip(i, 0, len(self.arc) - 2)

    def position_at(self, s: float | np.ndarray) -> np.ndarray:
        """(3,) or (k, 3) m: the point at arc ``s`` (m, clipped to [0, length])."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = self._segment(s)
        a, b = self.points[i], self.points[i + 1]
        span = self.arc[i + 1] - self.arc[i]
        f = (s - self.arc[i]) / span
        return a + (b - a) * f[..., None]

    def heading_at(self, s: float | np.ndarray) -> np.ndarray:
        """(3,) or (k, 3) unit: the direction of travel of the segment holding arc ``s``."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = self._segment(s)
        d = self.points[i + 1] - self.points[i]
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def pipe_at(self, s: float | np.ndarray) -> np.ndarray:
        """Index into :attr:`pipes` of the pipe holding arc ``s`` (same shape as ``s``)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return self.segment_pipe[self._segment(s)]


def route_start(network: PipeNetwork, route: Sequence[str]) -> str:
    """The node where a route begins: of the first pipe's ends, the one not shared with
    the second pipe; for a single pipe, its entry-kind end if any, else its start."""
    first = network.pipes[route[0]]
    if len(route) > 1:
        second = network.pipes[route[1]]
        shared = {second.start, second.end}
        for node in (first.start, first.end):
            if node not in shared:
                return node
        return first.start  # two pipes sharing both ends: start at the first's start
    entry = NODE_KINDS.index("entry")
    for node in (first.start, first.end):
        if network.arrays.node_kind[network.node_index(node)] == entry:
            return node
    return first.start


def default_route(network: PipeNetwork, start: str | None = None) -> tuple[str, ...]:
    """The route of a network that is one chain of pipes (lab3d, burrow): from ``start``
    (default the entry node, else an end point) along the chain to its other end.

    A junction (a node of degree >= 3) makes the route ambiguous: InvalidInputError
    asking for an explicit route.
    """
    arr = network.arrays
    if start is None:
        kinds = np.flatnonzero(arr.node_kind == NODE_KINDS.index("entry"))
        ends = np.flatnonzero(arr.degree == 1)
        pick = kinds if len(kinds) else ends
        if not len(pick):
            raise InvalidInputError("network", network.name, "an entry node or an end point "
                                    "to start the route from (or pass route=)")
        start = arr.node_ids[int(pick[0])]
    route: list[str] = []
    node, previous = start, None
    while True:
        pipes = [p for p in network.pipes_at(node) if p != previous]
        if not pipes:
            break
        if len(pipes) > 1:
            raise InvalidInputError("route", None, f"an explicit route: node {node!r} of "
                                    f"{network.name!r} is a junction ({', '.join(pipes)})")
        previous = pipes[0]
        if previous in route:
            break  # a closed loop: once round
        route.append(previous)
        node = network.other_end(previous, node)
    if not route:
        raise InvalidInputError("network", network.name, f"a pipe at node {start!r}")
    return tuple(route)


def route_path(network: PipeNetwork, route: Sequence[str] | None = None,
               start: str | None = None) -> RoutePath:
    """The :class:`RoutePath` of ``route`` (pipe ids; default :func:`default_route`)
    entered at ``start`` (default :func:`route_start`). Pipes that do not connect raise
    InvalidInputError naming them."""
    route = tuple(route) if route is not None else default_route(network, start)
    if not route:
        raise InvalidInputError("route", route, "at least one pipe id")
    node = start if start is not None else route_start(network, route)
    network.node_index(node)
    nodes = [node]
    chunks: list[np.ndarray] = []
    owner: list[np.ndarray] = []
    for k, pid in enumerate(route):
        pipe = network.pipes[pid]
        if node == pipe.start:
            line = network.centreline(pid)
        elif node == pipe.end:
            line = network.centreline(pid)[::-1]
        else:
            raise InvalidInputError("route", list(route), f"connected pipes: {pid!r} does "
                                    f"not touch node {node!r}")
        node = network.other_end(pid, node)
        nodes.append(node)
        # drop zero-length segments (fittings drawn as points)
        keep = np.concatenate(([True], np.linalg.norm(np.diff(line, axis=0), axis=1) > tol.length))
        line = line[keep]
        if len(line) < 2:
            continue
        chunks.append(line if not chunks else line[1:])
        owner.append(np.full(len(line) - 1, k, dtype=np.intp))
    if not chunks:
        raise InvalidInputError("route", list(route), "pipes with a drawn extent")
    points = np.vstack(chunks)
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    return RoutePath(points, arc, np.concatenate(owner), route, tuple(nodes))


def closest_distances(points: np.ndarray, polyline: np.ndarray, *, chunk: int = 4096) -> np.ndarray:
    """(k,) m: distance of each of ``points`` (k, 3) m to the closest point of the
    polyline ``polyline`` (n, 3) m (its segments, not only its vertices)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    a = np.asarray(polyline, dtype=float)[:-1]
    d = np.diff(np.asarray(polyline, dtype=float), axis=0)
    dd = np.maximum(np.einsum("ij,ij->i", d, d), tol.length ** 2)
    out = np.empty(len(points))
    for lo in range(0, len(points), chunk):
        p = points[lo:lo + chunk, None, :]
        f = np.clip(np.einsum("kij,ij->ki", p - a, d) / dd, 0.0, 1.0)
        gap = p - (a + f[..., None] * d)
        out[lo:lo + chunk] = np.sqrt(np.einsum("kij,kij->ki", gap, gap).min(axis=1))
    return out


def frame_from_heading(heading: np.ndarray) -> np.ndarray:
    """(3, 3) rotation {imu} -> world of a tip with roll zero heading along ``heading``
    ((3,) unit, world): columns x right (horizontal), y = heading, z = x cross y (up-ish).
    For a vertical heading, x is world -y going up (+y going down), as for a tip heading
    +x that pitched straight up (down)."""
    y = np.asarray(heading, dtype=float)
    y = y / np.linalg.norm(y)
    x = np.cross(y, (0.0, 0.0, 1.0))
    n = np.linalg.norm(x)
    if n < 1e-9:  # vertical: right is world -y (as for a tip heading +x pitched up)
        x = np.array([0.0, -1.0, 0.0]) if y[2] > 0 else np.array([0.0, 1.0, 0.0])
    else:
        x = x / n
    return np.column_stack((x, y, np.cross(x, y)))


__all__ = [
    "RoutePath",
    "closest_distances",
    "default_route",
    "frame_from_heading",
    "route_path",
    "route_start",
]
