"""Missions: a plan, a robot model, a network and a port it is handed, run by the supervisor.

:func:`run_mission` never builds a port: the command line (``vineplan.cli.mission``) or a
test puts one together (simulator, virtual device, hardware) and hands it over. The log
is one JSON-lines recording (:mod:`vineplan.recording`): a ``meta`` line, then states,
events, commands, telemetry and, when the port offers ``truth()``, ground truth, each
flushed as written; the last line is the ``summary`` event.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vineplan import port as P
from vineplan.errors import InfeasibleRouteError, InvalidInputError
from vineplan.feasibility import steer_vented
from vineplan.kinematics import device_frame
from vineplan.recording import Recorder
from vineplan.supervisor import Leg, NewRoute, RouteStretch, Supervisor, SupervisorConfig

#: a leg releases at least this far (m of tip arc) before the next leg's steer start
RELEASE_MARGIN_M = 0.01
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
    """The supervisor's :class:`~vineplan.supervisor.Leg` list for a plan, in route order:
    one per decision (each change of heading: steers and passive passes), plus a passive
    pass at every junction the route goes straight through (so a wrong branch there is
    seen too).

    Arc lengths, headings, brace, spool angles and pressures are the plan's
    (``segment_pressures_pa``: a leg grows on at the pressure of the stretch after it);
    an up steer vents (``vent``, :func:`vineplan.feasibility.steer_vented`, the pressure
    the planner's brace rule assumed).
    """
    arcs = route_arcs(plan, network)
    pressures = list(getattr(plan, "segment_pressures_pa", ()) or ())
    legs: list[tuple[float, dict[str, Any]]] = []
    seen_nodes = set()
    for i, d in enumerate(plan.decisions):
        site = getattr(d, "site", "node")
        node = d.junction
        others: tuple = ()
        if site == "node":
            seen_nodes.add((node, d.from_pipe))
            others = tuple((p, tuple(float(v) for v in network.heading_leaving(p, node)))
                           for p in network.pipes_at(node) if p not in (d.from_pipe, d.to_pipe))
        h_in = np.asarray(d.heading_in, dtype=float)
        target = device_frame(h_in) @ np.asarray(d.tip_direction, dtype=float)
        pressure = pressures[i + 1] if i + 1 < len(pressures) else d.growth_pressure_pa
        legs.append((float(d.distance_m), {
            "junction": node, "from_pipe": d.from_pipe, "to_pipe": d.to_pipe, "kind": str(d.kind),
            "steer_start_m": float(d.steer_start_m), "junction_m": float(d.distance_m),
            "release_m": float(d.release_m), "heading_in": _vec(h_in),
            "heading_out": _vec(d.heading_out), "target": _vec(target / np.linalg.norm(target)),
            "tip_direction": _vec(d.tip_direction),
            "spool_angles": None if d.spool_angles is None or d.kind == "passive"
            else _vec(d.spool_angles),
            "brace": bool(d.brace), "pressure_pa": float(pressure), "alternatives": others,
            "decision": i, "vent": d.kind != "passive" and steer_vented(float(d.theta))}))
    for k in range(1, len(plan.nodes) - 1):
        node, p_in, p_out = plan.nodes[k], plan.pipes[k - 1], plan.pipes[k]
        if (node, p_in) in seen_nodes or network.degree(node) < 3:
            continue
        h_in = network.heading_entering(p_in, node)
        stretch = sum(1 for arc, _ in legs if arc < arcs[k])
        pressure = pressures[stretch] if stretch < len(pressures) else robot.operating_pressure
        others = tuple((p, tuple(float(v) for v in network.heading_leaving(p, node)))
                       for p in network.pipes_at(node) if p not in (p_in, p_out))
        legs.append((float(arcs[k]), {
            "junction": node, "from_pipe": p_in, "to_pipe": p_out, "kind": "passive",
            "steer_start_m": float(arcs[k] - network.pipes[p_in].diameter / 2.0),
            "junction_m": float(arcs[k]), "release_m": float(arcs[k]),
            "heading_in": _vec(h_in), "heading_out": _vec(network.heading_leaving(p_out, node)),
            "target": _vec(h_in), "tip_direction": (0.0, 0.0, 1.0), "spool_angles": None,
            "brace": False, "pressure_pa": float(pressure), "alternatives": others}))
    legs.sort(key=lambda item: item[0])
    # release before the tip reaches the next junction's opening: a still-steered tip
    # would take the next junction's side branch (15 cm maze pipes are shorter than the
    # plan's release distance)
    for (_, here), (_, ahead) in itertools.pairwise(legs):
        here["release_m"] = max(here["steer_start_m"],
                                min(here["release_m"], ahead["steer_start_m"] - RELEASE_MARGIN_M))
    if legs:  # the last release comes before the route ends (a dead end stops the tip)
        last = legs[-1][1]
        last["release_m"] = max(last["steer_start_m"],
                                min(last["release_m"], float(plan.length_m) - RELEASE_MARGIN_M))
    return [Leg(index=i, **fields) for i, (_, fields) in enumerate(legs)]


def heading_changes(legs: Sequence[Leg], legs_done: int) -> tuple[int, int]:
    """(k, n): the plan's change of heading the mission is at, 1-based (the first not
    yet passed; n once all are), and how many the plan has (its decisions, passive passes
    included; the junctions the route goes straight through are legs but no change of
    heading)."""
    n = sum(1 for g in legs if g.decision is not None)
    done = sum(1 for g in legs[:legs_done] if g.decision is not None)
    return min(done + 1, n), n


def _vec(v: Any) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)  # type: ignore[return-value]


def unsteerable(plan: Any) -> list[tuple[str, str]]:
    """(junction, why) for each decision that must steer but has no IK command."""
    return [(d.junction, f"no reachable IK answer for its steer ({d.ik_status or 'IK not run'})")
            for d in plan.decisions if d.kind != "passive" and d.spool_angles is None]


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
                truth: Callable[[], dict[str, Any]] | None = None,
                safe_wait_s: float = 0.0, max_time_s: float | None = None,
                replan: bool | Callable[..., tuple[Any, dict[str, Any]]] = False,
                localizer: Any = "map") -> MissionResult:
    """Run ``plan`` over ``port`` with the supervisor; write the log; return the summary.

    ``log`` : a :class:`~vineplan.recording.Recorder` or a path for ``log.jsonl``.
    ``on_tick`` is called after every supervisor tick (a live view; an operator may call
    the supervisor's ``estop``/``rearm`` from it or from another thread). ``truth``: ground
    truth as a recording's truth fields (default: the port's own ``truth()`` when its
    capabilities say it has one), logged every TRUTH_PERIOD_S. ``safe_wait_s``
    : port time to wait in the latched safe state for a re-arm before ending.
    ``replan``: after a wrong branch, plan again from where the robot is
    (:func:`replan_from`: the pipes it took, the localization's pipe) to the goal and go
    on along the new route; without one the mission stops with the planner's reason
    (the summary's ``replan`` lists each re-plan); a callable with
    :func:`replan_from`'s signature replaces it. ``localizer``: ``"map"`` (default)
    the map-matching filter on the plan's route (:class:`vineplan.localization.MapMatcher`,
    seeded from ``meta["seed"]``), None for odometry and the IMU alone, or any estimator
    with ``update(telemetry)``.
    """
    rec = log if isinstance(log, Recorder) else Recorder(log)
    owned = not isinstance(log, Recorder)
    wall0 = time.perf_counter()
    try:
        legs = legs_from_plan(plan, robot, network)
        blocked = unsteerable(plan)
        if blocked:
            raise InfeasibleRouteError(plan.start, plan.goal, blocked)
        rec.write("meta", port.now(), robot=robot.name, network=network.name,
                  start=plan.start, goal=plan.goal, pipes=list(plan.pipes),
                  nodes=list(plan.nodes), length_m=plan.length_m,
                  legs=[{"junction": g.junction, "kind": g.kind, "steer_start_m": g.steer_start_m,
                         "release_m": g.release_m, "brace": g.brace, "vent": g.vent}
                        for g in legs],
                  port=port.capabilities.name, **(meta or {}))
        if isinstance(localizer, str):
            from vineplan.localization import make_estimator

            localizer = make_estimator(localizer, network, route=list(plan.pipes),
                                       start=plan.start, robot=robot,
                                       seed=int((meta or {}).get("seed") or 0))
        current = {"plan": plan}

        def replanner(s: Supervisor, wrong: tuple[str, str, str], est: Any) -> NewRoute:
            how = replan if callable(replan) else replan_from
            new, info = how(network, robot, current["plan"], wrong, est)
            if unsteerable(new):
                raise InfeasibleRouteError(new.start, new.goal, unsteerable(new))
            current["plan"] = new
            return NewRoute(tuple(legs_from_plan(new, robot, network)), new.length_m,
                            route_stretches(new, network), info)

        sup = Supervisor(port, robot, legs, plan.length_m, config=config, recorder=rec,
                         localizer=localizer, route=route_stretches(plan, network),
                         replanner=replanner if replan else None)
        truth = truth if truth is not None else _truth_of(port)
        taken: list[str] = []
        last_truth = [-math.inf]

        def tick(s: Supervisor) -> None:
            if truth is not None and port.now() - last_truth[0] >= TRUTH_PERIOD_S:
                last_truth[0] = port.now()
                t = truth()
                t = t.to_record() if hasattr(t, "to_record") else dict(t)
                if not taken or taken[-1] != t.get("pipe"):
                    taken.append(str(t.get("pipe")))
                rec.write("truth", port.now(), **t)
            if on_tick is not None:
                on_tick(s)

        res = sup.run(max_time_s=max_time_s, safe_wait_s=safe_wait_s, on_tick=tick)
        first, plan = plan, current["plan"]  # the route flown last (re-planned or not)
        legs = list(sup.legs)
        if truth is not None:
            tick(sup)
        if truth is not None:
            pipes = taken
            t_end = truth()
            t_end = t_end.to_record() if hasattr(t_end, "to_record") else t_end
            arc = float(t_end.get("arc_m", sup.arc_m))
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
            extra={"arc_m": round(arc, 6),
                   "changes_of_heading": sum(1 for g in legs[: res.legs_done]
                                             if g.decision is not None),
                   "changes_of_heading_planned": len(plan.decisions)})
        if res.wrong_branch_by is not None:
            summary.extra["wrong_branch_by"] = res.wrong_branch_by
        if replan and res.wrong_branch is not None:
            summary.extra["replan"] = res.replans
            summary.extra["first_planned_pipes"] = list(first.pipes)
        logged = summary.to_json()
        logged.pop("wall_time_s")  # the log depends on nothing but the seed
        rec.write("event", res.t, name="summary", **logged)
        summary.wall_time_s = round(time.perf_counter() - wall0, 3)
        return summary
    finally:
        if owned:
            rec.close()


def route_stretches(plan: Any, network: Any) -> tuple[RouteStretch, ...]:
    """The plan's pipes as the localization meets them (:class:`RouteStretch`: pipe, the
    node the tip moves towards, tip arc where it enters, length)."""
    arcs = route_arcs(plan, network)
    return tuple(RouteStretch(pid, plan.nodes[i + 1], float(arcs[i]), float(arcs[i + 1] - arcs[i]))
                 for i, pid in enumerate(plan.pipes))


def taken_prefix(plan: Any, network: Any, wrong: tuple[str, str, str],
                 estimate: Any = None, confidence: float = 0.9) -> list[str]:
    """The pipes the robot took after a wrong branch (junction, expected, seen pipe):
    the plan's up to the junction, then the pipe it is in: the localization's where it
    names, with ``confidence``, one of the junction's pipes, else ``seen``."""
    junction, expected, seen = wrong
    j = next((i for i in range(1, len(plan.nodes) - 1)
              if plan.nodes[i] == junction and plan.pipes[i] == expected), None)
    if j is None:
        raise InvalidInputError("wrong branch", wrong, f"a junction and pipe of the plan "
                                f"{' '.join(plan.pipes)}")
    if (estimate is not None and estimate.pipe is not None and estimate.confidence is not None
            and estimate.confidence >= confidence and estimate.pipe != plan.pipes[j - 1]
            and estimate.pipe in network.pipes_at(junction)):
        seen = estimate.pipe
    return [*plan.pipes[:j], seen]


