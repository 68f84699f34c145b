"""`vineplan demo`: a dry tour of the whole chain on the bundled robot (no hardware needed).

Robot model -> steering workspace -> inverse kinematics at a junction -> the paper's
2D branching maze and anti-gravity branch planned end to end, with the IK spool angles
the supervisor would send at each junction. Pictures go to ``--out`` (default ``out/``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vineplan.cli.ik import format_solution
from vineplan.cli.plan import format_plan, plan_markers
from vineplan.cli.workspace import format_summary
from vineplan.ik import solve_ik
from vineplan.kinematics import MOTOR_NAMES
from vineplan.network.io import load_network
from vineplan.network.plot import plot_network
from vineplan.planner import plan_route
from vineplan.robot import load_robot, robot_summary
from vineplan.workspace import plot_workspace, workspace_summary

#: (bundled network, start, goal) planned by the demo: the paper's Sec. VII-B and VII-C set-ups
DEMO_ROUTES = (("maze2d", "IN", "GOAL"), ("antigravity", "IN", "UP_END"))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="dry tour: robot model, workspace, IK, planned routes with pictures")
    p.add_argument("--out", metavar="DIR", default="out", help="folder for the pictures (default: out/)")
    p.set_defaults(func=run)


def _heading(text: str) -> None:
    print()
    print(f"== {text}")


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    _heading(f"Robot model: {robot.name} ({robot.source_path})")
    for name, value, source in robot_summary(robot):
        print(f"  {name:<22} {value:>12}   {source.split(':')[0]}")

    _heading("Steering workspace")
    print(format_summary(workspace_summary(robot)))
    print(f"  picture                        : {plot_workspace(robot, out / 'workspace.png')}")

    _heading("Inverse kinematics: 30 deg right and 20 deg up, device horizontal")
    target = np.array([np.sin(np.radians(30)), np.sin(np.radians(20)), 1.0])
    print(format_solution(solve_ik(robot, target)))

    for name, start, goal in DEMO_ROUTES:
        network = load_network(name)
        _heading(f"Route through '{name}' ({network.description or 'bundled network'})")
        plan = plan_route(network, robot, start, goal)
        print(format_plan(plan))
        for d in plan.decisions:  # the commands the supervisor would send
            spools = ", ".join(f"{m} {np.degrees(a):+.1f}" for m, a in zip(MOTOR_NAMES, d.spool_angles or ()))
            print(f"  {d.junction:>8}: spool angles (deg) {spools}; IK {d.ik_status}")
        path = plot_network(network, out / f"plan_{name}.png", route_pipes=plan.pipes,
                            markers=plan_markers(plan), title=f"{name}: {start} -> {goal}")
        print(f"  picture : {path}")
    return 0
