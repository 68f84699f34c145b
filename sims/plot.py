"""Pictures of a simulated run, from its recording (vineplan.recording's JSON lines).

:func:`plot_run` draws (a) the network in the plane of its two largest extents with the
true tip path, coloured by time, and the nodes the route passed; (b) the tip's arc length and the released
material against time; (c) the true joint angles and roll with the motors' activity and the brace;
(d) the body pressure, set point and faults. Matplotlib (a dependency) with the Agg
canvas: no display needed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.network import PipeNetwork
from vineplan.recording import read_recording


def plot_run(recording: str | Path, network: PipeNetwork, path: str | Path, *,
             title: str | None = None, dpi: int = 120) -> Path:
    """Write a PNG of the run in ``recording`` on ``network`` to ``path``; returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InvalidInputError("path", str(path), "a .png file name")
    truth: list[dict[str, Any]] = []
    tel: list[dict[str, Any]] = []
    set_points: list[tuple[float, float]] = [(0.0, 0.0)]
    for r in read_recording(recording):
        if r["type"] == "truth":
            truth.append(r)
        elif r["type"] == "telemetry":
            tel.append(r)
        elif r["type"] == "command" and r["command"] == "SetPressure":
            set_points.append((r["t"], r["fields"]["pa"]))
    if not truth:
        raise InvalidInputError("recording", str(recording), "a recording with truth lines")
    fig = Figure(figsize=(11.0, 7.5), dpi=dpi)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.1, 1.0))
    ax_map = fig.add_subplot(grid[:, 0])
    t = np.array([r["t"] for r in truth])
    pos = np.array([r["tip_position"] for r in truth])
    # the view: the plane of the network's two largest extents (top view for a flat maze,
    # side view for the anti-gravity branch)
    lo, hi = network.bounds
    i, j = sorted(np.argsort(hi - lo)[-2:])
    names = "xyz"
    for pid in network.pipes:
        line = network.centreline(pid)
        ax_map.plot(line[:, i], line[:, j], color="0.75",
                    linewidth=max(1.0, network.pipes[pid].diameter * 60), solid_capstyle="round",
                    zorder=1)
    sc = ax_map.scatter(pos[:, i], pos[:, j], c=t, s=4, cmap="viridis", zorder=3)
    fig.colorbar(sc, ax=ax_map, label="time (s)", shrink=0.6)
    route = truth[-1]["route"]
    nodes = {network.pipes[p].start for p in route} | {network.pipes[p].end for p in route}
    for nid in nodes:
        p = network.nodes[nid].position
        ax_map.annotate(nid, (p[i], p[j]), fontsize=7, color="0.3", xytext=(3, 3),
                        textcoords="offset points")
    ax_map.set_aspect("equal")
    ax_map.set_xlabel(f"{names[i]} (m)")
    ax_map.set_ylabel(f"{names[j]} (m)")
    ax_map.set_title(f"(a) true tip path, {names[i]}-{names[j]} plane")

    ax_arc = fig.add_subplot(grid[0, 1])
    ax_arc.plot(t, [r["arc_m"] for r in truth], label="tip arc (truth)")
    tt = np.array([r["t"] for r in tel]) if tel else np.zeros(0)
    if tel:
        ax_arc.plot(tt, [r["released_length_m"] for r in tel], label="released (encoder)",
                    linestyle="--")
    ax_arc.set_ylabel("m")
    ax_arc.legend(fontsize=7, loc="upper left")
    ax_arc.set_title("(b) growth")

    ax_j = fig.add_subplot(grid[1, 1], sharex=ax_arc)
    for key, label in (("theta", "theta (down +)"), ("beta", "beta (right +)"), ("roll", "roll")):
        ax_j.plot(t, [math.degrees(r[key]) for r in truth], label=label)
    if tel:
        for i, name in enumerate(("right", "left", "up")):
            on = np.array([r["motors"][i]["running"] for r in tel], dtype=float)
            if on.any():
                ax_j.fill_between(tt, -60 - 8 * i, -60 - 8 * i + 6 * on, step="post",
                                  alpha=0.5, label=f"motor {name}")
        braced = np.array([r["brace"] == "extended" for r in tel], dtype=float)
        if braced.any():
            ax_j.fill_between(tt, -90, -84 + 0 * braced, where=braced > 0, step="post",
                              color="0.4", alpha=0.5, label="brace extended")
    ax_j.set_ylabel("deg")
    ax_j.legend(fontsize=7, loc="upper left", ncol=2)
    ax_j.set_title("(c) joint angles and roll (truth), motors running")

    ax_p = fig.add_subplot(grid[2, 1], sharex=ax_arc)
    if tel:
        ax_p.plot(tt, [r["pressure_pa"] / 1e3 for r in tel], label="pressure (sensor)")
        faults = [r["t"] for r in tel if r["faults"]]
        if faults:
            ax_p.scatter(faults, np.zeros(len(faults)), marker="|", color="red", s=20,
                         label="a fault flag")
    sp_t = [p[0] for p in set_points] + [t[-1]]
    sp_v = [p[1] / 1e3 for p in set_points] + [set_points[-1][1] / 1e3]
    ax_p.step(sp_t, sp_v, where="post", linestyle=":", label="set point")
    ax_p.set_xlabel("time (s)")
    ax_p.set_ylabel("kPa")
    ax_p.legend(fontsize=7, loc="upper left")
    ax_p.set_title("(d) body pressure")
    fig.suptitle(title or f"{network.name}: simulated run")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
