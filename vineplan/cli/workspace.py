"""`vineplan workspace [--plot FILE.png] [--json]`: reachable workspace figures and picture."""

from __future__ import annotations

import argparse
import json
import math

from vineplan.robot import load_robot
from vineplan.workspace import plot_workspace, workspace_summary


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="print the steering workspace (max angles, radius) and draw it")
    p.add_argument("--plot", metavar="FILE.png", help="draw the workspace surface to a PNG file")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object (SI, rad)")
    p.set_defaults(func=run)


def format_summary(summary) -> str:
    deg = math.degrees
    return "\n".join([
        "Active steering workspace, frame {2} (device vertical, paper Sec. VI-A):",
        (f"  max steerable angle right/left : {deg(summary.max_steer_right):.1f} / "
         f"{deg(summary.max_steer_left):.1f} deg  (paper: 52.5 deg model, 56.0 deg measured)"),
        (f"  max steerable angle up         : {deg(summary.max_steer_up):.1f} deg (paper: 51.7 deg measured; "
         "down: passive only)"),
        f"  max angle off the device axis  : {deg(summary.max_off_axis):.1f} deg (the joint cone, any direction)",
        f"  sphere radius r_eff            : {summary.sphere_radius * 1e3:.1f} mm (paper: 88.3)",
        (f"  solid angle analytic / sampled : {summary.solid_angle_analytic:.4f} / "
         f"{summary.solid_angle_sampled:.4f} sr (half cone pi (1 - cos q) / reached by the "
         f"{summary.backend} IK, device vertical, {summary.samples} samples)"),
        f"  surface area                   : {summary.area_analytic * 1e6:.0f} mm^2",
    ])


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    summary = workspace_summary(robot)
    if args.json:
        print(json.dumps(summary.to_dict()))
    else:
        print(format_summary(summary))
    if args.plot:
        path = plot_workspace(robot, args.plot)
        if not args.json:
            print(f"  picture                        : {path}")
    return 0
