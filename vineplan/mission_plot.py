"""Mission pictures from a mission log: the route with the true and estimated tip paths,
and the supervisor's states and the body pressure over time. ``vineplan replay`` redraws
them from ``log.jsonl`` alone (the network is named in its meta line).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vineplan.errors import ModelFileError
from vineplan.supervisor import State


def route_polyline(network: Any, nodes: list[str], pipes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) points (m) along the route's centrelines and (K,) their arc length (m, the
    pipes' real lengths: a drawn centreline is stretched to its pipe's length)."""
    points = [np.asarray(network.nodes[nodes[0]].position, dtype=float)]
    arcs = [0.0]
    for i, pid in enumerate(pipes):
        line = np.asarray(network.centreline(pid), dtype=float)
        if network.pipes[pid].start != nodes[i]:
            line = line[::-1]
        seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
        real = network.pipes[pid].length
        scale = real / seg.sum() if real is not None and seg.sum() > 0 else 1.0
        base = arcs[-1]
        points.extend(line[1:])
        arcs.extend((base + np.cumsum(seg) * scale).tolist())
    return np.array(points), np.asarray(arcs, dtype=float)


def point_at(points: np.ndarray, arcs: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(N, 3) positions at arc lengths ``s`` (N,) m along a polyline from route_polyline."""
    s = np.clip(np.asarray(s, dtype=float), arcs[0], arcs[-1])
    return np.column_stack([np.interp(s, arcs, points[:, k]) for k in range(3)])


def _meta(records: list[dict[str, Any]]) -> dict[str, Any]:
    for r in records:
        if r["type"] == "meta":
            return r
    raise ModelFileError(None, "meta", "a mission log with a meta line (network, nodes, pipes)")


def plot_mission(records: list[dict[str, Any]], network: Any, out_dir: str | Path) -> list[Path]:
    """Write ``route.png`` and ``timeline.png`` to ``out_dir`` from a mission log's
    records; returns their paths."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = _meta(records)
    points, arcs = route_polyline(network, list(meta["nodes"]), list(meta["pipes"]))
    tele = [r for r in records if r["type"] == "telemetry" and r.get("released_length_m") is not None]
    truth = [r for r in records if r["type"] == "truth" and r.get("tip_position") is not None]
    released0 = tele[0]["released_length_m"] if tele else 0.0
    est = point_at(points, arcs, [(r["released_length_m"] - released0) / 2.0 for r in tele]) \
        if tele else np.zeros((0, 3))

    fig = Figure(figsize=(7.0, 6.0), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    for pid in network.pipes:
        line = np.asarray(network.centreline(pid))
        ax.plot(line[:, 0], line[:, 1], line[:, 2], color="0.8", lw=3)
    ax.plot(points[:, 0], points[:, 1], points[:, 2], color="tab:blue", lw=1.5, label="planned route")
    if truth:
        tp = np.array([r["tip_position"] for r in truth], dtype=float)
        ax.plot(tp[:, 0], tp[:, 1], tp[:, 2], color="tab:green", lw=2, label="true tip path")
    if len(est):
        ax.plot(est[:, 0], est[:, 1], est[:, 2], color="tab:orange", lw=1, ls="--",
                label="estimated tip path (odometry on the plan)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{meta.get('network', '')}: {meta.get('start', '')} -> {meta.get('goal', '')}")
    ax.legend(loc="upper left", fontsize=8)
    route_png = out / "route.png"
    fig.savefig(route_png)

    order = [s.value for s in State]
    states = [r for r in records if r["type"] == "state"]
    fig = Figure(figsize=(8.0, 6.0), dpi=120)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    if states:
        t = [r["t"] for r in states]
        y = [order.index(r["name"]) for r in states]
        end = records[-1]["t"]
        ax1.step(t + [end], y + [y[-1]], where="post", color="tab:purple")
    ax1.set_yticks(range(len(order)))
    ax1.set_yticklabels(order, fontsize=7)
    ax1.set_title("supervisor state")
    if tele:
        ax2.plot([r["t"] for r in tele], [r["pressure_pa"] / 1e3 if r["pressure_pa"] is not None
                                           else np.nan for r in tele], color="tab:red", lw=1)
    sets = [r for r in records if r["type"] == "command" and r.get("command") == "SetPressure"]
    if sets:
        ax2.step([r["t"] for r in sets], [r["fields"]["pa"] / 1e3 for r in sets], where="post",
                 color="0.4", ls=":", label="set point")
        ax2.legend(fontsize=8)
    ax2.set_ylabel("body pressure (kPa)")
    ax2.set_xlabel("time (s, port clock)")
    timeline_png = out / "timeline.png"
    fig.savefig(timeline_png)
    return [route_png, timeline_png]


def summary_of(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The mission summary, the log's last ``summary`` event (without type, t, name)."""
    for r in reversed(records):
        if r["type"] == "event" and r.get("name") == "summary":
            return {k: v for k, v in r.items() if k not in ("type", "t", "name")}
    raise ModelFileError(None, "summary", "a mission log that ends with its summary event "
                                          "(the mission did not finish)")


__all__ = ["plot_mission", "point_at", "route_polyline", "summary_of"]
