"""`vineplan workspace [--plot FILE] [--json]`: reachable workspace figures and picture.

The paper's figures are quoted next to ours only for the paper's device."""

from __future__ import annotations

import argparse
import json
import math

from vineplan.pictures import PICTURE_FORMATS, picture_path
from vineplan.robot import is_paper_device, load_robot
from vineplan.workspace import plot_workspace, workspace_summary


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="print the steering workspace (max angles, radius) and draw it")
    p.add_argument("--plot", metavar="FILE.png", help="draw the workspace surface to a picture "
                   f"({', '.join(PICTURE_FORMATS)}, by extension)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object (SI, rad)")
    p.set_defaults(func=run)


def format_summary(summary, paper: bool = True) -> str:
    """Human-readable lines; ``paper``: compare with the paper's figures (only for the
    paper's device, :func:`vineplan.robot.is_paper_device`)."""
    deg = math.degrees
    side = "  (paper: 52.5 deg model, 56.0 deg measured)" if paper else ""
    up = " (paper: 51.7 deg measured; " if paper else " ("
    radius = " (paper: 88.3)" if paper else ""
    return "\n".join([
        "Active steering workspace, frame {2} (device vertical, paper Sec. VI-A):",
        (f"  max steerable angle right/left : {deg(summary.max_steer_right):.1f} / "
         f"{deg(summary.max_steer_left):.1f} deg{side}"),
        f"  max steerable angle up         : {deg(summary.max_steer_up):.1f} deg{up}(down: passive only)",
        f"  max angle off the device axis  : {deg(summary.max_off_axis):.1f} deg (the joint cone, any direction)",
        f"  sphere radius r_eff            : {summary.sphere_radius * 1e3:.1f} mm{radius}",
        (f"  solid angle analytic / sampled : {summary.solid_angle_analytic:.4f} / "
         f"{summary.solid_angle_sampled:.4f} sr (half cone pi (1 - cos q) / reached by the "
         f"{summary.backend} IK, device vertical, {summary.samples} samples)"),
        f"  surface area                   : {summary.area_analytic * 1e6:.0f} mm^2",
    ])


def run(args: argparse.Namespace) -> int:
    if args.plot:
        picture_path(args.plot)
    robot = load_robot(args.robot)
    summary = workspace_summary(robot)
    if args.json:
        print(json.dumps(summary.to_dict()))
    else:
        print(format_summary(summary, paper=is_paper_device(robot)))
    if args.plot:
        path = plot_workspace(robot, args.plot)
        if not args.json:
            print(f"  picture                        : {path}")
    return 0
