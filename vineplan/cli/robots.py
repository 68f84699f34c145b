"""`vineplan robots [--json]`: the bundled robot models, by the name `--robot` accepts."""

from __future__ import annotations

import argparse
import json

from vineplan.robot import bundled_robot_path, bundled_robots, load_robot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the bundled robot models (names for --robot)")
    p.add_argument("--json", action="store_true", help="print the list as one JSON array")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rows = []
    for name in bundled_robots():
        robot = load_robot(name)
        rows.append({"name": name, "model": robot.name, "description": robot.description.strip(),
                     "path": str(bundled_robot_path(name)),
                     "r_eff_m": robot.r_eff, "tail_length_m": robot.tail_length})
    if args.json:
        print(json.dumps(rows))
        return 0
    print("Bundled robot models (use the name with --robot):")
    for row in rows:
        print(f"  {row['name']:<12} {row['model']}: r_eff {row['r_eff_m'] * 1e3:.1f} mm, "
              f"tail {row['tail_length_m']:.6g} m")
        if row["description"]:
            print(f"  {'':<12} {' '.join(row['description'].split())}")
        print(f"  {'':<12} {row['path']}")
    return 0
