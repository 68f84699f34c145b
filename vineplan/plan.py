"""The planner's result: a frozen branch plan the supervisor executes junction by junction.

>>> import math
>>> d = Decision("J2", "M2", "M3", 0.3, math.radians(45), (0.7071, 0.0, 0.7071), False, 1886.8)
>>> d.turn_deg, d.to_json()["to_pipe"]
(45.0, 'M3')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Decision:
    """What the robot must do at one junction of the route.

    ``distance_m``: along the route from the start to the junction (m); ``turn``: the
    turn from the incoming to the outgoing pipe (rad); ``tip_direction``: (3,) unit
    target tip direction in frame {2} of the incoming heading (the steer command: for a
    turn sharper than the workspace, its edge toward the branch); ``brace``: extend the
    brace before steering; ``growth_pressure_pa``: pressure predicted to grow on through
    the junction (Pa); ``kind``: "active" (within the workspace) or "compliant" (the
    passive proximal joint conforms to the rest); ``theta``/``beta``: the joint angles
    (rad); ``ik_status``: what the IK solver said of the target ("" if not run);
    ``spool_angles``: the IK's spool angles (rad, motors right/left/up, from the straight
    calibrated pose) for that target under the gravity of the incoming heading, the
    command the supervisor sends (None if IK was not run).
    """

    junction: str
    from_pipe: str
    to_pipe: str
    distance_m: float
    turn: float
    tip_direction: tuple[float, float, float]
    brace: bool
    growth_pressure_pa: float
    kind: str = "active"
    theta: float = 0.0
    beta: float = 0.0
    ik_status: str = ""
    spool_angles: tuple[float, float, float] | None = None

    @property
    def turn_deg(self) -> float:
        """The turn in degrees."""
        return round(math.degrees(self.turn), 6)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON-ready dict (the keys listed in issue 5, plus kind and joint angles)."""
        return {
            "junction": self.junction,
            "from_pipe": self.from_pipe,
            "to_pipe": self.to_pipe,
            "distance_m": self.distance_m,
            "turn_deg": self.turn_deg,
            "tip_direction": list(self.tip_direction),
            "brace": self.brace,
            "growth_pressure_pa": self.growth_pressure_pa,
            "kind": self.kind,
            "theta_deg": round(math.degrees(self.theta), 6),
            "beta_deg": round(math.degrees(self.beta), 6),
            "ik_status": self.ik_status,
            "spool_angles": None if self.spool_angles is None else list(self.spool_angles),
        }


@dataclass(frozen=True)
class BranchPlan:
    """An exact optimal route through a pipe network and the decisions along it.

    ``nodes``/``pipes``: ids in route order (``len(nodes) == len(pipes) + 1``); ``cost``:
    total of the named cost ``cost_name``; ``length_m``: real length (m);
    ``total_turn``: accumulated bending (rad); ``capstan_exponent``: sum(mu phi);
    ``tail_tension_n`` / ``growth_pressure_pa``: at the goal; ``planner_name`` /
    ``time_s``: the OMPL planner that produced it and its solve time (s);
    ``robot_name``: the robot model used.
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

    @property
    def braces(self) -> int:
        """Number of junctions where the robot braces."""
        return sum(d.brace for d in self.decisions)

    def to_json(self) -> dict[str, Any]:
        """One JSON-ready object: start, goal, cost, length_m, nodes, pipes, decisions, planner."""
        return {
            "start": self.start,
            "goal": self.goal,
            "cost": self.cost,
            "cost_name": self.cost_name,
            "length_m": self.length_m,
            "nodes": list(self.nodes),
            "pipes": list(self.pipes),
            "decisions": [d.to_json() for d in self.decisions],
            "total_turn_deg": round(math.degrees(self.total_turn), 6),
            "tail_tension_n": self.tail_tension_n,
            "growth_pressure_pa": self.growth_pressure_pa,
            "robot": self.robot_name,
            "planner": {"name": self.planner_name, "time_s": self.time_s, **self.stats},
        }


__all__ = ["BranchPlan", "Decision"]
