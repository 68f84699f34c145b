"""The pipe-network model: nodes, pipes and their geometry, in SI units.

One neutral model that every loader (own YAML/JSON format, EPANET ``.inp``, generators)
produces and everything downstream (planner, simulator, localization) works on.

* A :class:`Node` is a junction or end point with a 3D position (m, z up, gravity -z).
* A :class:`Pipe` joins two nodes; its centreline runs from the start node through its
  interior ``vertices`` to the end node. ``length`` is the pipe's *real* length (EPANET's
  Length column, or the drawn polyline length when a file gives none): it counts for cost
  and tail length, the centreline for geometry. Pipes are undirected: the robot may
  traverse either way.
* :class:`PipeNetwork` keeps one store, a :class:`~vineplan.network.arrays.NetworkArrays`
  of flat numpy arrays (validated vectorised, so a 100,000-pipe network loads fast), and
  hands out :class:`Node` / :class:`Pipe` objects through read-only mappings keyed by
  the file's own ids.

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

import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from vineplan.errors import InvalidInputError, UnknownIdError
from vineplan.network.arrays import (
    NODE_KINDS,
    PIPE_KINDS,
    NetworkArrays,
    build_arrays,
    first_direction,
    near_ids,
    polyline_lengths,
    polyline_points,
    readonly,
    vertices_array,
)

# NODE_KINDS, PIPE_KINDS, NetworkArrays and the polyline functions live in
# vineplan.network.arrays (the store); they are re-exported here for the model's users.


@dataclass(frozen=True, eq=False)
class Node:
    """A junction or end point.

    ``position`` : (3,) float, m, world frame (z up, gravity along -z).
    ``kind`` : one of :data:`NODE_KINDS`.
    ``bend_radius`` : centreline radius (m) of the bend the pipes make here (0: a sharp
    corner); None: the default by kind (:mod:`vineplan.network.bend_radius`).
    """

    id: str
    position: np.ndarray
    kind: str = "junction"
    bend_radius: float | None = None

    def __post_init__(self) -> None:
        try:
            p = np.array(self.position, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(f"node {self.id!r} position", self.position, "3 numbers (m)") from None
        if p.shape != (3,):
            raise InvalidInputError(f"node {self.id!r} position", self.position, "3 numbers x, y, z (m)")
        object.__setattr__(self, "position", readonly(p))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Node):
            return NotImplemented
        return (self.id, self.kind, self.bend_radius) == (other.id, other.kind, other.bend_radius) \
            and np.array_equal(self.position, other.position)

    def __hash__(self) -> int:
        return hash((self.id, self.kind, self.bend_radius, self.position.tobytes()))


@dataclass(frozen=True, eq=False)
class Pipe:
    """A pipe between nodes ``start`` and ``end`` (ids), traversable either way.

    ``vertices`` : (k, 3) float, m, interior polyline points from start to end (k may be 0).
    ``diameter`` : inner diameter, m. ``length`` : real length, m (None: the drawn length,
    filled in by :class:`PipeNetwork`). ``friction`` : wall friction coefficient of the
    vine body on this pipe (None: use the robot's default). ``kind`` : :data:`PIPE_KINDS`.
    ``bend_radii`` : (k,) float, m, the centreline radius of the bend at each interior
    vertex, NaN for the default (:mod:`vineplan.network.bend_radius`); None: all default.
    """

    id: str
    start: str
    end: str
    vertices: np.ndarray
    diameter: float
    length: float | None = None
    friction: float | None = None
    kind: str = "pipe"
    bend_radii: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", vertices_array(self.vertices, f"pipe {self.id!r}"))
        k = len(self.vertices)
        if self.bend_radii is None:
            radii = np.full(k, np.nan)
        else:
            try:
                radii = np.array([np.nan if r is None else r for r in self.bend_radii],
                                 dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise InvalidInputError(f"pipe {self.id!r} bend_radii", self.bend_radii,
                                        "numbers (m) or None, one per vertex") from None
            if radii.shape != (k,):
                raise InvalidInputError(f"pipe {self.id!r} bend_radii", self.bend_radii,
                                        f"one radius per interior vertex ({k})")
        object.__setattr__(self, "bend_radii", readonly(radii))

    def _key(self) -> tuple:
        return (self.id, self.start, self.end, self.diameter, self.length, self.friction, self.kind)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pipe):
            return NotImplemented
        return self._key() == other._key() and np.array_equal(self.vertices, other.vertices) \
            and np.array_equal(self.bend_radii, other.bend_radii, equal_nan=True)

    def __hash__(self) -> int:
        return hash((self._key(), self.vertices.tobytes()))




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
            node_bend_radius=[n.bend_radius for n in nodes],
            vertex_bend_radius=[p.bend_radii for p in pipes],
        )

    @classmethod
    def from_arrays(cls, name: str, node_ids: Iterable[str], positions: Any,
                    pipe_ids: Iterable[str], start: Iterable[str], end: Iterable[str],
                    diameter: Any, *, length: Any = None, friction: Any = None,
                    vertices: Iterable[Any] | None = None, node_kinds: Iterable[str] | None = None,
                    pipe_kinds: Iterable[str] | None = None, description: str = "",
                    node_bend_radius: Any = None,
                    vertex_bend_radius: Iterable[Any] | None = None) -> PipeNetwork:
        """Build from columns: ``positions`` (N, 3) m; ``start``/``end`` node ids per pipe;
        ``diameter`` (M,) m; ``length`` (M,) m, NaN or None for the drawn length;
        ``friction`` (M,), NaN or None for none; ``vertices`` one (k, 3) array per pipe;
        ``node_bend_radius`` (N,) m, NaN or None for the default; ``vertex_bend_radius``
        one (k,) array (NaN for the default) or None per pipe."""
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
            node_bend_radius=list(node_bend_radius) if node_bend_radius is not None else None,
            vertex_bend_radius=list(vertex_bend_radius) if vertex_bend_radius is not None else None,
        )
        return self

    # --- construction: the store is built and validated by network.arrays --------
    def _init(self, name: str, description: str, **columns: Any) -> None:
        self.name = str(name)
        self.description = str(description)
        #: metres per drawing unit an EPANET reader applied to [COORDINATES] (None: the
        #: file's positions are metres already); not part of the model's equality
        self.xy_scale: float | None = None
        a = self._arrays = build_arrays(**columns)
        self.nodes: Mapping[str, Node] = _ElementView("node", a.node_ids, a.node_index,
                                                      self._node_at)
        self.pipes: Mapping[str, Pipe] = _ElementView("pipe", a.pipe_ids, a.pipe_index,
                                                      self._pipe_at)

    def _node_at(self, i: int) -> Node:
        a = self._arrays
        r = a.node_bend_radius[i]
        return Node(a.node_ids[i], a.positions[i], NODE_KINDS[a.node_kind[i]],
                    None if math.isnan(r) else float(r))

    def _pipe_at(self, i: int) -> Pipe:
        a = self._arrays
        f = a.friction[i]
        return Pipe(a.pipe_ids[i], a.node_ids[a.start[i]], a.node_ids[a.end[i]],
                    a.pipe_vertices(i), float(a.diameter[i]), float(a.length[i]),
                    None if math.isnan(f) else float(f), PIPE_KINDS[a.pipe_kind[i]],
                    a.pipe_bend_radii(i))

    # --- queries ------------------------------------------------------------------
    @property
    def arrays(self) -> NetworkArrays:
        """The flat read-only arrays behind the network, its one store (see
        :class:`~vineplan.network.arrays.NetworkArrays`); the same object every call."""
        return self._arrays

    def node_index(self, node_id: str) -> int:
        """Index of a node in :attr:`arrays` (file order); unknown ids raise UnknownIdError."""
        return self.nodes.index(node_id)  # type: ignore[attr-defined]

    def pipe_index(self, pipe_id: str) -> int:
        """Index of a pipe in :attr:`arrays` (file order); unknown ids raise UnknownIdError."""
        return self.pipes.index(pipe_id)  # type: ignore[attr-defined]

    def degree(self, node_id: str) -> int:
        """Number of pipes meeting at the node."""
        k = self.nodes.index(node_id)  # type: ignore[attr-defined]
        off = self._arrays.adjacency_offsets
        return int(off[k + 1] - off[k])

    def pipes_at(self, node_id: str) -> tuple[str, ...]:
        """Ids of the pipes meeting at the node, in file order."""
        k = self.nodes.index(node_id)  # type: ignore[attr-defined]
        a = self._arrays
        return tuple(a.pipe_ids[j]
                     for j in a.adjacency[a.adjacency_offsets[k]:a.adjacency_offsets[k + 1]])

    def _end_check(self, pipe_id: str, node_id: str) -> tuple[int, bool]:
        """(pipe index, True if node is the pipe's start); errors if node is not an end."""
        i = self.pipes.index(pipe_id)  # type: ignore[attr-defined]
        k = self.nodes.index(node_id)  # type: ignore[attr-defined]
        a = self._arrays
        if k == a.start[i]:
            return i, True
        if k == a.end[i]:
            return i, False
        raise InvalidInputError("node_id", node_id, f"an end of pipe {pipe_id!r}: "
                                f"{a.node_ids[a.start[i]]!r} or {a.node_ids[a.end[i]]!r}")

    def other_end(self, pipe_id: str, node_id: str) -> str:
        """The node at the far end of the pipe from ``node_id``."""
        i, at_start = self._end_check(pipe_id, node_id)
        a = self._arrays
        return a.node_ids[a.end[i] if at_start else a.start[i]]

    def centreline(self, pipe_id: str) -> np.ndarray:
        """(n, 3) float, m: the pipe's centreline from its start node to its end node."""
        i = self.pipes.index(pipe_id)  # type: ignore[attr-defined]
        a = self._arrays
        return readonly(np.vstack((a.positions[a.start[i]], a.pipe_vertices(i),
                                   a.positions[a.end[i]])))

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
        return float(self._arrays.drawn_length[self.pipes.index(pipe_id)])  # type: ignore[attr-defined]

    @property
    def total_length(self) -> float:
        """Sum of the pipes' real lengths, m."""
        return float(self._arrays.length.sum())

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float, m: min and max corner of every node and vertex."""
        pts = np.vstack((self._arrays.positions, self._arrays.vertices))
        if not len(pts):
            return np.zeros((2, 3))
        return np.array([pts.min(axis=0), pts.max(axis=0)])

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (JSON-ready): counts, total length, diameter range, bounds."""
        a = self._arrays
        degree = a.degree
        kinds = {k: int(c) for k, c in zip(PIPE_KINDS, np.bincount(a.pipe_kind, minlength=3)) if c}
        d = a.diameter
        return {
            "name": self.name,
            "nodes": len(a.node_ids),
            "pipes": len(a.pipe_ids),
            "pipe_kinds": kinds,
            "junctions": int((degree >= 3).sum()),
            "end_points": int((degree == 1).sum()),
            "total_length_m": self.total_length,
            "drawn_length_m": float(a.drawn_length.sum()),
            "diameter_min_m": float(d.min()) if len(d) else None,
            "diameter_max_m": float(d.max()) if len(d) else None,
            "bounds_m": self.bounds.tolist(),
        }

    def ids_by_kind(self) -> dict[str, list[str]]:
        """Node ids grouped by role, and the pipe ids, each in file order (JSON-ready).

        ``entries``, ``reservoirs``, ``tanks`` by node kind; of the plain junction nodes,
        ``dead_ends`` (one pipe), ``junctions`` (three or more: where a route branches, as
        in :meth:`summary`) and ``others`` (two pipes, or none); ``pipes``.
        """
        a = self._arrays
        degree, kind = a.degree, a.node_kind
        plain = kind == NODE_KINDS.index("junction")
        groups = {
            "entries": kind == NODE_KINDS.index("entry"),
            "reservoirs": kind == NODE_KINDS.index("reservoir"),
            "tanks": kind == NODE_KINDS.index("tank"),
            "dead_ends": plain & (degree == 1),
            "junctions": plain & (degree >= 3),
            "others": plain & ((degree == 2) | (degree == 0)),
        }
        out = {name: [a.node_ids[i] for i in np.flatnonzero(mask)] for name, mask in groups.items()}
        out["pipes"] = list(a.pipe_ids)
        return out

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
        a = self._arrays
        points, off = a.centrelines()
        vertices, faces = tube_mesh(points, off, a.diameter / 2.0, a.start, a.end, a.degree,
                                    int(sections))
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain data in the own schema (SI units), as ``network.io.save_network`` writes it."""
        a = self._arrays
        data: dict[str, Any] = {"format": "vineplan-network", "version": 1, "name": self.name}
        if self.description:
            data["description"] = self.description
        data["nodes"] = [
            {"id": nid, "position": pos, **({"kind": NODE_KINDS[k]} if k else {}),
             **({} if math.isnan(r) else {"bend_radius": r})}
            for nid, pos, k, r in zip(a.node_ids, a.positions.tolist(), a.node_kind.tolist(),
                                      a.node_bend_radius.tolist())
        ]
        pipes = []
        for i, pid in enumerate(a.pipe_ids):
            p: dict[str, Any] = {"id": pid, "start": a.node_ids[a.start[i]],
                                 "end": a.node_ids[a.end[i]],
                                 "diameter": float(a.diameter[i]), "length": float(a.length[i])}
            if a.vertex_offsets[i + 1] > a.vertex_offsets[i]:
                # a vertex with a bend radius is written {position, bend_radius}
                p["vertices"] = [v if math.isnan(r) else {"position": v, "bend_radius": r}
                                 for v, r in zip(a.pipe_vertices(i).tolist(),
                                                 a.pipe_bend_radii(i).tolist())]
            if not math.isnan(a.friction[i]):
                p["friction"] = float(a.friction[i])
            if a.pipe_kind[i]:
                p["kind"] = PIPE_KINDS[a.pipe_kind[i]]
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
        a, b = self._arrays, other._arrays
        if len(a.node_ids) != len(b.node_ids) or len(a.pipe_ids) != len(b.pipe_ids):
            return False
        if set(a.node_index) != set(b.node_index) or set(a.pipe_index) != set(b.pipe_index):
            return False
        nperm = np.fromiter((b.node_index[k] for k in a.node_ids), dtype=np.intp,
                            count=len(a.node_ids))
        pperm = np.fromiter((b.pipe_index[k] for k in a.pipe_ids), dtype=np.intp,
                            count=len(a.pipe_ids))
        # node indices of `other` expressed in self's numbering
        inv = np.empty_like(nperm)
        inv[nperm] = np.arange(len(nperm))
        same = (
            np.array_equal(a.positions, b.positions[nperm])
            and np.array_equal(a.node_kind, b.node_kind[nperm])
            and np.array_equal(a.start, inv[b.start[pperm]])
            and np.array_equal(a.end, inv[b.end[pperm]])
            and np.array_equal(a.diameter, b.diameter[pperm])
            and np.array_equal(a.length, b.length[pperm])
            and np.array_equal(a.friction, b.friction[pperm], equal_nan=True)
            and np.array_equal(a.pipe_kind, b.pipe_kind[pperm])
            and np.array_equal(a.node_bend_radius, b.node_bend_radius[nperm], equal_nan=True)
            and np.array_equal(np.diff(a.vertex_offsets), np.diff(b.vertex_offsets)[pperm])
        )
        if not same:
            return False
        rows = np.concatenate([np.arange(b.vertex_offsets[j], b.vertex_offsets[j + 1])
                               for j in pperm]) if len(pperm) else np.zeros(0, dtype=np.intp)
        rows = rows.astype(np.intp)
        return np.array_equal(a.vertices, b.vertices[rows]) and np.array_equal(
            a.vertex_bend_radius, b.vertex_bend_radius[rows], equal_nan=True)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        a = self._arrays
        return (f"PipeNetwork({self.name!r}, {len(a.node_ids)} nodes, {len(a.pipe_ids)} pipes, "
                f"{self.total_length:.4g} m)")


__all__ = [
    "NODE_KINDS",
    "PIPE_KINDS",
    "NetworkArrays",
    "Node",
    "Pipe",
    "PipeNetwork",
    "first_direction",
    "near_ids",
    "polyline_lengths",
    "polyline_points",
]
