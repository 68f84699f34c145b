"""The one store behind a pipe network: flat, read-only, validated numpy arrays.

:func:`build_arrays` checks a network's columns (vectorised, so 100,000 pipes load fast)
and returns a :class:`NetworkArrays`, which :class:`~vineplan.network.PipeNetwork` keeps
and hands out as is (``network.arrays``): the planner, the feasibility rules and the
pictures read these arrays; the model's :class:`Node`/:class:`Pipe` objects are views
built from them on demand. The pure polyline functions below work on the same layout.

>>> a = build_arrays(["a", "b"], np.array([[0, 0, 0], [3, 4, 0.0]]), None, ["p"], ["a"], ["b"],
...                  np.array([0.05]), np.array([np.nan]), np.array([np.nan]), None, None)
>>> a.drawn_length.tolist(), a.length.tolist(), a.degree.tolist()   # no length: the drawn one
([5.0], [5.0], [1, 1])
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vineplan.errors import InvalidInputError, NetworkValidationError
from vineplan.tolerances import tol

#: node kinds: a junction (or plain end point), the robot's entry, EPANET storage nodes
NODE_KINDS = ("junction", "entry", "tank", "reservoir")
#: pipe kinds: a pipe, or an EPANET pump / valve kept as a link (see docs/networks.md)
PIPE_KINDS = ("pipe", "pump", "valve")


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` itself, made read-only (the store's arrays are never changed in place)."""
    a.flags.writeable = False
    return a


def vertices_array(vertices: Any, owner: str) -> np.ndarray:
    """A pipe's interior polyline as a read-only (k, 3) float array (m); k may be 0."""
    try:
        v = np.array(vertices if vertices is not None else (), dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{owner}.vertices", vertices, "a (k, 3) array of numbers (m)") from None
    if v.size == 0:
        v = np.zeros((0, 3))
    if v.ndim != 2 or v.shape[1] != 3:
        raise InvalidInputError(f"{owner}.vertices", vertices, "a (k, 3) array of points (m)")
    return readonly(v)


@dataclass(frozen=True)
class NetworkArrays:
    """The network's flat, read-only arrays, for vectorised consumers (planner, feasibility).

    Node ``i`` is ``node_ids[i]``, pipe ``j`` is ``pipe_ids[j]`` (file order).
    ``positions`` (N, 3) m; ``node_kind`` (N,) codes into :data:`NODE_KINDS`;
    ``start``/``end`` (M,) node indices; pipe j's interior vertices are
    ``vertices[vertex_offsets[j]:vertex_offsets[j + 1]]`` ((V, 3) m); ``length`` (real),
    ``drawn_length``, ``diameter`` (M,) m; ``friction`` (M,), NaN for none; ``pipe_kind``
    (M,) codes into :data:`PIPE_KINDS`; ``node_bend_radius`` (N,) and
    ``vertex_bend_radius`` (V,) m: the centreline radius of the bend at a node or an
    interior vertex as the file gives it, NaN where it gives none (the defaults by kind:
    :mod:`vineplan.network.bend_radius`); the pipes at node i are
    ``adjacency[adjacency_offsets[i]:adjacency_offsets[i + 1]]`` (pipe indices, file order).
    ``node_index``/``pipe_index`` map an id to its index.
    """

    node_ids: tuple[str, ...]
    pipe_ids: tuple[str, ...]
    positions: np.ndarray
    node_kind: np.ndarray
    start: np.ndarray
    end: np.ndarray
    vertex_offsets: np.ndarray
    vertices: np.ndarray
    length: np.ndarray
    drawn_length: np.ndarray
    diameter: np.ndarray
    friction: np.ndarray
    pipe_kind: np.ndarray
    adjacency_offsets: np.ndarray
    adjacency: np.ndarray
    node_bend_radius: np.ndarray
    vertex_bend_radius: np.ndarray
    node_index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)
    pipe_index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)

    @property
    def degree(self) -> np.ndarray:
        """(N,) number of pipes at each node."""
        return np.diff(self.adjacency_offsets)

    def centrelines(self) -> tuple[np.ndarray, np.ndarray]:
        """Every centreline flattened: ``(points, off)``, see :func:`polyline_points`."""
        return polyline_points(self.positions, self.start, self.end, self.vertex_offsets,
                               self.vertices)

    def pipe_vertices(self, j: int) -> np.ndarray:
        """(k, 3) m: the interior vertices of pipe index ``j``."""
        return self.vertices[self.vertex_offsets[j]:self.vertex_offsets[j + 1]]

    def pipe_bend_radii(self, j: int) -> np.ndarray:
        """(k,) m: the bend radii given for the interior vertices of pipe ``j`` (NaN: none)."""
        return self.vertex_bend_radius[self.vertex_offsets[j]:self.vertex_offsets[j + 1]]


