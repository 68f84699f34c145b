"""Which results move, and by how much, when an estimated robot parameter is off by +-50 %.

Every parameter of a robot file whose provenance is an estimate (or calibrated: fitted
to a paper measurement) is scaled in turn by each factor (default 0.5 and 1.5) with
:func:`vineplan.robot.rederive`, so that derived parameters follow their inputs (h and
L2 follow the container radius r). For each variant this module recomputes the
model's predictions (:func:`figures`: maximum steerable angles, blocked force, free-tip
wall force, payload limit, passive droop (:func:`vineplan.transitions.passive_droop`,
the planner's), roll of a 45 deg side steer) and plans the
bundled networks (:data:`ROUTES`, with :func:`vineplan.planner.plan_route`: feasible or
not, cost, braces). A variant that breaks a model-file check (say the containers no
longer fit the shell) is reported as invalid with the reason, not computed.

Deterministic: no result depends on the clock (the planner's own budgets aside, see
docs/planner.md); the CLI reports the wall time separately.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vineplan import statics
from vineplan.errors import InfeasibleRouteError, InvalidInputError, ModelFileError, VineplanError
from vineplan.robot import Robot, check_robot, rederive

#: the bundled networks and the route planned through each: (network, start, goal)
ROUTES: tuple[tuple[str, str, str], ...] = (
    ("maze2d", "IN", "GOAL"),
    ("antigravity", "IN", "UP_END"),
    ("lab3d", "IN", "OUT"),
    ("burrow", "ENTRY", "DEAD_END"),
)

#: the default scale factors (-50 %, +50 %)
FACTORS = (0.5, 1.5)

#: figure name -> (display scale, display unit, description); SI values inside
FIGURES: dict[str, tuple[float, str, str]] = {
    "max_steer_right": (180 / math.pi, "deg", "max steerable angle right, device vertical"),
    "max_steer_left": (180 / math.pi, "deg", "max steerable angle left, device vertical"),
    "max_steer_up": (180 / math.pi, "deg", "max steerable angle up, device vertical"),
    "blocked_force_z": (1.0, "N", "blocked-force test, axial (z)"),
    "blocked_force_lateral": (1.0, "N", "blocked-force test, lateral |(x, y)|"),
    "free_tip_wall_force": (1.0, "N", "free tip's lateral push on a wall at stall"),
    "payload_limit": (1e3, "g", "payload the up tendon holds, device horizontal"),
    "passive_droop": (180 / math.pi, "deg", "passive droop, device horizontal"),
    "roll_side_45": (180 / math.pi, "deg", "roll of the unbraced body, 45 deg right steer"),
}

#: a figure that changes by more than this fraction of its base value "moves"
MOVE_THRESHOLD = 0.01


def estimated_parameters(robot: Robot) -> list[str]:
    """Names (dataclass fields) whose provenance is an estimate or a calibration, file order."""
    return [name for name, source in robot.provenance.items()
            if source.split(":")[0].split()[0] in ("estimate", "calibrated")]


def figures(robot: Robot) -> dict[str, float]:
    """The model's predictions for one robot, SI units and radians (keys of :data:`FIGURES`)."""
    from vineplan.transitions import passive_droop

    steer = statics.max_steerable_angles(robot)
    blocked = statics.blocked_force_experiment(robot, 0)
    roll = statics.roll_equilibrium(robot, 0.0, math.radians(45.0))
    return {
        "max_steer_right": steer["right"].angle,
        "max_steer_left": steer["left"].angle,
        "max_steer_up": steer["up"].angle,
        "blocked_force_z": float(blocked.force[2]),
        "blocked_force_lateral": float(math.hypot(blocked.force[0], blocked.force[1])),
        "free_tip_wall_force": statics.free_tip_wall_force(robot, 0),
        "payload_limit": statics.payload_limit(robot),
        "passive_droop": passive_droop(robot, np.array([1.0, 0.0, 0.0])),  # level heading
        "roll_side_45": float(roll.roll),
    }


@dataclass(frozen=True)
class PlanOutcome:
    """One planned route: ``feasible``; ``cost`` (the planner's default cost) and ``braces``
    (junctions braced) when feasible, else None; ``reason`` why not (empty when feasible)."""

    feasible: bool
    cost: float | None
    braces: int | None
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"feasible": self.feasible, "cost": self.cost, "braces": self.braces, "reason": self.reason}


@dataclass(frozen=True)
class Outcome:
    """Results for one robot: ``figures`` (SI, :data:`FIGURES`) and ``plans`` by network;
    ``invalid`` the model-file error when the variant is not a consistent robot."""

    figures: dict[str, float] = field(default_factory=dict)
    plans: dict[str, PlanOutcome] = field(default_factory=dict)
    invalid: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"figures": dict(self.figures), "plans": {k: v.to_dict() for k, v in self.plans.items()},
                "invalid": self.invalid}


