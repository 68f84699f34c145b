"""Missions: a plan, a robot model, a network and a port it is handed, run by the supervisor.

:func:`run_mission` never builds a port: the command line (``vineplan.cli.mission``) or a
test puts one together (simulator, virtual device, hardware) and hands it over. The log
is one JSON-lines recording (:mod:`vineplan.recording`): a ``meta`` line, then states,
events, commands, telemetry and, when the port offers ``truth()``, ground truth, each
flushed as written; the last line is the ``summary`` event.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vineplan import port as P
from vineplan.kinematics import device_frame
from vineplan.recording import Recorder
from vineplan.supervisor import Leg, Supervisor, SupervisorConfig

#: how often ground truth is logged when the port has it (s of port time)
TRUTH_PERIOD_S = 0.1


def route_arcs(plan: Any, network: Any) -> np.ndarray:
    """(len(plan.nodes),) tip arc length (m) of each route node from the start."""
    lengths = []
    for pid in plan.pipes:
        length = network.pipes[pid].length
        lengths.append(float(length if length is not None else network.drawn_length(pid)))
    return np.concatenate(([0.0], np.cumsum(lengths)))


def legs_from_plan(plan: Any, robot: Any, network: Any) -> list[Leg]:
    """One :class:`~vineplan.supervisor.Leg` per interior node of the route: the plan's
    decisions where it steers, passive passes elsewhere.

    Where a decision does not carry them, the steer start is the node's arc minus
    ``r_eff`` (the tip stops one tip-section short of the node, so the joint swings it
    into the branch) and the release the node's arc plus ``r_eff`` (the rigid tip section
    has passed the node)."""
    arcs = route_arcs(plan, network)
    decisions = {(d.junction, d.from_pipe): d for d in plan.decisions}
    pressures = getattr(plan, "segment_pressures_pa", None)
    legs: list[Leg] = []
    pressure = float(robot.operating_pressure)
    for i in range(1, len(plan.nodes) - 1):
        node, p_in, p_out = plan.nodes[i], plan.pipes[i - 1], plan.pipes[i]
        d = decisions.get((node, p_in))
        h_in = network.heading_entering(p_in, node)
        h_out = network.heading_leaving(p_out, node)
        others = tuple((p, tuple(float(v) for v in network.heading_leaving(p, node)))
                       for p in network.pipes_at(node) if p not in (p_in, p_out))
        junction_m = float(arcs[i])
        if pressures is not None and i < len(pressures):
            pressure = float(pressures[i])
        elif d is not None:
            pressure = float(d.growth_pressure_pa)
        kind = "passive" if d is None else str(getattr(d, "kind", "active"))
        spools = None if d is None or kind == "passive" else d.spool_angles
        direction = (0.0, 0.0, 1.0) if d is None else tuple(float(v) for v in d.tip_direction)
        target = device_frame(h_in) @ np.asarray(direction)
        legs.append(Leg(
            index=len(legs), junction=node, from_pipe=p_in, to_pipe=p_out, kind=kind,
            steer_start_m=float(getattr(d, "steer_start_m", junction_m - robot.r_eff)),
            junction_m=junction_m,
            release_m=float(getattr(d, "release_m", junction_m + robot.r_eff)),
            heading_in=tuple(float(v) for v in h_in), heading_out=tuple(float(v) for v in h_out),
            target=tuple(float(v) for v in target / np.linalg.norm(target)),
            tip_direction=direction,
            spool_angles=None if spools is None else tuple(float(v) for v in spools),
            brace=bool(d.brace) if d is not None else False, pressure_pa=pressure,
            alternatives=others))
    return legs


@dataclass
class MissionResult:
    """The mission summary (``--json`` prints :meth:`to_json`)."""

    success: bool
    final_state: str
    goal_reached: bool
    junctions: int
    pipes_taken: list[str]
    sim_time_s: float
    faults: list[str]
    reason: str
    start: str
    goal: str
    planned_pipes: list[str]
    wall_time_s: float
    legs: int
    wrong_branch: list[str] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d.update(d.pop("extra"))
        return d


def _truth_of(port: Any) -> Callable[[], dict] | None:
    truth = getattr(port, "truth", None)
    caps = port.capabilities
    return truth if callable(truth) and caps.ground_truth else None


def run_mission(plan: Any, robot: Any, network: Any, port: P.RobotPort,
                log: Recorder | str | Path, *, config: SupervisorConfig | None = None,
                meta: dict[str, Any] | None = None,
                on_tick: Callable[[Supervisor], None] | None = None,
                safe_wait_s: float = 0.0, max_time_s: float | None = None) -> MissionResult:
    """Run ``plan`` over ``port`` with the supervisor; write the log; return the summary.

    ``log`` : a :class:`~vineplan.recording.Recorder` or a path for ``log.jsonl``.
    ``on_tick`` is called after every supervisor tick (a live view; an operator may call
    the supervisor's ``estop``/``rearm`` from it or from another thread). ``safe_wait_s``
    : port time to wait in the latched safe state for a re-arm before ending.
    """
    rec = log if isinstance(log, Recorder) else Recorder(log)
    owned = not isinstance(log, Recorder)
    wall0 = time.perf_counter()
    try:
        legs = legs_from_plan(plan, robot, network)
        rec.write("meta", port.now(), robot=robot.name, network=network.name,
                  start=plan.start, goal=plan.goal, pipes=list(plan.pipes),
                  nodes=list(plan.nodes), length_m=plan.length_m,
                  legs=[{"junction": g.junction, "kind": g.kind, "steer_start_m": g.steer_start_m,
                         "release_m": g.release_m, "brace": g.brace} for g in legs],
                  port=port.capabilities.name, **(meta or {}))
        sup = Supervisor(port, robot, legs, plan.length_m, config=config, recorder=rec)
        truth = _truth_of(port)
        taken: list[str] = []
        last_truth = [-math.inf]

        def tick(s: Supervisor) -> None:
            if truth is not None and port.now() - last_truth[0] >= TRUTH_PERIOD_S:
                last_truth[0] = port.now()
                t = truth()
                if not taken or taken[-1] != t.get("pipe"):
                    taken.append(str(t.get("pipe")))
                rec.write("truth", port.now(), **t)
            if on_tick is not None:
                on_tick(s)

        res = sup.run(max_time_s=max_time_s, safe_wait_s=safe_wait_s, on_tick=tick)
        if truth is not None:
            tick(sup)
        if truth is not None:
            pipes = taken
            arc = float(truth().get("arc_m", sup.arc_m))
        else:
            pipes = list(plan.pipes[: res.legs_done + 1])
            arc = sup.arc_m
        goal_reached = (res.final_state == "done" and pipes[-1:] == list(plan.pipes[-1:])
                        and arc >= plan.length_m - 0.02) if pipes else False
        summary = MissionResult(
            success=bool(goal_reached and res.final_state == "done"),
            final_state=res.final_state, goal_reached=bool(goal_reached),
            junctions=sum(1 for g in legs[: res.legs_done]), pipes_taken=pipes,
            sim_time_s=round(res.t, 6), faults=[name for _, name in res.faults],
            reason=res.reason, start=plan.start, goal=plan.goal,
            planned_pipes=list(plan.pipes), wall_time_s=0.0,
            legs=len(legs), wrong_branch=None if res.wrong_branch is None else list(res.wrong_branch),
            extra={"arc_m": round(arc, 6)})
        logged = summary.to_json()
        logged.pop("wall_time_s")  # the log depends on nothing but the seed
        rec.write("event", res.t, name="summary", **logged)
        summary.wall_time_s = round(time.perf_counter() - wall0, 3)
        return summary
    finally:
        if owned:
            rec.close()


__all__ = ["MissionResult", "legs_from_plan", "route_arcs", "run_mission"]
