"""`vineplan plan NETWORK --start ID --goal ID [--cost default|length] [--json] [--plot FILE]`.

Plans the exact cheapest feasible route (:func:`vineplan.plan_route`) and prints the
decisions the robot must take at each junction (or one JSON object with ``--json``).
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
        lines.append(f"  {d.junction:>8} at {d.distance_m:8.3f} m: {d.from_pipe} -> {d.to_pipe}, "
                     f"turn {d.turn_deg:.1f} deg, {d.kind} steer to ({x:+.3f}, {y:+.3f}, {z:+.3f})"
                     f"{', BRACE' if d.brace else ''}, {d.growth_pressure_pa / 1e3:.3g} kPa")
    lines.append(f"  planner : {plan.planner_name}, {plan.time_s:.4f} s")
    return "\n".join(lines)


def plan_markers(plan: Any) -> list[tuple[str, str, str]]:
    """Markers for :func:`vineplan.network.plot.plot_network`: start, goal, steer/brace junctions."""
    marks = [(plan.start, "start", "start"), (plan.goal, "goal", "goal")]
    for d in plan.decisions:
        marks.append((d.junction, f"{d.turn_deg:.0f} deg", "brace" if d.brace else "steer"))
    return marks


def run(args: argparse.Namespace, network: Any = None, robot: Any = None) -> int:
    """Run the command; ``network`` and ``robot`` may be injected."""
    if args.plot:
        picture_path(args.plot)  # a bad picture name fails before the planning, not after
    robot = load_robot(getattr(args, "robot", None)) if robot is None else robot
    network = load_network(args.network) if network is None else network
    if len(network.pipes) >= LARGE_NETWORK_PIPES:
        _log.info("planning %s -> %s on %d pipes (%s)...", args.start, args.goal,
                  len(network.pipes), network.name)
    plan = plan_route(network, robot, args.start, args.goal, cost=args.cost)
    picture = None
    if args.plot:
        from vineplan.network.plot import plot_network

        picture = str(plot_network(network, args.plot, route_pipes=plan.pipes,
                                   markers=plan_markers(plan),
                                   title=f"{network.name}: {plan.start} -> {plan.goal}"))
    if args.json:
        print(json.dumps({**plan.to_json(), **({"plot": picture} if picture else {})}))
    else:
        print(format_plan(plan))
        if picture:
            print(f"  picture : {picture}")
    return 0
