"""The planner's result: a frozen branch plan the supervisor executes decision by decision.

``plan.decisions`` holds one :class:`Decision` per change of heading along the route (at
a node or at a vertex inside a pipe), passive passes included (``kind == "passive"``),
in route order; a junction passed twice has one entry per visit (``visit`` 1, 2, ...).
The plan file is the JSON of :meth:`BranchPlan.to_dict` (SI units and radians; fields
ending in ``_deg`` are for display only and ignored on reading), described by the JSON
Schema ``vineplan/schemas/plan.schema.json`` (:func:`plan_schema`) and in docs/planner.md.

>>> import math
>>> d = Decision("J2", "M2", "M3", 0.3, math.radians(45), (0.7071, 0.0, 0.7071), False, 1886.8)
>>> d.turn_deg, d.to_dict()["to_pipe"], Decision.from_dict(d.to_dict()) == d
(45.0, 'M3', True)
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from vineplan.errors import PlanFileError

#: the plan file's format name and version (``format`` / ``version`` keys)
PLAN_FORMAT = "vineplan-plan"
PLAN_VERSION = 1

Vec3 = tuple[float, float, float]


def _vec(value: Any) -> Vec3 | None:
    return None if value is None else tuple(float(v) for v in value)  # type: ignore[return-value]


@dataclass(frozen=True)
class Decision:
    """What the robot does at one change of heading of the route.

    Arc lengths (m) are measured along the route's real length from the start node, for
    the device's tip end (what the supervisor tracks from the released length):
    ``distance_m`` where the node (or vertex) is; ``steer_start_m`` where to slow down
    and start steering (the tip end reaches the near edge of the junction, half the
    incoming diameter before the node; the distal joint, ``r_eff`` behind the tip end,
    then reaches the node as the steer completes); ``release_m`` after which the rigid
    sections have passed (tip end ``r_eff + joint_spacing`` plus half the outgoing
    diameter past the node): release tendons and brace.

    ``turn`` (rad) between ``heading_in`` and ``heading_out`` ((3,) unit, world);
    ``tip_direction`` (3,) unit target tip direction in frame {2} of ``heading_in``
    (the steer command; for a compliant steer the workspace edge toward the branch; for a
    passive pass the straight tip (0, 0, 1)); ``theta``/``beta`` its joint angles (rad);
    ``roll_reference`` (3,) world vector of frame {2}'s y axis (the device's "up", tendon
    2) at ``heading_in``: the part of world +z orthogonal to the heading, world +y for a
    vertical heading (docs/planner.md). ``brace``: extend the brace before steering.
    ``growth_pressure_pa``: pressure predicted to grow on past this bend (Pa).
    ``kind``: "passive" (the unsteered tip takes this way by itself), "active" (a steer
    within the workspace) or "compliant" (the passive proximal joint conforms to the
    rest). ``passive_behaviour``: what the unsteered tip would do here (text).
    ``position`` (3,) m; ``diameter_in_m``/``diameter_out_m``: the pipes' inner
    diameters. ``site``: "node" or "vertex" (a bend inside pipe ``from_pipe`` =
    ``to_pipe``, then ``junction`` names it ``PIPE@k``, its k-th interior vertex). ``visit``: 1 for the first pass
    of this node, 2 for the second... ``ik_status``: what the IK solver said ("" if not
    run); ``ik_reachable``: its verdict (None if not run); ``spool_angles``: the IK's
    spool angles (rad, motors right/left/up, from the straight calibrated pose), the
    command the supervisor sends; None when the IK was not run or its answer is not
    reachable (an unreachable answer is never a command). ``bend_radius_m``: the
    centreline radius (m) of the bend here that the junction fit used (the network's
    ``bend_radius``, else its default by kind, docs/networks.md; 0: a sharp corner).
    """

    junction: str
    from_pipe: str
    to_pipe: str
    distance_m: float
    turn: float
    tip_direction: Vec3
    brace: bool
    growth_pressure_pa: float
    kind: str = "active"
    theta: float = 0.0
    beta: float = 0.0
    ik_status: str = ""
    spool_angles: Vec3 | None = None
    visit: int = 1
    site: str = "node"
    steer_start_m: float = 0.0
    release_m: float = 0.0
    passive_behaviour: str = ""
    position: Vec3 = (0.0, 0.0, 0.0)
    diameter_in_m: float = 0.0
    diameter_out_m: float = 0.0
    heading_in: Vec3 = (0.0, 0.0, 1.0)
    heading_out: Vec3 = (0.0, 0.0, 1.0)
    roll_reference: Vec3 = (0.0, 1.0, 0.0)
    ik_reachable: bool | None = None
    bend_radius_m: float = 0.0

    @property
    def turn_deg(self) -> float:
        """The turn in degrees (display)."""
        return round(math.degrees(self.turn), 6)

    @property
    def steered(self) -> bool:
        """Whether the robot steers here (active or compliant), not a passive pass."""
        return self.kind != "passive"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: every field (SI, rad), plus display fields ``*_deg``."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        out["turn_deg"] = self.turn_deg
        out["theta_deg"] = round(math.degrees(self.theta), 6)
        out["beta_deg"] = round(math.degrees(self.beta), 6)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Decision:
        """Inverse of :meth:`to_dict` (display fields ``*_deg`` are ignored)."""
        kw = {f.name: data[f.name] for f in fields(cls) if f.name in data}
        for name in ("tip_direction", "spool_angles", "position", "heading_in", "heading_out",
                     "roll_reference"):
            if name in kw:
                kw[name] = _vec(kw[name])
        return cls(**kw)


@dataclass(frozen=True)
class BranchPlan:
    """An exact optimal route through a pipe network and the decisions along it.

    ``nodes``/``pipes``: ids in route order (``len(nodes) == len(pipes) + 1``); ``cost``:
    total of the named cost ``cost_name``; ``length_m``: real length (m);
    ``total_turn``: accumulated bending (rad); ``capstan_exponent``: sum(mu phi);
    ``tail_tension_n`` / ``growth_pressure_pa``: at the goal; ``planner_name`` /
    ``time_s``: the OMPL planner that produced it and its solve time (s);
    ``robot_name``: the robot model used; ``network_name``: the network's name.
    ``segment_pressures_pa``: the pressure (Pa) to grow at on each stretch between
    decisions, ``len(decisions) + 1`` values: stretch 0 from the start to the first
    decision, stretch i from decision i-1 to decision i, the last to the goal (each the
    pressure needed at the stretch's end, the capstan tension of every bend so far).
    ``stats``: the planner's figures (not compared).
    """

    start: str
    goal: str
    cost_name: str
    cost: float
    length_m: float
    nodes: tuple[str, ...]
    pipes: tuple[str, ...]
    decisions: tuple[Decision, ...]
    total_turn: float
    capstan_exponent: float
    tail_tension_n: float
    growth_pressure_pa: float
    planner_name: str
    time_s: float
    robot_name: str = ""
    stats: dict[str, Any] = field(default_factory=dict, compare=False)
    segment_pressures_pa: tuple[float, ...] = ()
    network_name: str = ""

    @property
    def braces(self) -> int:
        """Number of decisions where the robot braces."""
        return sum(d.brace for d in self.decisions)

    @property
    def steers(self) -> tuple[Decision, ...]:
        """The decisions where the robot steers (active or compliant), route order."""
        return tuple(d for d in self.decisions if d.steered)

    def to_dict(self) -> dict[str, Any]:
        """The plan file's content: one JSON-ready dict (plan.schema.json)."""
        return {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "start": self.start,
            "goal": self.goal,
            "network": self.network_name,
            "robot": self.robot_name,
            "cost_name": self.cost_name,
            "cost": self.cost,
            "length_m": self.length_m,
            "nodes": list(self.nodes),
            "pipes": list(self.pipes),
            "decisions": [d.to_dict() for d in self.decisions],
            "segment_pressures_pa": list(self.segment_pressures_pa),
            "total_turn": self.total_turn,
            "total_turn_deg": round(math.degrees(self.total_turn), 6),
            "capstan_exponent": self.capstan_exponent,
            "tail_tension_n": self.tail_tension_n,
            "growth_pressure_pa": self.growth_pressure_pa,
            "planner": {"name": self.planner_name, "time_s": self.time_s, **self.stats},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BranchPlan:
        """Inverse of :meth:`to_dict`. Raises :class:`PlanFileError` if ``data`` does not
        fit the plan schema."""
        validate_plan_dict(data)
        planner = dict(data["planner"])
        name, time_s = planner.pop("name"), planner.pop("time_s")
        return cls(
            start=data["start"], goal=data["goal"], cost_name=data["cost_name"],
            cost=float(data["cost"]), length_m=float(data["length_m"]),
            nodes=tuple(data["nodes"]), pipes=tuple(data["pipes"]),
            decisions=tuple(Decision.from_dict(d) for d in data["decisions"]),
            total_turn=float(data["total_turn"]), capstan_exponent=float(data["capstan_exponent"]),
            tail_tension_n=float(data["tail_tension_n"]),
            growth_pressure_pa=float(data["growth_pressure_pa"]), planner_name=name,
            time_s=float(time_s), robot_name=data["robot"], stats=planner,
            segment_pressures_pa=tuple(float(p) for p in data["segment_pressures_pa"]),
            network_name=data["network"],
        )

    def save(self, path: str | Path) -> Path:
        """Write the plan file (JSON, plan.schema.json) to ``path``; returns the path."""
        path = Path(path)
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False)
        try:
            path.write_text(text + "\n", encoding="utf-8")
        except OSError as exc:
            raise PlanFileError(path, f"cannot be written ({exc.strerror or exc})") from None
        return path


def plan_schema() -> dict[str, Any]:
    """The plan file's JSON Schema (``vineplan/schemas/plan.schema.json``)."""
    text = resources.files("vineplan").joinpath("schemas/plan.schema.json").read_text("utf-8")
    return json.loads(text)


def validate_plan_dict(data: Any, path: str | Path | None = None) -> None:
    """Raise :class:`PlanFileError` naming the first place ``data`` breaks the plan schema."""
    import jsonschema

    schema = plan_schema()
    errors = list(jsonschema.validators.validator_for(schema)(schema).iter_errors(data))
    if errors:
        best = jsonschema.exceptions.best_match(errors)
        where = "/".join(str(p) for p in best.absolute_path) or "top level"
        raise PlanFileError(path, f"{where}: {best.message} (expected a plan file, "
                            "vineplan/schemas/plan.schema.json)")


def load_plan(path: str | Path) -> BranchPlan:
    """Read a plan file written by :meth:`BranchPlan.save`; :class:`PlanFileError` if it is
    missing, not JSON or not a plan."""
    path = Path(path)
    if not path.is_file():
        raise PlanFileError(path, "file not found (expected a plan file, JSON)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PlanFileError(path, f"not a JSON plan file ({exc})") from None
    validate_plan_dict(data, path)
    return BranchPlan.from_dict(data)


__all__ = ["PLAN_FORMAT", "PLAN_VERSION", "BranchPlan", "Decision", "load_plan", "plan_schema",
           "validate_plan_dict"]
