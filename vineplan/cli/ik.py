"""`vineplan ik X Y Z [--gravity GX GY GZ] [--payload KG] [--backend ipopt|fast] [--json]`."""

from __future__ import annotations

import argparse
import json
import math

from vineplan.ik import BACKENDS, IKSolution, solve_ik
from vineplan.kinematics import MOTOR_NAMES
from vineplan.robot import load_robot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ik", help="spool angles and tendon tensions for a tip direction (frame {2})")
    # three positionals, not nargs=3 with a tuple metavar: argparse's help crashes on that
    for axis, meaning in (("x", "right"), ("y", "up"), ("z", "forward")):
        p.add_argument(axis, type=float, metavar=axis.upper(),
                       help=f"wanted tip direction in frame {{2}}, {meaning} component (any length)")
    p.add_argument("--gravity", nargs=3, type=float, metavar=("GX", "GY", "GZ"), default=None,
                   help="gravity in frame {2}, m/s^2 (default: device horizontal, 0 -9.81 0)")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG", help="extra tip mass, kg")
    p.add_argument("--backend", choices=BACKENDS, default="ipopt", help="solver (default: ipopt)")
    p.add_argument("--json", action="store_true", help="print the solution as one JSON object (SI, rad; "
                   "solve_time of a warm call, first_call_time of the first, which builds the solver)")
    p.set_defaults(func=run)


def format_solution(sol: IKSolution, first_call_s: float | None = None) -> str:
    """Human-readable lines; ``first_call_s`` (s): the time of the first call, which built
    (fast: compiled or loaded) the solver, when ``sol`` is a second, warm call."""
    deg = math.degrees
    lines = [
        (f"IK ({sol.backend}): {'reachable' if sol.reachable else 'NOT reachable'}, "
        f"error {deg(sol.error):.3g} deg, status {sol.status}"),
        f"  joint angles theta / beta : {deg(sol.theta):.4f} / {deg(sol.beta):.4f} deg",
        f"  achieved direction        : [{', '.join(f'{v:.6f}' for v in sol.direction)}]",
        f"  limiting                  : {', '.join(sol.limiting) or 'none'}",
        "  motor    spool (deg)   tension (N)   torque (N*mm)",
    ]
    for name, phi, f, tau in zip(MOTOR_NAMES, sol.spool_angles, sol.tendon_tensions,
                                 sol.motor_torques, strict=True):
        lines.append(f"  {name:<6} {deg(phi):>12.3f} {f:>13.4f} {tau * 1e3:>15.4f}")
    if first_call_s is None:
        lines.append(f"  solve time                : {sol.solve_time * 1e3:.3f} ms "
                     "(first call: includes building the solver)")
    else:
        lines.append(f"  solve time                : {sol.solve_time * 1e3:.3f} ms (a second call; "
                     f"the first, building the solver, took {first_call_s * 1e3:.1f} ms)")
    return "\n".join(lines)


def run(args: argparse.Namespace, robot=None) -> int:
    robot = load_robot(args.robot) if robot is None else robot

    def solve() -> IKSolution:
        return solve_ik(robot, [args.x, args.y, args.z], gravity=args.gravity,
                        payload=args.payload, backend=args.backend)

    first = solve()  # builds the solver (the fast backend compiles C the first time)
    sol = solve()    # the same call again, on the built solver: the time a caller sees
    if args.json:
        print(json.dumps({**sol.to_dict(), "first_call_time": first.solve_time}))
    else:
        print(format_solution(sol, first_call_s=first.solve_time))
    return 0
