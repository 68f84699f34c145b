"""`vineplan plan NETWORK --start ID --goal ID [--cost default|length] [--json] [--out PLAN.json]
[--explain] [--xy-scale S] [--plot FILE]`.

Plans the exact cheapest feasible route (:func:`vineplan.plan_route`) and prints the
decisions the robot must take at each change of heading (or one JSON object with
``--json``); ``--out`` writes the plan file the supervisor executes; ``--explain`` lists,
when no route exists, the blocking reason of each candidate branch at the junctions
nearest the goal.
NETWORK is a network file or a bundled network name; ``--robot NAME|FILE.yaml`` picks
the robot model; ``--plot`` takes a .png, .svg or .pdf name.
"""

from __future__ import annotations

import argparse
import json
import logging
from typing import Any

from vineplan.network.io import bundled_networks, load_network
from vineplan.pictures import PICTURE_FORMATS, picture_path
from vineplan.planner import COSTS, plan_route
from vineplan.robot import load_robot

#: networks with this many pipes or more get a progress line before planning (may take s)
LARGE_NETWORK_PIPES = 1000
_log = logging.getLogger(__name__)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="plan the branch sequence from one node to another")
    p.add_argument("network", metavar="NETWORK",
                   help=f"network file (.yaml, .yml, .json, .inp) or bundled name ({', '.join(bundled_networks())})")
    p.add_argument("--start", required=True, metavar="ID", help="start node id (as in the file)")
    p.add_argument("--goal", required=True, metavar="ID", help="goal node id (as in the file)")
    p.add_argument("--cost", default="default", metavar="|".join(COSTS),
                   help="route cost: default (length + steer, brace and tension penalties) or length")
    p.add_argument("--json", action="store_true", help="print the plan as one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="draw the network with the route to a picture "
                   f"({', '.join(PICTURE_FORMATS)}, by extension)")
    p.add_argument("--out", metavar="PLAN.json", help="write the plan file (JSON, plan.schema.json)")
    p.add_argument("--explain", action="store_true",
                   help="if no route exists, list each candidate branch's blocking reason at the "
                   "junctions nearest the goal")
    p.add_argument("--xy-scale", metavar="S", default=None,
                   help="EPANET only: metres per drawing unit of the coordinates, or 'auto' "
                   "(default: drawn lengths match real ones)")
    p.add_argument("--no-check-lengths", action="store_true",
                   help="EPANET only: accept pipes shorter than their ends' elevation difference")
    p.set_defaults(func=run)


def format_plan(plan: Any) -> str:
    """Human-readable lines of a :class:`~vineplan.plan.BranchPlan`."""
    lines = [
        (f"Route {plan.start} -> {plan.goal} ({plan.cost_name} cost {plan.cost:.6g}): "
        f"{plan.length_m:.6g} m, {len(plan.pipes)} pipes, {len(plan.decisions)} decisions, "
        f"{plan.braces} braces"),
        f"  pipes   : {' '.join(plan.pipes)}",
        (f"  growth  : tail tension {plan.tail_tension_n:.3g} N, pressure "
        f"{plan.growth_pressure_pa / 1e3:.3g} kPa at the goal"),
    ]
    for d in plan.decisions:
        x, y, z = d.tip_direction
        visit = f" (visit {d.visit})" if d.visit > 1 else ""
        bend = f" (bend radius {d.bend_radius_m * 1e3:.0f} mm)" if d.bend_radius_m > 0 else " (sharp)"
        if not d.steered:
            lines.append(f"  {d.junction:>8} at {d.distance_m:8.3f} m: {d.from_pipe} -> {d.to_pipe}, "
                         f"turn {d.turn_deg:.1f} deg{bend}, passive{visit}, "
                         f"{d.growth_pressure_pa / 1e3:.3g} kPa")
            continue
        lines.append(f"  {d.junction:>8} at {d.distance_m:8.3f} m: {d.from_pipe} -> {d.to_pipe}, "
                     f"turn {d.turn_deg:.1f} deg{bend}, {d.kind} steer to ({x:+.3f}, {y:+.3f}, {z:+.3f})"
                     f"{', BRACE' if d.brace else ''}{visit}, {d.growth_pressure_pa / 1e3:.3g} kPa")
    lines.append(f"  planner : {plan.planner_name}, {plan.time_s:.4f} s")
    return "\n".join(lines)


def plan_markers(plan: Any) -> list[tuple[str, str, str]]:
    """Markers for :func:`vineplan.network.plot.plot_network`: start, goal, steer/brace junctions."""
    marks = [(plan.start, "start", "start"), (plan.goal, "goal", "goal")]
    for d in plan.steers:
        marks.append((d.junction, f"{d.turn_deg:.0f} deg", "brace" if d.brace else "steer"))
    return marks


def run(args: argparse.Namespace, network: Any = None, robot: Any = None) -> int:
    """Run the command; ``network`` and ``robot`` may be injected."""
    from vineplan.cli.network import parse_xy_scale
    from vineplan.errors import InfeasibleRouteError

    if args.plot:
        picture_path(args.plot)  # a bad picture name fails before the planning, not after
    robot = load_robot(getattr(args, "robot", None)) if robot is None else robot
    if network is None:
        options: dict[str, Any] = {}
        if getattr(args, "xy_scale", None) is not None:
            options["xy_scale"] = parse_xy_scale(args.xy_scale)
        if getattr(args, "no_check_lengths", False):
            options["check_lengths"] = False
        network = load_network(args.network, **options)
    if len(network.pipes) >= LARGE_NETWORK_PIPES:
        _log.info("planning %s -> %s on %d pipes (%s)...", args.start, args.goal,
                  len(network.pipes), network.name)
    try:
        plan = plan_route(network, robot, args.start, args.goal, cost=args.cost)
    except InfeasibleRouteError:
        if getattr(args, "explain", False):
            from vineplan.planner import explain_route

            print(f"No route {args.start} -> {args.goal}; candidate branches at the junctions "
                  "nearest the goal:")
            for node, branch, why in explain_route(network, robot, args.start, args.goal,
                                                   cost=args.cost):
                print(f"  {node}: {branch}: {why}")
        raise
    picture = None
    if args.plot:
        from vineplan.network.plot import plot_network

        picture = str(plot_network(network, args.plot, route_pipes=plan.pipes,
                                   markers=plan_markers(plan),
                                   title=f"{network.name}: {plan.start} -> {plan.goal}"))
    written = str(plan.save(args.out)) if getattr(args, "out", None) else None
    if args.json:
        extra = {**({"plot": picture} if picture else {}), **({"plan_file": written} if written else {})}
        print(json.dumps({**plan.to_dict(), **extra}))
    else:
        print(format_plan(plan))
        if getattr(network, "xy_scale", None) is not None:
            print(f"  xy scale: {network.xy_scale:.6g} m per drawing unit of [COORDINATES]")
        if picture:
            print(f"  picture : {picture}")
        if written:
            print(f"  plan    : {written}")
    return 0
