"""3D picture of a pipe network (PNG, SVG or PDF), pipes drawn to scale, for the CLI and reports.

Uses matplotlib's Agg canvas directly (no pyplot, no display), so it works headless.

``markers`` are ``(node_id, label, style)`` triples; ``style`` is a key of
:data:`MARKER_STYLES` (``"start"``, ``"goal"``, ``"steer"``, ``"brace"``, ``"point"``) and
``label`` a short text ("" for none). The planner marks the junctions where the robot
steers or braces this way::

    plot_network(net, "route.png", route_pipes=plan.pipes,
                 markers=[("IN", "start", "start"), ("J2", "steer R", "steer")])
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.network.model import PIPE_KINDS, PipeNetwork
from vineplan.pictures import picture_path, save_figure

#: marker style name -> matplotlib scatter keywords
MARKER_STYLES: dict[str, dict[str, Any]] = {
    "start": {"marker": "o", "color": "tab:green", "s": 60},
    "goal": {"marker": "*", "color": "gold", "s": 140},
    "steer": {"marker": "^", "color": "tab:orange", "s": 70},
    "brace": {"marker": "s", "color": "tab:purple", "s": 60},
    "point": {"marker": "o", "color": "black", "s": 25},
}
_PIPE_COLOURS = {"pipe": "#7a8ca3", "pump": "tab:red", "valve": "tab:olive"}
_ROUTE_COLOUR = "tab:red"
#: thinnest line drawn (points), so pipes far below the figure's resolution stay visible
MIN_LINEWIDTH = 0.4


def plot_network(network: PipeNetwork, path: str | Path, *, route_pipes: Iterable[str] = (),
                 markers: Iterable[Sequence[str]] = (), show_ids: bool = False,
                 title: str | None = None, dpi: int = 150,
                 figsize: tuple[float, float] = (7.0, 6.0)) -> Path:
    """Write a 3D picture of ``network`` to ``path`` (.png, .svg or .pdf) and return the path.

    Pipes are lines whose width is the inner diameter at the scale of the view's centre
    (at least :data:`MIN_LINEWIDTH` pt); ``route_pipes`` (pipe ids) are highlighted;
    ``markers`` see the module docstring; ``show_ids`` labels nodes and pipes.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    route = list(route_pipes)
    for pid in route:
        network.pipe_index(pid)  # unknown id -> UnknownIdError
    marks = [_marker(m) for m in markers]
    for node_id, _, _ in marks:
        network.node_index(node_id)
    path = picture_path(path)  # checked before the (slow) drawing

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    lo, hi = network.bounds
    span = hi - lo
    size = float(span.max()) or 1.0
    ranges = np.maximum(span, 0.08 * size)
    centre = (lo + hi) / 2
    ax.set_xlim(centre[0] - ranges[0] / 2, centre[0] + ranges[0] / 2)
    ax.set_ylim(centre[1] - ranges[1] / 2, centre[1] + ranges[1] / 2)
    ax.set_zlim(centre[2] - ranges[2] / 2, centre[2] + ranges[2] / 2)
    ax.set_box_aspect(tuple(ranges / ranges.max()))
    flat = bool(span[2] < 0.02 * size)
    ax.view_init(elev=55 if flat else 25, azim=-60)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    from matplotlib.ticker import MaxNLocator

    for axis, extent in zip((ax.xaxis, ax.yaxis, ax.zaxis), ranges / ranges.max()):
        axis.set_major_locator(MaxNLocator(nbins=max(2, round(7 * float(extent)))))
    if flat:
        ax.set_zticks([centre[2]])
    fig.canvas.draw()
    points_per_m = _points_per_metre(ax, centre, ranges, fig.dpi)

    segs, owner = _segments(network)
    arrays = network.arrays
    diam = arrays.diameter[owner]
    kinds = arrays.pipe_kind[owner]
    widths = np.maximum(diam * points_per_m, MIN_LINEWIDTH)
    colours = np.array([_PIPE_COLOURS[PIPE_KINDS[k]] for k in kinds], dtype=object)
    on = np.isin(owner, [network.pipe_index(p) for p in route])
    ax.computed_zorder = False  # draw in the order added: pipes, route, markers, labels
    ax.add_collection3d(Line3DCollection(segs[~on], linewidths=widths[~on], colors=list(colours[~on]),
                                         alpha=0.75, capstyle="round", joinstyle="round"))
    if on.any():
        ax.add_collection3d(Line3DCollection(segs[on], linewidths=widths[on], colors=_ROUTE_COLOUR,
                                             alpha=0.9, capstyle="round", joinstyle="round"))
        ax.plot([], [], [], color=_ROUTE_COLOUR, linewidth=4, label="route")  # legend entry
    entry = [nid for nid, node in network.nodes.items() if node.kind == "entry"] \
        if len(network.nodes) <= 100_000 else []
    for nid in entry:
        x, y, z = network.nodes[nid].position
        ax.scatter([x], [y], [z], marker="v", color="black", s=30, depthshade=False)
    used: set[str] = set()
    for node_id, label, style in marks:
        x, y, z = network.nodes[node_id].position
        ax.scatter([x], [y], [z], depthshade=False, zorder=5, edgecolors="black", linewidths=0.5,
                   label=style if style not in used else None, **MARKER_STYLES[style])
        used.add(style)
        if label:
            ax.text(x, y, z + 0.03 * size, label, fontsize=8, ha="center", va="bottom")
    if show_ids:
        for nid, node in network.nodes.items():
            ax.text(*node.position, f" {nid}", fontsize=6, color="black")
        for pid in network.pipes:
            line = network.centreline(pid)
            mid = line[len(line) // 2] if len(line) > 2 else line.mean(axis=0)
            ax.text(*mid, pid, fontsize=6, color="tab:blue", ha="center")
    summary = network.summary()
    ax.set_title(title if title is not None else
                 f"{network.name}: {summary['nodes']} nodes, {summary['pipes']} pipes, "
                 f"{summary['total_length_m']:.3g} m", fontsize=10)
    if route or marks:
        ax.legend(loc="upper left", fontsize=7)
    return save_figure(fig, path, dpi=dpi)


def _marker(m: Sequence[str]) -> tuple[str, str, str]:
    if isinstance(m, str) or len(m) != 3:
        raise InvalidInputError("marker", m, "a (node_id, label, style) triple")
    node_id, label, style = m
    if style not in MARKER_STYLES:
        raise InvalidInputError("marker style", style, f"one of: {', '.join(MARKER_STYLES)}")
    return str(node_id), str(label), style


def _segments(network: PipeNetwork) -> tuple[np.ndarray, np.ndarray]:
    """(S, 2, 3) centreline segments of every pipe and (S,) the owning pipe index."""
    points, off = network.arrays.centrelines()
    m = len(off) - 1
    first = np.delete(np.arange(len(points) - 1), off[1:-1] - 1) if m else np.zeros(0, np.intp)
    owner = np.repeat(np.arange(m), np.diff(off) - 1)
    return np.stack((points[first], points[first + 1]), axis=1), owner


def _points_per_metre(ax: Any, centre: np.ndarray, ranges: np.ndarray, dpi: float) -> float:
    """Typographic points per metre on screen near the view's centre (the least foreshortened axis)."""
    from mpl_toolkits.mplot3d import proj3d

    def screen(p: np.ndarray) -> np.ndarray:
        x, y, _ = proj3d.proj_transform(p[0], p[1], p[2], ax.get_proj())
        return np.asarray(ax.transData.transform((x, y)))

    c = screen(centre)
    step = 0.1 * float(ranges.max())
    pixels = [np.linalg.norm(screen(centre + step * e) - c) for e in np.eye(3)]
    return float(np.max(pixels)) / step * 72.0 / dpi


__all__ = ["MARKER_STYLES", "MIN_LINEWIDTH", "plot_network"]
