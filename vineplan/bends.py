"""Bends inside pipes are junctions too: a network with every interior vertex as a node.

A pipe drawn with interior vertices bends at each of them. So that every change of
heading on a route goes through the same rules (passive pass, compliant, active steer,
junction fit, brace: :mod:`vineplan.feasibility`), the planner searches the *split*
network: pipe ``P`` with vertices ``v1 .. vk`` becomes the segments ``P#0 .. P#k``
between its start node, the vertex nodes ``P@1 .. P@k`` and its end node. A segment keeps
the pipe's diameter, friction and kind, and takes the share of the pipe's real length
that its drawn length has of the drawn polyline; a vertex node carries the vertex's
``bend_radius`` (none given: the default of a node joining two pipes, which is the
vertex default too, :mod:`vineplan.network.bend_radius`). Pipes without vertices, and pumps and
valves (blocked anyway), are kept as they are, so a network without interior vertices is
searched unchanged.

:class:`SplitNetwork` maps back: :meth:`~SplitNetwork.pipe_of` gives the pipe a segment
belongs to, :meth:`~SplitNetwork.vertex_of` the ``(pipe, k)`` of a vertex node.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vineplan.tolerances import tol

#: separators of the generated ids: segment ``P#k``, vertex node ``P@k``
SEGMENT_SEPARATOR = "#"
VERTEX_SEPARATOR = "@"


@dataclass(frozen=True)
class SplitNetwork:
    """The split network and the maps back to the original's ids."""

    network: Any
    original: Any
    segment_pipe: dict[str, str]
    vertex_node: dict[str, tuple[str, int]]

    @property
    def split(self) -> bool:
        """Whether any pipe was split (else ``network is original``)."""
        return self.network is not self.original

    def pipe_of(self, segment: str) -> str:
        """The original pipe id of a segment (or of a pipe kept whole)."""
        return self.segment_pipe.get(segment, segment)

    def vertex_of(self, node: str) -> tuple[str, int] | None:
        """``(pipe id, k)`` (1-based) if ``node`` is a vertex node, else None."""
        return self.vertex_node.get(node)

    def label(self, node: str) -> str:
        """How messages name a node: ``node J4`` or ``vertex 2 of pipe P3``."""
        where = self.vertex_of(node)
        return f"node {node}" if where is None else f"vertex {where[1]} of pipe {where[0]}"


def split_at_vertices(network: Any) -> SplitNetwork:
    """The network with every interior vertex of a pipe (kind ``pipe``) as a node."""
    from vineplan.network import PipeNetwork
    from vineplan.network.model import NODE_KINDS, PIPE_KINDS

    a = network.arrays
    counts = np.diff(a.vertex_offsets)                         # interior vertices per pipe
    kinds = a.pipe_kind
    split = np.flatnonzero((counts > 0) & (kinds == 0))
    if not len(split):
        return SplitNetwork(network, network, {}, {})
    points, off = a.centrelines()
    node_ids = list(a.node_ids)
    pipe_ids = list(a.pipe_ids)
    taken = set(node_ids) | set(pipe_ids)
    positions = [a.positions]
    radii = [a.node_bend_radius]
    node_kinds = [NODE_KINDS[int(k)] for k in a.node_kind]
    new_nodes: list[str] = []
    seg_ids, seg_start, seg_end, seg_d, seg_len, seg_f, seg_kind, seg_vert = [], [], [], [], [], [], [], []
    seg_vr: list = []
    segment_pipe: dict[str, str] = {}
    vertex_node: dict[str, tuple[str, int]] = {}
    split_set = set(split.tolist())
    start_ids = [node_ids[i] for i in a.start]
    end_ids = [node_ids[i] for i in a.end]
    kind_names = PIPE_KINDS
    for i, pid in enumerate(pipe_ids):
        keep = _distinct(points[off[i]:off[i + 1]]) if i in split_set else None
        line = None if keep is None else points[off[i]:off[i + 1]][keep]
        if line is None or len(line) == 2:        # kept whole (or only repeated points inside)
            split_set.discard(i)
            seg_ids.append(pid)
            seg_start.append(start_ids[i])
            seg_end.append(end_ids[i])
            seg_d.append(a.diameter[i])
            seg_len.append(a.length[i])
            seg_f.append(a.friction[i])
            seg_kind.append(kind_names[int(kinds[i])])
            inner = points[off[i] + 1:off[i + 1] - 1]
            seg_vert.append(inner if len(inner) else None)   # None: straight, the cheap path
            seg_vr.append(a.pipe_bend_radii(i) if len(inner) else None)
            continue
        drawn = np.linalg.norm(np.diff(line, axis=0), axis=1)
        total = float(drawn.sum())
        share = drawn / total if total > tol.length else np.full(len(drawn), 1.0 / len(drawn))
        ends = [start_ids[i]]
        for k in range(1, len(line) - 1):
            vid = _fresh(f"{pid}{VERTEX_SEPARATOR}{k}", taken)
            ends.append(vid)
            new_nodes.append(vid)
            vertex_node[vid] = (pid, k)
        ends.append(end_ids[i])
        positions.append(line[1:-1])
        radii.append(a.pipe_bend_radii(i)[keep[1:-1] - 1])
        for k in range(len(line) - 1):
            sid = _fresh(f"{pid}{SEGMENT_SEPARATOR}{k}", taken)
            segment_pipe[sid] = pid
            seg_ids.append(sid)
            seg_start.append(ends[k])
            seg_end.append(ends[k + 1])
            seg_d.append(a.diameter[i])
            seg_len.append(a.length[i] * share[k])
            seg_f.append(a.friction[i])
            seg_kind.append("pipe")
            seg_vert.append(None)
            seg_vr.append(None)
    out = PipeNetwork.from_arrays(
        network.name, node_ids + new_nodes, np.vstack(positions), seg_ids, seg_start, seg_end,
        np.array(seg_d), length=np.array(seg_len), friction=np.array(seg_f), vertices=seg_vert,
        node_kinds=node_kinds + ["junction"] * len(new_nodes), pipe_kinds=seg_kind,
        description=network.description, node_bend_radius=np.concatenate(radii),
        vertex_bend_radius=seg_vr)
    out.xy_scale = network.xy_scale
    return SplitNetwork(out, network, segment_pipe, vertex_node)


def _distinct(line: np.ndarray) -> np.ndarray:
    """Indices of the polyline's points without interior points repeating their
    predecessor or the end."""
    # the common case, vectorised: every interior point clearly (twice the tolerance) apart
    # from its predecessor and from the end, so the loop below would keep them all
    clear = 2.0 * tol.length
    if (np.linalg.norm(np.diff(line[:-1], axis=0), axis=1) > clear).all() and \
            (np.linalg.norm(line[1:-1] - line[-1], axis=1) > clear).all():
        return np.arange(len(line), dtype=np.intp)
    keep = [0]
    for k in range(1, len(line) - 1):
        if np.linalg.norm(line[k] - line[keep[-1]]) > tol.length and \
                np.linalg.norm(line[k] - line[-1]) > tol.length:
            keep.append(k)
    keep.append(len(line) - 1)
    return np.array(keep, dtype=np.intp)


def _fresh(name: str, taken: set[str]) -> str:
    """``name``, or ``name'``, ``name''``... if the network already uses it."""
    while name in taken:
        name += "'"
    taken.add(name)
    return name


__all__ = ["SEGMENT_SEPARATOR", "VERTEX_SEPARATOR", "SplitNetwork", "split_at_vertices"]
