"""The pipe-network model: nodes, pipes and their geometry, in SI units.

One neutral model that every loader (own YAML/JSON format, EPANET ``.inp``, generators)
produces and everything downstream (planner, simulator, localization) works on.

* A :class:`Node` is a junction or end point with a 3D position (m, z up, gravity -z).
* A :class:`Pipe` joins two nodes; its centreline runs from the start node through its
  interior ``vertices`` to the end node. ``length`` is the pipe's *real* length (EPANET's
  Length column, or the drawn polyline length when a file gives none): it counts for cost
  and tail length, the centreline for geometry. Pipes are undirected: the robot may
  traverse either way.
* :class:`PipeNetwork` holds them in flat numpy arrays (validated vectorised, so a
  100,000-pipe network loads fast) and hands out :class:`Node` / :class:`Pipe` objects
  through read-only mappings keyed by the file's own ids.

>>> net = PipeNetwork("demo",
...     [Node("a", [0, 0, 0]), Node("b", [1, 0, 0]), Node("c", [1, 1, 0])],
...     [Pipe("p", "a", "b", (), 0.05), Pipe("q", "b", "c", [[1.5, 0.5, 0]], 0.05)])
>>> net.degree("b"), net.pipes_at("b"), net.other_end("q", "b")
(2, ('p', 'q'), 'c')
>>> round(net.pipes["q"].length, 4)          # drawn length: no length given
1.4142
>>> net.heading_leaving("q", "b").round(4).tolist()
[0.7071, 0.7071, 0.0]
>>> net.nodes["bb"]
Traceback (most recent call last):
...
vineplan.errors.UnknownIdError: unknown node 'bb'; did you mean: b?
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from vineplan.errors import InvalidInputError, NetworkValidationError, UnknownIdError
from vineplan.tolerances import tol

#: node kinds: a junction (or plain end point), the robot's entry, EPANET storage nodes
NODE_KINDS = ("junction", "entry", "tank", "reservoir")
#: pipe kinds: a pipe, or an EPANET pump / valve kept as a link (see docs/networks.md)
PIPE_KINDS = ("pipe", "pump", "valve")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _vertices_array(vertices: Any, owner: str) -> np.ndarray:
    try:
        v = np.array(vertices if vertices is not None else (), dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{owner}.vertices", vertices, "a (k, 3) array of numbers (m)") from None
    if v.size == 0:
        v = np.zeros((0, 3))
    if v.ndim != 2 or v.shape[1] != 3:
        raise InvalidInputError(f"{owner}.vertices", vertices, "a (k, 3) array of points (m)")
    return _readonly(v)


@dataclass(frozen=True, eq=False)
class Node:
    """A junction or end point.

    ``position`` : (3,) float, m, world frame (z up, gravity along -z).
    ``kind`` : one of :data:`NODE_KINDS`.
    """

    id: str
    position: np.ndarray
    kind: str = "junction"

    def __post_init__(self) -> None:
        try:
            p = np.array(self.position, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(f"node {self.id!r} position", self.position, "3 numbers (m)") from None
        if p.shape != (3,):
            raise InvalidInputError(f"node {self.id!r} position", self.position, "3 numbers x, y, z (m)")
        object.__setattr__(self, "position", _readonly(p))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Node):
            return NotImplemented
        return (self.id, self.kind) == (other.id, other.kind) and np.array_equal(
            self.position, other.position)

    def __hash__(self) -> int:
        return hash((self.id, self.kind, self.position.tobytes()))


@dataclass(frozen=True, eq=False)
class Pipe:
    """A pipe between nodes ``start`` and ``end`` (ids), traversable either way.

    ``vertices`` : (k, 3) float, m, interior polyline points from start to end (k may be 0).
    ``diameter`` : inner diameter, m. ``length`` : real length, m (None: the drawn length,
    filled in by :class:`PipeNetwork`). ``friction`` : wall friction coefficient of the
    vine body on this pipe (None: use the robot's default). ``kind`` : :data:`PIPE_KINDS`.
    """

    id: str
    start: str
    end: str
    vertices: np.ndarray
    diameter: float
    length: float | None = None
    friction: float | None = None
    kind: str = "pipe"

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _vertices_array(self.vertices, f"pipe {self.id!r}"))

    def _key(self) -> tuple:
        return (self.id, self.start, self.end, self.diameter, self.length, self.friction, self.kind)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pipe):
            return NotImplemented
        return self._key() == other._key() and np.array_equal(self.vertices, other.vertices)

    def __hash__(self) -> int:
        return hash((self._key(), self.vertices.tobytes()))


@dataclass(frozen=True)
class NetworkArrays:
    """The network's flat, read-only arrays, for vectorised consumers (planner, feasibility).

    Node ``i`` is ``node_ids[i]``, pipe ``j`` is ``pipe_ids[j]`` (file order).
    ``positions`` (N, 3) m; ``node_kind`` (N,) codes into :data:`NODE_KINDS`;
    ``start``/``end`` (M,) node indices; pipe j's interior vertices are
    ``vertices[vertex_offsets[j]:vertex_offsets[j + 1]]`` ((V, 3) m); ``length`` (real),
    ``drawn_length``, ``diameter`` (M,) m; ``friction`` (M,), NaN for none; ``pipe_kind``
    (M,) codes into :data:`PIPE_KINDS`; the pipes at node i are
    ``adjacency[adjacency_offsets[i]:adjacency_offsets[i + 1]]`` (pipe indices, file order).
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

    @property
    def degree(self) -> np.ndarray:
        """(N,) number of pipes at each node."""
        return np.diff(self.adjacency_offsets)

    def centrelines(self) -> tuple[np.ndarray, np.ndarray]:
        """Every centreline flattened: ``(points, off)``, see :func:`polyline_points`."""
        return polyline_points(self.positions, self.start, self.end, self.vertex_offsets,
                               self.vertices)


class _ElementView(Mapping):
    """Read-only mapping id -> element, built lazily from the network's arrays."""

    __slots__ = ("_build", "_cache", "_ids", "_index", "_kind")

    def __init__(self, kind: str, ids: tuple[str, ...], index: dict[str, int],
                 build: Callable[[int], Any]):
        self._kind, self._ids, self._index, self._build = kind, ids, index, build
        self._cache: dict[int, Any] = {}

    def index(self, key: str) -> int:
        """Position of ``key`` in file order; unknown ids raise :class:`UnknownIdError`."""
        i = self._index.get(key) if isinstance(key, str) else None
        if i is None:
            raise UnknownIdError(self._kind, key, near_ids(str(key), self._ids))
        return i

    def __getitem__(self, key: str) -> Any:
        i = self.index(key)
        element = self._cache.get(i)
        if element is None:
            element = self._cache[i] = self._build(i)
        return element

    def get(self, key: str, default: Any = None) -> Any:
        """The element, or ``default`` (without the near-id search of a failed lookup)."""
        return self[key] if key in self else default  # noqa: SIM401

    def __contains__(self, key: object) -> bool:
        return key in self._index

    def __iter__(self) -> Iterator[str]:
        return iter(self._ids)

    def __len__(self) -> int:
        return len(self._ids)

    def __repr__(self) -> str:
        return f"<{len(self)} {self._kind}s>"


class PipeNetwork:
    """A validated, immutable pipe network.

    Build it from :class:`Node` and :class:`Pipe` objects, or from arrays with
    :meth:`from_arrays` (what the loaders and generators use). Invalid content raises
    :class:`~vineplan.errors.NetworkValidationError` naming the element; unknown ids in
    lookups raise :class:`~vineplan.errors.UnknownIdError` with near matches.
    """

    def __init__(self, name: str, nodes: Iterable[Node], pipes: Iterable[Pipe], *,
                 description: str = ""):
        nodes, pipes = list(nodes), list(pipes)
        for n in nodes:
            if not isinstance(n, Node):
                raise InvalidInputError("nodes", n, "Node objects")
        for p in pipes:
            if not isinstance(p, Pipe):
                raise InvalidInputError("pipes", p, "Pipe objects")
        self._init(
            name, description,
            node_ids=[n.id for n in nodes],
            positions=np.array([n.position for n in nodes], dtype=float).reshape(-1, 3),
            node_kinds=[n.kind for n in nodes],
            pipe_ids=[p.id for p in pipes],
            start=[p.start for p in pipes], end=[p.end for p in pipes],
            diameter=np.array([p.diameter for p in pipes], dtype=float),
            length=np.array([math.nan if p.length is None else p.length for p in pipes], dtype=float),
            friction=np.array([math.nan if p.friction is None else p.friction for p in pipes],
                              dtype=float),
            vertices=[p.vertices for p in pipes],
            pipe_kinds=[p.kind for p in pipes],
        )

    @classmethod
    def from_arrays(cls, name: str, node_ids: Iterable[str], positions: Any,
                    pipe_ids: Iterable[str], start: Iterable[str], end: Iterable[str],
                    diameter: Any, *, length: Any = None, friction: Any = None,
                    vertices: Iterable[Any] | None = None, node_kinds: Iterable[str] | None = None,
                    pipe_kinds: Iterable[str] | None = None, description: str = "") -> PipeNetwork:
        """Build from columns: ``positions`` (N, 3) m; ``start``/``end`` node ids per pipe;
        ``diameter`` (M,) m; ``length`` (M,) m, NaN or None for the drawn length;
        ``friction`` (M,), NaN or None for none; ``vertices`` one (k, 3) array per pipe."""
        self = cls.__new__(cls)
        node_ids, pipe_ids = list(node_ids), list(pipe_ids)
        m = len(pipe_ids)

        def column(values: Any, what: str) -> np.ndarray:
            if values is None:
                return np.full(m, math.nan)
            try:
                a = np.array([math.nan if v is None else v for v in values], dtype=float)
            except (TypeError, ValueError):
                raise InvalidInputError(what, values, f"{m} numbers") from None
            if a.shape != (m,):
                raise InvalidInputError(what, f"{a.shape[0]} values", f"one per pipe ({m})")
            return a

        self._init(
            name, description, node_ids=node_ids,
            positions=np.array(positions, dtype=float).reshape(-1, 3) if len(node_ids) else np.zeros((0, 3)),
            node_kinds=list(node_kinds) if node_kinds is not None else None,
            pipe_ids=pipe_ids, start=list(start), end=list(end),
            diameter=column(diameter, "diameter"), length=column(length, "length"),
            friction=column(friction, "friction"),
            vertices=list(vertices) if vertices is not None else None,
            pipe_kinds=list(pipe_kinds) if pipe_kinds is not None else None,
        )
        return self

    # --- construction and validation (vectorised) ---------------------------------
    def _init(self, name: str, description: str, *, node_ids: list, positions: np.ndarray,
              node_kinds: list | None, pipe_ids: list, start: list, end: list,
              diameter: np.ndarray, length: np.ndarray, friction: np.ndarray,
              vertices: list | None, pipe_kinds: list | None) -> None:
        n, m = len(node_ids), len(pipe_ids)
        self.name = str(name)
        self.description = str(description)
        #: metres per drawing unit an EPANET reader applied to [COORDINATES] (None: the
        #: file's positions are metres already); not part of the model's equality
        self.xy_scale: float | None = None
        self._node_index = _index_of(node_ids, "node")
        self._pipe_index = _index_of(pipe_ids, "pipe")
        self._node_ids = tuple(node_ids)
        self._pipe_ids = tuple(pipe_ids)
        if positions.shape != (n, 3):
            raise InvalidInputError("positions", f"shape {positions.shape}", f"({n}, 3)")
        bad = ~np.isfinite(positions).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise _invalid("node", node_ids[i], f"position {positions[i].tolist()} is not "
                                         "finite (expected 3 finite numbers, m)")
        self._node_kind = _kinds(node_kinds, n, NODE_KINDS, node_ids, "node")
        self._pipe_kind = _kinds(pipe_kinds, m, PIPE_KINDS, pipe_ids, "pipe")
        if len(start) != m or len(end) != m:
            raise InvalidInputError("start/end", (len(start), len(end)), f"one node id per pipe ({m})")
        self._start = self._resolve(start, "start")
        self._end = self._resolve(end, "end")
        loop = self._start == self._end
        if loop.any():
            i = int(np.argmax(loop))
            raise NetworkValidationError(pipe_ids[i], f"starts and ends at node {start[i]!r} "
                                         "(self-loops are not allowed; expected two distinct nodes)")
        bad = ~(np.isfinite(diameter) & (diameter > 0))
        if bad.any():
            i = int(np.argmax(bad))
            raise NetworkValidationError(pipe_ids[i], f"diameter {float(diameter[i]):g} m is not positive "
                                         "(expected an inner diameter > 0 m)")
        # interior vertices, flattened: pipe i owns rows _voff[i]:_voff[i+1]
        if vertices is None:
            self._voff = np.zeros(m + 1, dtype=np.intp)
            self._vert = np.zeros((0, 3))
        else:
            if len(vertices) != m:
                raise InvalidInputError("vertices", f"{len(vertices)} lists", f"one per pipe ({m})")
            # None or empty: a straight pipe (the common case, kept cheap for big networks)
            arrays = [None if v is None or (isinstance(v, list | tuple) and not v) else
                      _vertices_array(v, f"pipe {pid!r}") for v, pid in zip(vertices, pipe_ids)]
            counts = np.fromiter((0 if a is None else len(a) for a in arrays), dtype=np.intp, count=m)
            self._voff = np.concatenate(([0], np.cumsum(counts)))
            used = [a for a in arrays if a is not None and len(a)]
            self._vert = np.concatenate(used) if used else np.zeros((0, 3))
            bad_v = ~np.isfinite(self._vert).all(axis=1)
            if bad_v.any():
                i = int(np.searchsorted(self._voff, int(np.argmax(bad_v)), side="right") - 1)
                raise NetworkValidationError(pipe_ids[i], "a vertex is not finite "
                                             "(expected finite x, y, z, m)")
        self._pos = _readonly(positions.copy())
        _readonly(self._vert)
        _readonly(self._voff)
        drawn = self._drawn_lengths()
        fitting = self._pipe_kind != PIPE_KINDS.index("pipe")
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
        self._diam = _readonly(diameter.copy())
        self._len = _readonly(length)
        self._drawn = _readonly(drawn)
        self._fric = _readonly(friction.copy())
        # adjacency (CSR): pipes at node k are _adj[_aoff[k]:_aoff[k+1]], in pipe order
        ends = np.concatenate((self._start, self._end))
        which = np.concatenate((np.arange(m), np.arange(m)))
        order = np.lexsort((which, ends))
        self._adj = _readonly(which[order])
        self._aoff = _readonly(np.concatenate(([0], np.cumsum(np.bincount(ends, minlength=n)))))
        self.nodes: Mapping[str, Node] = _ElementView("node", self._node_ids, self._node_index,
                                                      self._node_at)
        self.pipes: Mapping[str, Pipe] = _ElementView("pipe", self._pipe_ids, self._pipe_index,
                                                      self._pipe_at)

    def _resolve(self, refs: list, which: str) -> np.ndarray:
        get = self._node_index.get
        idx = np.fromiter((get(r, -1) if isinstance(r, str) else -1 for r in refs),
                          dtype=np.intp, count=len(refs))
        missing = idx < 0
        if missing.any():
            i = int(np.argmax(missing))
            near = near_ids(str(refs[i]), self._node_ids)
            hint = f"; did you mean: {', '.join(near)}?" if near else ""
            raise NetworkValidationError(self._pipe_ids[i], f"{which} node {refs[i]!r} does not "
                                         f"exist (expected one of the network's node ids{hint})")
        return _readonly(idx)

    def _points(self) -> tuple[np.ndarray, np.ndarray]:
        """All centreline points, flattened: pipe i owns rows ``off[i]:off[i+1]``."""
        return polyline_points(self._pos, self._start, self._end, self._voff, self._vert)

    def _drawn_lengths(self) -> np.ndarray:
        points, off = self._points()
        return polyline_lengths(points, off)

    def _node_at(self, i: int) -> Node:
        return Node(self._node_ids[i], self._pos[i], NODE_KINDS[self._node_kind[i]])

    def _pipe_at(self, i: int) -> Pipe:
        f = self._fric[i]
        return Pipe(self._pipe_ids[i], self._node_ids[self._start[i]], self._node_ids[self._end[i]],
                    self._vert[self._voff[i]:self._voff[i + 1]], float(self._diam[i]),
                    float(self._len[i]), None if math.isnan(f) else float(f),
                    PIPE_KINDS[self._pipe_kind[i]])

    # --- queries ------------------------------------------------------------------
    @property
    def arrays(self) -> NetworkArrays:
        """The flat read-only arrays behind the network (see :class:`NetworkArrays`)."""
        return NetworkArrays(
            self._node_ids, self._pipe_ids, self._pos, self._node_kind, self._start, self._end,
            self._voff, self._vert, self._len, self._drawn, self._diam, self._fric,
            self._pipe_kind, self._aoff, self._adj)

    def node_index(self, node_id: str) -> int:
        """Index of a node in :attr:`arrays` (file order); unknown ids raise UnknownIdError."""
        return self.nodes.index(node_id)  # type: ignore[attr-defined]

    def pipe_index(self, pipe_id: str) -> int:
        """Index of a pipe in :attr:`arrays` (file order); unknown ids raise UnknownIdError."""
        return self.pipes.index(pipe_id)  # type: ignore[attr-defined]

    def degree(self, node_id: str) -> int:
        """Number of pipes meeting at the node."""
        k = self.nodes.index(node_id)  # type: ignore[attr-defined]
        return int(self._aoff[k + 1] - self._aoff[k])

    def pipes_at(self, node_id: str) -> tuple[str, ...]:
        """Ids of the pipes meeting at the node, in file order."""
        k = self.nodes.index(node_id)  # type: ignore[attr-defined]
        return tuple(self._pipe_ids[j] for j in self._adj[self._aoff[k]:self._aoff[k + 1]])

    def _end_check(self, pipe_id: str, node_id: str) -> tuple[int, bool]:
        """(pipe index, True if node is the pipe's start); errors if node is not an end."""
        i = self.pipes.index(pipe_id)  # type: ignore[attr-defined]
        k = self.nodes.index(node_id)  # type: ignore[attr-defined]
        if k == self._start[i]:
            return i, True
        if k == self._end[i]:
            return i, False
        raise InvalidInputError("node_id", node_id, f"an end of pipe {pipe_id!r}: "
                                f"{self._node_ids[self._start[i]]!r} or {self._node_ids[self._end[i]]!r}")

    def other_end(self, pipe_id: str, node_id: str) -> str:
        """The node at the far end of the pipe from ``node_id``."""
        i, at_start = self._end_check(pipe_id, node_id)
        return self._node_ids[self._end[i] if at_start else self._start[i]]

    def centreline(self, pipe_id: str) -> np.ndarray:
        """(n, 3) float, m: the pipe's centreline from its start node to its end node."""
        i = self.pipes.index(pipe_id)  # type: ignore[attr-defined]
        return _readonly(np.vstack((self._pos[self._start[i]], self._vert[self._voff[i]:self._voff[i + 1]],
                                    self._pos[self._end[i]])))

    def heading_leaving(self, pipe_id: str, node_id: str) -> np.ndarray:
        """(3,) unit vector: direction of travel leaving ``node_id`` along the pipe.

        Taken from the first centreline segment of non-zero length at that node.
        """
        _, at_start = self._end_check(pipe_id, node_id)
        line = self.centreline(pipe_id)
        return first_direction(line if at_start else line[::-1], pipe_id)

    def heading_entering(self, pipe_id: str, node_id: str) -> np.ndarray:
        """(3,) unit vector: direction of travel arriving at ``node_id`` through the pipe."""
        return -self.heading_leaving(pipe_id, node_id)

    def drawn_length(self, pipe_id: str) -> float:
        """Length of the drawn centreline, m (the real length is ``pipes[id].length``)."""
        return float(self._drawn[self.pipes.index(pipe_id)])  # type: ignore[attr-defined]

    @property
    def total_length(self) -> float:
        """Sum of the pipes' real lengths, m."""
        return float(self._len.sum())

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float, m: min and max corner of every node and vertex."""
        pts = np.vstack((self._pos, self._vert))
        if not len(pts):
            return np.zeros((2, 3))
        return np.array([pts.min(axis=0), pts.max(axis=0)])

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (JSON-ready): counts, total length, diameter range, bounds."""
        degree = np.diff(self._aoff)
        kinds = {k: int(c) for k, c in zip(PIPE_KINDS, np.bincount(self._pipe_kind, minlength=3)) if c}
        d = self._diam
        return {
            "name": self.name,
            "nodes": len(self._node_ids),
            "pipes": len(self._pipe_ids),
            "pipe_kinds": kinds,
            "junctions": int((degree >= 3).sum()),
            "end_points": int((degree == 1).sum()),
            "total_length_m": self.total_length,
            "drawn_length_m": float(self._drawn.sum()),
            "diameter_min_m": float(d.min()) if len(d) else None,
            "diameter_max_m": float(d.max()) if len(d) else None,
            "bounds_m": self.bounds.tolist(),
        }

    def to_mesh(self, sections: int = 16) -> Any:
        """A trimesh.Trimesh of the pipe walls (open tubes, normals outward).

        Each straight centreline segment is a tube of the pipe's inner radius with
        ``sections`` facets; consecutive segments of a pipe, and two pipes meeting at a
        node of degree 2, are mitred so the wall is continuous at the bend.
        """
        import trimesh

        from vineplan.network.mesh import tube_mesh

        if sections < 3:
            raise InvalidInputError("sections", sections, "an integer >= 3")
        points, off = self._points()
        vertices, faces = tube_mesh(points, off, self._diam / 2.0, self._start, self._end,
                                    np.diff(self._aoff), int(sections))
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain data in the own schema (SI units), as ``network.io.save_network`` writes it."""
        data: dict[str, Any] = {"format": "vineplan-network", "version": 1, "name": self.name}
        if self.description:
            data["description"] = self.description
        data["nodes"] = [
            {"id": nid, "position": pos, **({"kind": NODE_KINDS[k]} if k else {})}
            for nid, pos, k in zip(self._node_ids, self._pos.tolist(), self._node_kind.tolist())
        ]
        pipes = []
        for i, pid in enumerate(self._pipe_ids):
            p: dict[str, Any] = {"id": pid, "start": self._node_ids[self._start[i]],
                                 "end": self._node_ids[self._end[i]],
                                 "diameter": float(self._diam[i]), "length": float(self._len[i])}
            if self._voff[i + 1] > self._voff[i]:
                p["vertices"] = self._vert[self._voff[i]:self._voff[i + 1]].tolist()
            if not math.isnan(self._fric[i]):
                p["friction"] = float(self._fric[i])
            if self._pipe_kind[i]:
                p["kind"] = PIPE_KINDS[self._pipe_kind[i]]
            pipes.append(p)
        data["pipes"] = pipes
        return data

    # --- equality -----------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        """Equal content: name, description, and the same nodes and pipes by id (any order)."""
        if not isinstance(other, PipeNetwork):
            return NotImplemented
        if (self.name, self.description) != (other.name, other.description):
            return False
        if len(self._node_ids) != len(other._node_ids) or len(self._pipe_ids) != len(other._pipe_ids):
            return False
        if set(self._node_index) != set(other._node_index) or set(self._pipe_index) != set(other._pipe_index):
            return False
        nperm = np.fromiter((other._node_index[k] for k in self._node_ids), dtype=np.intp,
                            count=len(self._node_ids))
        pperm = np.fromiter((other._pipe_index[k] for k in self._pipe_ids), dtype=np.intp,
                            count=len(self._pipe_ids))
        # node indices of `other` expressed in self's numbering
        inv = np.empty_like(nperm)
        inv[nperm] = np.arange(len(nperm))
        same = (
            np.array_equal(self._pos, other._pos[nperm])
            and np.array_equal(self._node_kind, other._node_kind[nperm])
            and np.array_equal(self._start, inv[other._start[pperm]])
            and np.array_equal(self._end, inv[other._end[pperm]])
            and np.array_equal(self._diam, other._diam[pperm])
            and np.array_equal(self._len, other._len[pperm])
            and np.array_equal(self._fric, other._fric[pperm], equal_nan=True)
            and np.array_equal(self._pipe_kind, other._pipe_kind[pperm])
            and np.array_equal(np.diff(self._voff), np.diff(other._voff)[pperm])
        )
        if not same:
            return False
        rows = np.concatenate([np.arange(other._voff[j], other._voff[j + 1]) for j in pperm]) \
            if len(pperm) else np.zeros(0, dtype=np.intp)
        return np.array_equal(self._vert, other._vert[rows.astype(np.intp)])

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (f"PipeNetwork({self.name!r}, {len(self._node_ids)} nodes, {len(self._pipe_ids)} pipes, "
                f"{self.total_length:.4g} m)")


# --- pure functions ---------------------------------------------------------------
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
        return _readonly(np.zeros(count, dtype=np.int8))
    if len(kinds) != count:
        raise InvalidInputError(f"{what} kinds", f"{len(kinds)} values", f"one per {what} ({count})")
    code = {k: i for i, k in enumerate(allowed)}
    out = np.fromiter((code.get(k, -1) for k in kinds), dtype=np.int8, count=count)
    bad = out < 0
    if bad.any():
        i = int(np.argmax(bad))
        raise _invalid(what, ids[i], f"{what} kind {kinds[i]!r} is unknown "
                                     f"(expected one of: {', '.join(allowed)})")
    return _readonly(out)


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
    "Node",
    "Pipe",
    "PipeNetwork",
    "first_direction",
    "near_ids",
    "polyline_lengths",
    "polyline_points",
]