def build_arrays(node_ids: list, positions: np.ndarray, node_kinds: list | None, pipe_ids: list,
                 start: list, end: list, diameter: np.ndarray, length: np.ndarray,
                 friction: np.ndarray, vertices: list | None,
                 pipe_kinds: list | None, node_bend_radius: np.ndarray | None = None,
                 vertex_bend_radius: list | None = None) -> NetworkArrays:
    """Check a network's columns and build its store.

    ``node_ids`` (N) and ``pipe_ids`` (M) strings; ``positions`` (N, 3) m; ``node_kinds``
    / ``pipe_kinds`` names (None: all junctions / pipes); ``start``, ``end`` node ids per
    pipe; ``diameter``, ``length`` (NaN: the drawn length), ``friction`` (NaN: none) (M,);
    ``vertices`` one (k, 3) array (or None) per pipe, or None for straight pipes;
    ``node_bend_radius`` (N,) m, NaN for none (None: none given); ``vertex_bend_radius``
    one (k,) array (NaN for none) or None per pipe, or None for none given.
    Bad content raises :class:`~vineplan.errors.NetworkValidationError` naming the element.
    """
    n, m = len(node_ids), len(pipe_ids)
    node_index = _index_of(node_ids, "node")
    pipe_index = _index_of(pipe_ids, "pipe")
    if positions.shape != (n, 3):
        raise InvalidInputError("positions", f"shape {positions.shape}", f"({n}, 3)")
    bad = ~np.isfinite(positions).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise _invalid("node", node_ids[i], f"position {positions[i].tolist()} is not "
                                            "finite (expected 3 finite numbers, m)")
    node_kind = _kinds(node_kinds, n, NODE_KINDS, node_ids, "node")
    pipe_kind = _kinds(pipe_kinds, m, PIPE_KINDS, pipe_ids, "pipe")
    if len(start) != m or len(end) != m:
        raise InvalidInputError("start/end", (len(start), len(end)), f"one node id per pipe ({m})")
    start_i = _resolve(start, "start", node_index, node_ids, pipe_ids)
    end_i = _resolve(end, "end", node_index, node_ids, pipe_ids)
    loop = start_i == end_i
    if loop.any():
        i = int(np.argmax(loop))
        raise NetworkValidationError(pipe_ids[i], f"starts and ends at node {start[i]!r} "
                                     "(self-loops are not allowed; expected two distinct nodes)")
    bad = ~(np.isfinite(diameter) & (diameter > 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise NetworkValidationError(pipe_ids[i], f"diameter {float(diameter[i]):g} m is not positive "
                                     "(expected an inner diameter > 0 m)")
    voff, vert = _flat_vertices(vertices, pipe_ids)
    node_r = _bend_radii(node_bend_radius, n, "node", node_ids)
    vert_r = _flat_vertex_radii(vertex_bend_radius, voff, pipe_ids)
    pos = readonly(positions.copy())
    points, off = polyline_points(pos, start_i, end_i, voff, vert)
    drawn = polyline_lengths(points, off)
    fitting = pipe_kind != PIPE_KINDS.index("pipe")
    short = (drawn <= tol.length) & ~fitting
    if short.any():
        i = int(np.argmax(short))
        raise NetworkValidationError(pipe_ids[i], f"zero length: its centreline from {start[i]!r} "
                                     f"to {end[i]!r} is {drawn[i]:g} m long (expected > 0 m)")
    length = np.where(np.isnan(length), drawn, length)
    bad = ~(np.isfinite(length) & (length > tol.length))
    if bad.any():
        i = int(np.argmax(bad))
        raise NetworkValidationError(pipe_ids[i], f"length {float(length[i]):g} m is not positive "
                                     "(expected a real length > 0 m)")
    bad = ~np.isnan(friction) & ~(np.isfinite(friction) & (friction >= 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise NetworkValidationError(pipe_ids[i], f"friction {float(friction[i]):g} is invalid "
                                     "(expected a coefficient >= 0, or none)")
    # adjacency (CSR): pipes at node k are adj[aoff[k]:aoff[k+1]], in pipe order
    ends = np.concatenate((start_i, end_i))
    which = np.concatenate((np.arange(m), np.arange(m)))
    order = np.lexsort((which, ends))
    return NetworkArrays(
        node_ids=tuple(node_ids), pipe_ids=tuple(pipe_ids), positions=pos, node_kind=node_kind,
        start=start_i, end=end_i, vertex_offsets=voff, vertices=vert,
        length=readonly(length), drawn_length=readonly(drawn),
        diameter=readonly(diameter.copy()), friction=readonly(friction.copy()),
        pipe_kind=pipe_kind, adjacency_offsets=readonly(np.concatenate(
            ([0], np.cumsum(np.bincount(ends, minlength=n))))),
        adjacency=readonly(which[order]), node_bend_radius=node_r, vertex_bend_radius=vert_r,
        node_index=node_index, pipe_index=pipe_index)


def _bend_radii(values: Any, count: int, kind: str, ids: list) -> np.ndarray:
    """(count,) bend radii (m), NaN for none; a negative or infinite one raises naming
    the element."""
    if values is None:
        return readonly(np.full(count, np.nan))
    try:
        r = np.array([np.nan if v is None else v for v in values], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{kind} bend radii", values, "numbers (m) or None") from None
    if r.shape != (count,):
        raise InvalidInputError(f"{kind} bend radii", f"{r.shape[0]} values", f"one per {kind} ({count})")
    bad = ~np.isnan(r) & ~(np.isfinite(r) & (r >= 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise _invalid(kind, ids[i], f"bend radius {float(r[i]):g} m is invalid (expected a "
                                     "centreline radius >= 0 m, 0 for a sharp corner, or none)")
    return readonly(r)


def _flat_vertex_radii(values: list | None, voff: np.ndarray, pipe_ids: list) -> np.ndarray:
    """Bend radii of the interior vertices, flattened like the vertices (V,), NaN none."""
    total = int(voff[-1])
    if values is None:
        return readonly(np.full(total, np.nan))
    if len(values) != len(pipe_ids):
        raise InvalidInputError("vertex bend radii", f"{len(values)} lists", f"one per pipe ({len(pipe_ids)})")
    out = np.full(total, np.nan)
    for i, v in enumerate(values):
        if v is None:
            continue
        k = int(voff[i + 1] - voff[i])
        v = list(v)
        if len(v) != k:
            raise InvalidInputError(f"pipe {pipe_ids[i]!r} vertex bend radii", f"{len(v)} values",
                                    f"one per interior vertex ({k})")
        out[voff[i]:voff[i + 1]] = _bend_radii(v, k, "pipe", [pipe_ids[i]] * k)
    return readonly(out)


def _flat_vertices(vertices: list | None, pipe_ids: list) -> tuple[np.ndarray, np.ndarray]:
    """Interior vertices, flattened: pipe i owns rows ``vert[voff[i]:voff[i+1]]``."""
    m = len(pipe_ids)
    if vertices is None:
        return readonly(np.zeros(m + 1, dtype=np.intp)), readonly(np.zeros((0, 3)))
    if len(vertices) != m:
        raise InvalidInputError("vertices", f"{len(vertices)} lists", f"one per pipe ({m})")
    # None or empty: a straight pipe (the common case, kept cheap for big networks)
    arrays = [None if v is None or (isinstance(v, list | tuple) and not v) else
              vertices_array(v, f"pipe {pid!r}") for v, pid in zip(vertices, pipe_ids)]
    counts = np.fromiter((0 if a is None else len(a) for a in arrays), dtype=np.intp, count=m)
    voff = np.concatenate(([0], np.cumsum(counts)))
    used = [a for a in arrays if a is not None and len(a)]
    vert = np.concatenate(used) if used else np.zeros((0, 3))
    bad_v = ~np.isfinite(vert).all(axis=1)
    if bad_v.any():
        i = int(np.searchsorted(voff, int(np.argmax(bad_v)), side="right") - 1)
        raise NetworkValidationError(pipe_ids[i], "a vertex is not finite "
                                     "(expected finite x, y, z, m)")
    return readonly(voff), readonly(vert)


def _resolve(refs: list, which: str, node_index: dict[str, int], node_ids: list,
             pipe_ids: list) -> np.ndarray:
    get = node_index.get
    idx = np.fromiter((get(r, -1) if isinstance(r, str) else -1 for r in refs),
                      dtype=np.intp, count=len(refs))
    missing = idx < 0
    if missing.any():
        i = int(np.argmax(missing))
        near = near_ids(str(refs[i]), node_ids)
        hint = f"; did you mean: {', '.join(near)}?" if near else ""
        raise NetworkValidationError(pipe_ids[i], f"{which} node {refs[i]!r} does not "
                                     f"exist (expected one of the network's node ids{hint})")
    return readonly(idx)


def near_ids(ident: str, ids: tuple[str, ...] | list[str], n: int = 3) -> list[str]:
    """Up to ``n`` ids close to ``ident`` (difflib); large id sets are prefiltered by length."""
    pool: Iterable[str] = ids
    if len(ids) > 5000:
        pool = [i for i in ids if abs(len(i) - len(ident)) <= 1 and i[:1] == ident[:1]][:20000]
    return difflib.get_close_matches(ident, list(pool), n=n, cutoff=0.6)


def _invalid(kind: str, element: str, problem: str) -> NetworkValidationError:
    """A validation error that also records whether a node or a pipe is at fault."""
    err = NetworkValidationError(element, problem)
    err.section = f"{kind}s"  # type: ignore[attr-defined]
    return err


def _index_of(ids: list, kind: str) -> dict[str, int]:
    for i in ids:
        if not isinstance(i, str) or not i:
            raise _invalid(kind, repr(i), f"{kind} id {i!r} is not a non-empty string")
    index = {ident: k for k, ident in enumerate(ids)}
    if len(index) != len(ids):
        seen: set[str] = set()
        for ident in ids:
            if ident in seen:
                raise _invalid(kind, ident, f"duplicate {kind} id (each {kind} id must be unique)")
            seen.add(ident)
    return index


def _kinds(kinds: list | None, count: int, allowed: tuple[str, ...], ids: list, what: str) -> np.ndarray:
    if kinds is None:
        return readonly(np.zeros(count, dtype=np.int8))
    if len(kinds) != count:
        raise InvalidInputError(f"{what} kinds", f"{len(kinds)} values", f"one per {what} ({count})")
    code = {k: i for i, k in enumerate(allowed)}
    out = np.fromiter((code.get(k, -1) for k in kinds), dtype=np.int8, count=count)
    bad = out < 0
    if bad.any():
        i = int(np.argmax(bad))
        raise _invalid(what, ids[i], f"{what} kind {kinds[i]!r} is unknown "
                                     f"(expected one of: {', '.join(allowed)})")
    return readonly(out)


# --- pure functions on the layout ----------------------------------------------------
def polyline_points(positions: np.ndarray, start: np.ndarray, end: np.ndarray,
                    voff: np.ndarray, vert: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flatten every pipe's centreline (start node, vertices, end node) into one array.

    ``positions`` (N, 3) m; ``start``, ``end`` (M,) node indices; ``voff`` (M+1,) offsets
    into ``vert`` (V, 3) m. Returns ``points`` (V + 2M, 3) and ``off`` (M+1,): pipe i's
    centreline is ``points[off[i]:off[i+1]]``.
    """
    m = len(start)
    counts = np.diff(voff) + 2
    off = np.concatenate(([0], np.cumsum(counts))).astype(np.intp)
    points = np.empty((int(off[-1]), 3))
    first, last = off[:-1], off[1:] - 1
    points[first] = positions[start]
    points[last] = positions[end]
    if len(vert):
        owner = np.repeat(np.arange(m), np.diff(voff))
        rows = np.arange(len(vert)) - voff[owner] + first[owner] + 1
        points[rows] = vert
    return points, off


def polyline_lengths(points: np.ndarray, off: np.ndarray) -> np.ndarray:
    """(M,) length of each polyline ``points[off[i]:off[i+1]]`` (each has >= 2 points)."""
    if len(off) <= 1:
        return np.zeros(0)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    seg = np.append(seg, 0.0)
    seg[off[1:-1] - 1] = 0.0  # the jumps from one pipe's last point to the next pipe's first
    return np.add.reduceat(seg, off[:-1])[: len(off) - 1]


def first_direction(line: np.ndarray, pipe_id: str = "pipe") -> np.ndarray:
    """(3,) unit vector of the first segment of non-zero length of an (n, 3) polyline."""
    d = np.diff(line, axis=0)
    norms = np.linalg.norm(d, axis=1)
    ok = np.flatnonzero(norms > tol.length)
    if not len(ok):
        raise NetworkValidationError(pipe_id, "has no drawn extent (its ends coincide, as EPANET "
                                     "draws pumps and valves); no heading is defined")
    return d[ok[0]] / norms[ok[0]]


__all__ = [
    "NODE_KINDS",
    "PIPE_KINDS",
    "NetworkArrays",
    "build_arrays",
    "first_direction",
    "near_ids",
    "polyline_lengths",
    "polyline_points",
    "readonly",
    "vertices_array",
]
