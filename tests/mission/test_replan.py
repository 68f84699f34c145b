"""Re-planning with the real planner (``run_mission(replan=True)``: ``mission.replan_from``
and ``planner.plan_route``) after a wrong branch taken in the simulator.

The bundled networks have no way on after a wrong branch (the maze's side pipes are dead
ends: tests/mission/test_localization_in_missions.py), so this one is built here: a loop
of 45 deg pieces like the maze's (53 mm, 0.08 m bend radius). From J the smooth branch B
(a 45 deg right steer) and the rough straight pipe A (friction 1.0: its capstan cost
outweighs the steer's) both lead to R, and on to the goal G::

    IN --F-- J --A-- M
              \\        \\
               B        Dd
                \\        \\
                 K --C-- R --E-- G
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from vineplan.mission import run_mission
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.planner import plan_route
from vineplan.recording import read_recording
from vineplan.supervisor import SupervisorConfig

C45 = math.sqrt(0.5)
D = 0.053


def loop(dd_diameter=D):
    """The loop above; ``dd_diameter`` (m) of the pipe M-R (narrower than the device's
    44 mm: no way on through A)."""
    nodes = [Node("IN", [0.0, 0.0, 0.0], "entry"), Node("J", [0.3, 0.0, 0.0], bend_radius=0.08),
             Node("K", [0.3 + 0.15 * C45, -0.15 * C45, 0.0], bend_radius=0.08),
             Node("M", [0.6, 0.0, 0.0], bend_radius=0.08),
             Node("R", [0.6 + 0.15 * C45, -0.15 * C45, 0.0], bend_radius=0.08),
             Node("G", [0.9 + 0.15 * C45, -0.15 * C45, 0.0])]
    pipes = [Pipe("F", "IN", "J", (), D), Pipe("B", "J", "K", (), D), Pipe("C", "K", "R", (), D),
             Pipe("A", "J", "M", (), D, friction=1.0),
             Pipe("Dd", "M", "R", (), dd_diameter, friction=1.0), Pipe("E", "R", "G", (), D)]
    return PipeNetwork("loop", nodes, pipes)


def mis_steer_at(junction):
    """The plan's steer at ``junction`` left out (a mis-steer): the straight tip grows
    on into the straight pipe."""
    def edit(plan):
        return dataclasses.replace(plan, decisions=tuple(
            dataclasses.replace(d, kind="passive", spool_angles=None) if d.junction == junction
            else d for d in plan.decisions))
    return edit


def fly_loop(robot, tmp_path, net):
    import sims
    from sims.device import installed_spool_angles

    plan = plan_route(net, robot, "IN", "G")
    assert plan.pipes == ("F", "B", "C", "E")
    assert [(d.junction, d.kind) for d in plan.steers] == [("J", "active")]
    sim = sims.VineSim(robot, net, start="IN", seed=0)
    log = tmp_path / "log.jsonl"
    summary = run_mission(mis_steer_at("J")(plan), robot, net, sim, log, replan=True,
                          config=SupervisorConfig(spool_start=installed_spool_angles(robot)),
                          truth=lambda: sim.truth().to_record())
    return summary, list(read_recording(log))


def _events(records):
    return [(r["type"], r["name"]) for r in records if r["type"] in ("state", "event")
            and r["name"] not in ("passed", "summary")]


def test_a_mis_steer_replans_with_the_planner_and_flies_on_to_the_goal(robot, tmp_path):
    summary, records = fly_loop(robot, tmp_path, loop())
    assert summary.final_state == "done" and summary.goal_reached and summary.success, summary
    # the tip went straight into A; the planner's new route begins the way it went
    assert summary.wrong_branch == ["J", "B", "A"]
    assert summary.extra["first_planned_pipes"] == ["F", "B", "C", "E"]
    assert summary.pipes_taken == ["F", "A", "Dd", "E"] == summary.planned_pipes
    (info,) = summary.extra["replan"]
    assert info["feasible"] and info["taken"] == ["F", "A"] and info["ahead"] == "M"
    assert [r["route"] for r in records if r["type"] == "truth"][-1] == ["F", "A", "Dd", "E"]
    # the log: seen, released (tendons slack), re-planned, on in passive growth, done
    ev = _events(records)
    i = ev.index(("event", "wrong_branch_seen"))
    assert ev[i:i + 6] == [("event", "wrong_branch_seen"), ("event", "wrong_branch"),
                           ("state", "release"), ("event", "replan"), ("event", "released"),
                           ("state", "passive")]
    assert ev[-2:] == [("event", "at_goal"), ("state", "done")]
    seen = next(r for r in records if r["type"] == "event" and r["name"] == "wrong_branch_seen")
    assert (seen["junction"], seen["expected"], seen["seen"]) == ("J", "B", "A")
    replan = next(r for r in records if r["type"] == "event" and r["name"] == "replan")
    assert replan["pipes"] == ["F", "A", "Dd", "E"]
    # after the re-plan it passed the new route's junctions, M and R
    passed = [r["junction"] for r in records if r["type"] == "event" and r["name"] == "passed"]
    assert passed == ["J", "M", "R"]


@pytest.mark.parametrize("dd_diameter", [0.04], ids=["M-R-narrower-than-the-device"])
def test_a_mis_steer_with_no_way_on_stops_with_the_planners_reason(robot, tmp_path, dd_diameter):
    summary, records = fly_loop(robot, tmp_path, loop(dd_diameter))
    assert summary.final_state == "aborted" and not summary.goal_reached, summary
    assert summary.reason == "no_route_after_wrong_branch"
    (info,) = summary.extra["replan"]
    assert info["feasible"] is False and "G" in info["reason"]
    ev = _events(records)
    assert ev[-4:] == [("state", "release"), ("event", "replan"), ("event", "released"),
                       ("state", "aborted")]
    assert summary.pipes_taken == ["F", "A"]
