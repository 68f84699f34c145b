"""`vineplan demo`: the autonomous missions of the paper, dry-run (no hardware needed).

The main job: the 2D branching maze (Sec. VII-B) to its farthest feasible goal, planned,
then run by the supervisor through the virtual serial device and the real link code
(the simulator behind it, both ends on one x10 clock, hardware_io.clock); then the
anti-gravity branch (Sec. VII-C) with the paper's sequence (stop pressure, brace, steer
up, pressurise, release after the tip section passes: the plan braces the vented up
steer), the same way. Each mission's plan, log and
pictures go to a folder under ``--out`` (default ``out/demo``). ``--tour`` adds the
earlier tour (robot model, workspace, IK, planned routes with pictures) first.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vineplan.cli.ik import format_solution
from vineplan.cli.plan import format_plan, plan_markers
from vineplan.cli.workspace import format_summary
from vineplan.errors import OutputFileError
from vineplan.ik import solve_ik
from vineplan.kinematics import MOTOR_NAMES
from vineplan.network.io import load_network
from vineplan.network.plot import plot_network
from vineplan.planner import plan_route
from vineplan.robot import is_paper_device, load_robot, robot_summary
from vineplan.workspace import plot_workspace, workspace_summary

#: (bundled network, start, goal) planned by the demo: the paper's Sec. VII-B and VII-C set-ups
DEMO_ROUTES = (("maze2d", "IN", "GOAL"), ("antigravity", "IN", "UP_END"))


#: (bundled network, goal or None for the farthest feasible end point, mode) the demo flies
DEMO_MISSIONS = (("maze2d", None, "virtual"), ("antigravity", "UP_END", "virtual"))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the paper's autonomous missions, dry-run through the virtual "
                       "device: the maze, then the anti-gravity branch")
    p.add_argument("--out", metavar="DIR", default="out/demo",
                   help="folder for the missions' files (default: out/demo)")
    p.add_argument("--speed", type=float, default=10.0, metavar="X",
                   help="time scale of the virtual device (default: 10)")
    p.add_argument("--tour", action="store_true",
                   help="first the tour: robot model, workspace, IK, planned routes")
    p.set_defaults(func=run)


def _heading(text: str) -> None:
    print()
    print(f"== {text}")


def output_folder(path: str | Path) -> Path:
    """The demo's picture folder, created if missing; anything else is an OutputFileError."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutputFileError(out, "exists and is not a folder (expected a folder for the "
                              "pictures, or a name to create one)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFileError(out, f"cannot create the folder ({exc.strerror or exc})") from None
    return out


def describe_direction(v: np.ndarray) -> str:
    """What a frame-{2} direction (3,) is, in words: azimuth right of the device axis and
    elevation above its horizontal plane (deg), and the unit vector."""
    u = np.asarray(v, dtype=float) / np.linalg.norm(v)
    right = math.degrees(math.atan2(u[0], u[2]))
    up = math.degrees(math.asin(u[1]))
    return (f"{abs(right):.1f} deg {'right' if right >= 0 else 'left'} and {abs(up):.1f} deg "
            f"{'up' if up >= 0 else 'down'} (direction [{', '.join(f'{c:.3f}' for c in u)}])")


def run(args: argparse.Namespace) -> int:
    import time

    from vineplan.cli import mission

    out = output_folder(args.out)
    t0 = time.perf_counter()
    if args.tour:
        tour(args, out)
    failures = 0
    for name, goal, mode in DEMO_MISSIONS:
        folder = out / name
        _heading(f"Mission through '{name}' ({f'virtual serial device, x{args.speed:g}' if mode == 'virtual' else 'simulator in-process'})")
        margs = argparse.Namespace(
            network=name, start=None, goal=goal, sim=mode == "sim", virtual=mode == "virtual",
            port=None, inject=[], out=str(folder), json=False, seed=0, speed=args.speed,
            no_brace_grip=False, replan=False, robot=args.robot)
        failures += mission.run(margs) != 0
        print(f"  pictures in {folder}")
    print(f"\ndemo: {len(DEMO_MISSIONS) - failures} of {len(DEMO_MISSIONS)} missions reached "
          f"their goal; {time.perf_counter() - t0:.1f} s wall; files in {out}")
    return 1 if failures else 0


def tour(args: argparse.Namespace, out: Path) -> None:
    """The earlier dry tour: robot model, workspace, IK, planned routes with pictures."""
    robot = load_robot(args.robot)

    _heading(f"Robot model: {robot.name} ({robot.source_path})")
    for name, value, source in robot_summary(robot):
        print(f"  {name:<22} {value:>12}   {source.split(':')[0]}")

    _heading("Steering workspace")
    print(format_summary(workspace_summary(robot), paper=is_paper_device(robot)))
    print(f"  picture                        : {plot_workspace(robot, out / 'workspace.png')}")

    target = np.array([np.sin(np.radians(30)), np.sin(np.radians(20)), 1.0])
    _heading(f"Inverse kinematics: {describe_direction(target)}, device horizontal")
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
