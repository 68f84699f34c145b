"""A dry run through a compliant steer (a turn beyond the joint limit, the tip held at
the joint cone's edge nearest the branch: docs/planner.md "Compliant steers"), on a tee
built here: the plan commands the held edge pose and the simulated robot enters the
branch."""

from __future__ import annotations

from tests.planner.planner_helpers import star, turn_direction
from vineplan.mission import run_mission, unsteerable
from vineplan.planner import plan_route
from vineplan.recording import read_recording
from vineplan.supervisor import SupervisorConfig


def test_the_robot_flies_through_a_compliant_steer(robot, tmp_path):
    import sims
    from sims.device import installed_spool_angles

    # a level tee of 100 mm pipes: PA turns 90 deg right, PB straight on (the unsteered way)
    net = star({"A": (turn_direction(90.0, "right"), 0.1), "B": (turn_direction(0.0, "right"), 0.1)},
               feed_diameter=0.1, length=0.6)
    plan = plan_route(net, robot, "IN", "A")
    (d,) = plan.steers
    assert d.kind == "compliant" and d.ik_status.startswith("reachable (held edge pose ")
    assert unsteerable(plan) == []
    sim = sims.VineSim(robot, net, start="IN", seed=0)
    log = tmp_path / "log.jsonl"
    summary = run_mission(plan, robot, net, sim, log,
                          config=SupervisorConfig(spool_start=installed_spool_angles(robot)),
                          truth=lambda: sim.truth().to_record())
    assert summary.final_state == "done" and summary.goal_reached and summary.success, summary
    assert summary.pipes_taken == ["F", "PA"]
    truths = [r for r in read_recording(log) if r["type"] == "truth"]
    assert truths and truths[-1]["route"] == ["F", "PA"]
