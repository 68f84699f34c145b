"""`vineplan demo`: a short tour of the model on the bundled robot (no hardware needed)."""

from __future__ import annotations

import argparse
from pathlib import Path

from vineplan.cli.workspace import format_summary
from vineplan.robot import load_robot, robot_summary
from vineplan.workspace import plot_workspace, workspace_summary


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="tour of the robot model, workspace, IK and a planned route")
    p.add_argument("--out", metavar="DIR", default="out", help="folder for the pictures (default: out/)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"Robot: {robot.name} ({robot.source_path})")
    for name, value, source in robot_summary(robot):
        print(f"  {name:<22} {value:>12}   {source.split(':')[0]}")
    print()
    print(format_summary(workspace_summary(robot)))
    print(f"  picture                        : {plot_workspace(robot, out / 'workspace.png')}")
    return 0
