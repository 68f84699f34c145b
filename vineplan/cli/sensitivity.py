"""`vineplan sensitivity [--json] [--no-plans] [--parameter NAME]... [--factor F]...`.

Which results move when each estimated robot parameter is off by -50 % / +50 %
(:mod:`vineplan.sensitivity`): one row per (parameter, factor), the figures in display
units and the plans of the bundled networks; cells that moved are starred.
"""

from __future__ import annotations

import argparse
import json
import time

from vineplan.robot import load_robot
from vineplan.sensitivity import FACTORS, FIGURES, SensitivityReport, sensitivity

#: figure -> column header and format, in display units
_COLUMNS = (
    ("max_steer_right", "steer R", "{:.1f}"),
    ("max_steer_up", "steer U", "{:.1f}"),
    ("blocked_force_z", "block z", "{:.2f}"),
    ("blocked_force_lateral", "block xy", "{:.2f}"),
    ("free_tip_wall_force", "wall", "{:.2f}"),
    ("payload_limit", "payload", "{:.1f}"),
    ("passive_droop", "droop", "{:.1f}"),
    ("roll_side_45", "roll 45", "{:.2f}"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sensitivity",
                       help="how the predictions and plans move when each estimated parameter is off by +-50 %%")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object (SI, rad)")
    p.add_argument("--no-plans", action="store_true", help="skip planning the bundled networks (faster)")
    p.add_argument("--parameter", action="append", metavar="NAME",
                   help="vary only this parameter (repeatable; default: every estimate)")
    p.add_argument("--factor", action="append", type=float, metavar="F",
                   help=f"scale factor (repeatable; default: {', '.join(f'{f:g}' for f in FACTORS)})")
    p.set_defaults(func=run)


def _cell(value: float | None, base: float | None, fmt: str, scale: float) -> str:
    if value is None:
        return "-"
    text = fmt.format(value * scale)
    moved = base is not None and text != fmt.format(base * scale)
    return text + ("*" if moved else "")


def _plan_cell(plan, base) -> str:
    if plan is None:
        return "-"
    text = f"{plan.cost:.3f} b{plan.braces}" if plan.feasible else "infeasible"
    if base is not None:
        same = base.feasible == plan.feasible and base.braces == plan.braces and (
            not plan.feasible or f"{base.cost:.3f}" == f"{plan.cost:.3f}")
        text += "" if same else "*"
    return text


def format_report(report: SensitivityReport) -> str:
    """The report as a text table (display units; * marks a value that moved)."""
    networks = [name for name, _, _ in report.routes if name in report.base.plans]
    head = ["parameter", "factor"] + [h for _, h, _ in _COLUMNS] + networks
    rows = [head]

    def row(label: str, factor: str, out, base) -> list[str]:
        if out.invalid:
            return [label, factor, "invalid: " + out.invalid.split(": ", 1)[-1]]
        cells = [label, factor]
        for key, _, fmt in _COLUMNS:
            scale = FIGURES[key][0]
            cells.append(_cell(out.figures.get(key), None if base is None else base.figures.get(key), fmt, scale))
        for name in networks:
            cells.append(_plan_cell(out.plans.get(name), None if base is None else base.plans.get(name)))
        return cells

    rows.append(row("(base)", "1", report.base, None))
    for v in report.variations:
        rows.append(row(v.parameter, f"{v.factor:g}", v.outcome, report.base))
    widths = [max(len(r[i]) for r in rows if len(r) > i and not r[2].startswith("invalid")) if i != 2 else 0
              for i in range(len(head))]
    widths[2] = max(len(r[2]) for r in rows if not r[2].startswith("invalid"))
    lines = []
    for r in rows:
        if len(r) == 3:
            lines.append(f"{r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]}")
        else:
            lines.append("  ".join(c.rjust(w) if i > 1 else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))))
    units = ", ".join(f"{h} {FIGURES[k][1]}" for k, h, _ in _COLUMNS)
    lines += ["", f"Units: {units}. Plans: cost (planner default) and b<braces>. * moved from the base.",
              "steer L equals steer R (mirror symmetry); the figures are defined in docs/robot_model.md."]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    start = time.perf_counter()
    report = sensitivity(robot, parameters=args.parameter, factors=tuple(args.factor or FACTORS),
                         plans=not args.no_plans)
    elapsed = time.perf_counter() - start
    if args.json:
        print(json.dumps(report.to_dict()))
    else:
        print(f"Sensitivity of {report.robot_name}: each estimated parameter scaled in turn")
        print(format_report(report))
        print(f"({len(report.variations)} variants in {elapsed:.1f} s)")
    return 0