@dataclass(frozen=True)
class Variation:
    """One parameter scaled by ``factor``: ``value`` (SI) against ``base_value``."""

    parameter: str
    factor: float
    value: float
    base_value: float
    outcome: Outcome

    def moved(self, base: Outcome) -> list[str]:
        """Figures that moved by more than :data:`MOVE_THRESHOLD` and networks whose plan changed."""
        if self.outcome.invalid:
            return []
        out = [k for k, v in self.outcome.figures.items()
               if abs(v - base.figures[k]) > MOVE_THRESHOLD * max(abs(base.figures[k]), 1e-9)]
        out += [k for k, p in self.outcome.plans.items() if _plan_changed(p, base.plans.get(k))]
        return out

    def to_dict(self, base: Outcome) -> dict[str, Any]:
        return {"parameter": self.parameter, "factor": self.factor, "value": self.value,
                "base_value": self.base_value, "moved": self.moved(base), **self.outcome.to_dict()}


@dataclass(frozen=True)
class SensitivityReport:
    """The base robot's :class:`Outcome` and one :class:`Variation` per (parameter, factor)."""

    robot_name: str
    base: Outcome
    variations: tuple[Variation, ...]
    routes: tuple[tuple[str, str, str], ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, SI units and radians (figure keys of :data:`FIGURES`)."""
        return {"robot": self.robot_name, "routes": [list(r) for r in self.routes],
                "base": self.base.to_dict(), "variations": [v.to_dict(self.base) for v in self.variations]}


def _plan_changed(p: PlanOutcome, q: PlanOutcome | None) -> bool:
    if q is None or p.feasible != q.feasible or p.braces != q.braces:
        return True
    return p.cost is not None and q.cost is not None and abs(p.cost - q.cost) > 1e-9 * max(1.0, abs(q.cost))


def plan_outcomes(robot: Robot, networks: dict[str, Any],
                  routes: Sequence[tuple[str, str, str]] = ROUTES) -> dict[str, PlanOutcome]:
    """Plan each route (``networks`` maps a name to its loaded network); infeasible is an outcome."""
    from vineplan.planner import plan_route

    out: dict[str, PlanOutcome] = {}
    for name, start, goal in routes:
        try:
            plan = plan_route(networks[name], robot, start, goal, check_ik=False)
        except InfeasibleRouteError as exc:
            out[name] = PlanOutcome(False, None, None, str(exc))
        else:
            out[name] = PlanOutcome(True, float(plan.cost), int(plan.braces))
    return out


def outcome(robot: Robot, networks: dict[str, Any] | None = None,
            routes: Sequence[tuple[str, str, str]] = ROUTES) -> Outcome:
    """:func:`figures` and, with ``networks``, :func:`plan_outcomes` for one robot."""
    try:
        check_robot(robot, robot.source_path)
    except ModelFileError as exc:
        return Outcome(invalid=str(exc))
    plans = plan_outcomes(robot, networks, routes) if networks is not None else {}
    return Outcome(figures(robot), plans)


def sensitivity(robot: Robot, *, parameters: Iterable[str] | None = None,
                factors: Sequence[float] = FACTORS, plans: bool = True,
                routes: Sequence[tuple[str, str, str]] = ROUTES) -> SensitivityReport:
    """Vary each estimated parameter (or those named) by each factor and recompute everything.

    ``parameters`` : dataclass field names (default :func:`estimated_parameters`);
    ``factors`` : positive scale factors (default 0.5 and 1.5); ``plans`` : also plan
    the bundled ``routes`` (the slow part). Raises InvalidInputError for an unknown
    parameter or a factor <= 0.
    """
    names = estimated_parameters(robot) if parameters is None else list(parameters)
    known = set(robot.provenance)
    for name in names:
        if name not in known:
            raise InvalidInputError("parameter", name, f"one of: {', '.join(sorted(known))}")
    for f in factors:
        if not (isinstance(f, int | float) and math.isfinite(f) and f > 0):
            raise InvalidInputError("factor", f, "a finite scale factor > 0")
    networks = None
    if plans:
        from vineplan.network import load_network

        networks = {name: load_network(name) for name, _, _ in routes}
    base = outcome(robot, networks, routes)
    if base.invalid:
        raise VineplanError(f"the base robot is not consistent: {base.invalid}")
    rows = []
    for name in names:
        value = getattr(robot, name)
        for f in factors:
            variant = rederive(robot, **{name: value * f})
            rows.append(Variation(name, float(f), value * f, value, outcome(variant, networks, routes)))
    return SensitivityReport(robot.name, base, tuple(rows), tuple(tuple(r) for r in routes))


__all__ = [
    "FACTORS",
    "FIGURES",
    "MOVE_THRESHOLD",
    "ROUTES",
    "Outcome",
    "PlanOutcome",
    "SensitivityReport",
    "Variation",
    "estimated_parameters",
    "figures",
    "outcome",
    "plan_outcomes",
    "sensitivity",
]