def replan_from(network: Any, robot: Any, plan: Any, wrong: tuple[str, str, str],
                estimate: Any = None) -> tuple[Any, dict[str, Any]]:
    """Plan again after a wrong branch (junction, expected pipe, seen pipe), from where
    the robot is: its body lies along the pipes it took (:func:`taken_prefix`, the
    localization's pipe), so the new route must begin with them. The planner has no
    start inside a pipe, so it plans from the plan's start on the network without the
    pipes the body cannot take any more (those at the junctions it passed, but for the
    ones it took): the cheapest feasible route that begins the way the robot went.
    Returns (plan, info); raises InfeasibleRouteError with the planner's reason."""
    from vineplan.network.model import PipeNetwork
    from vineplan.planner import plan_route

    prefix = taken_prefix(plan, network, wrong, estimate)
    junction = wrong[0]
    ahead = network.other_end(prefix[-1], junction)
    passed = {n for n in plan.nodes[: len(prefix)]} - {ahead}
    pipes = [network.pipes[p] for p in network.pipes
             if p in prefix or not ({network.pipes[p].start, network.pipes[p].end} & passed)]
    ends = {n for p in pipes for n in (p.start, p.end)}
    sub = PipeNetwork(network.name, [network.nodes[n] for n in network.nodes if n in ends],
                      pipes, description=network.description)
    info = {"feasible": False, "taken": prefix, "ahead": ahead}
    new = plan_route(sub, robot, plan.start, plan.goal)
    if list(new.pipes[: len(prefix)]) != prefix:  # a loop back through a junction passed
        raise InfeasibleRouteError(plan.start, plan.goal, [(
            junction, f"no route on that begins with {' '.join(prefix)}")])
    info.update(feasible=True, pipes=list(new.pipes), length_m=float(new.length_m))
    return new, info


__all__ = [
    "MissionResult",
    "heading_changes",
    "legs_from_plan",
    "replan_from",
    "route_arcs",
    "route_stretches",
    "run_mission",
    "taken_prefix",
    "unsteerable",
]
