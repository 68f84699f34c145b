"""Draw docs/figures/tendon_geometry.png: the joint cone and the tendon paths.

Run: ``python docs/figures/tendon_geometry.py``. Left: the soft joint in a right turn
by q (x-z plane): segment 2's face at z = -h with the guide holes, the tip container's
face rotated about the joint centre, each tendon straight from hole to anchor; the rims
touch at q_max = 2 atan(h/r). Right: spool angles of the three tendons over a right
turn, from vineplan.kinematics.spool_angles, against the paper's map applied to every
tendon (the old model).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import vineplan
from vineplan import kinematics

HERE = Path(__file__).resolve().parent


def main() -> Path:
    robot = vineplan.load_robot()
    h, r, q_max = robot.h * 1e3, robot.r * 1e3, robot.joint_limit
    fig = Figure(figsize=(11, 4.6))
    FigureCanvasAgg(fig)
    ax, bx = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)

    q = math.radians(35.0)
    rot = np.array([[math.cos(q), math.sin(q)], [-math.sin(q), math.cos(q)]])  # R_y in (x, z)
    ax.plot([-r, r], [-h, -h], color="k", lw=3, label="segment 2's face (guide holes)")
    ax.fill_between([-r, r], [-h - 25, -h - 25], [-h, -h], color="0.85")
    face = np.array([[-r, h], [r, h]]) @ rot.T
    ax.plot(face[:, 0], face[:, 1], color="tab:blue", lw=3, label="tip container's face (anchors)")
    ax.plot([0, 60 * math.sin(q)], [0, 60 * math.cos(q)], color="tab:blue", ls="--", lw=1)
    ax.plot([0, 0], [0, 60], color="k", ls="--", lw=1)
    for sign, name, colour in ((1, "right (pulls)", "tab:red"), (-1, "left (pays out)", "tab:green")):
        hole, anchor = np.array([sign * r, -h]), rot @ np.array([sign * r, h])
        ax.plot(*zip(hole, anchor, strict=True), color=colour, lw=2, label=f"{name} tendon")
        ax.plot(*hole, "o", color=colour)
        ax.plot(*anchor, "s", color=colour)
    ax.plot(0, 0, "k+", ms=12)
    ax.annotate(f"q = {math.degrees(q):.0f} deg", (20, 30))
    ax.annotate(f"rims touch at q_max = 2 atan(h/r) = {math.degrees(q_max):.1f} deg", (-42, -h - 34))
    ax.set_aspect("equal")
    ax.set_xlim(-45, 55)
    ax.set_ylim(-h - 40, 62)
    ax.set_xlabel("x, right (mm)")
    ax.set_ylabel("z, forward (mm)")
    ax.set_title(f"Straight tendon paths through the bent joint (h = {h:.2f} mm, r = {r:.0f} mm)")
    ax.legend(loc="upper left", fontsize=8)

    beta = np.linspace(0.0, q_max, 200)
    spools = kinematics.spool_angles(robot, np.zeros_like(beta), beta)
    hh, rr, rm = robot.h, robot.r, robot.r_m
    old = np.array([hh - hh * np.cos(beta) + rr * np.sin(beta), hh - hh * np.cos(beta) - rr * np.sin(beta),
                    hh - hh * np.cos(beta)]) / rm
    deg = np.degrees(beta)
    for j, (name, colour) in enumerate(zip(kinematics.MOTOR_NAMES, ("tab:red", "tab:green", "tab:purple"),
                                           strict=True)):
        bx.plot(deg, spools[j], color=colour, lw=2, label=f"{name}: tendon path")
        bx.plot(deg, old[j], color=colour, lw=1, ls="--", label=f"{name}: paper's map on every tendon")
    bx.axhline(0.0, color="k", lw=0.5)
    bx.set_xlabel("right turn beta (deg), theta = 0")
    bx.set_ylabel("spool angle (rad), winding positive")
    bx.set_title("Spool angles in a right turn")
    bx.legend(fontsize=8)
    out = HERE / "tendon_geometry.png"
    fig.savefig(out, dpi=110, bbox_inches="tight")
    return out


if __name__ == "__main__":
    print(main())
