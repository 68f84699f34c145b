"""The supervisor with the localization estimate (map matching): a tip forced down the
wrong branch (a mis-steer: the plan's steer left out) is seen by the filter with the
IMU's heading check switched off, and the mission stops and reports; with re-planning it
re-plans from where the robot is and goes on when a route exists, else stops with the
planner's reason."""

from __future__ import annotations

import dataclasses
import math

import pytest

from vineplan.errors import InfeasibleRouteError
from vineplan.mission import replan_from, taken_prefix
from vineplan.supervisor import SupervisorConfig


def no_steer_at(junction):
    """The plan's steer at ``junction`` made a passive pass: the straight tip grows on
    into the side branch."""
    def edit(plan):
        return dataclasses.replace(plan, decisions=tuple(
            dataclasses.replace(d, kind="passive", spool_angles=None) if d.junction == junction
            else d for d in plan.decisions))
    return edit


@pytest.fixture
def blind_imu(robot):
    """A supervisor whose IMU heading check never fires (branch angle 180 deg)."""
    from sims.device import installed_spool_angles

    return SupervisorConfig(spool_start=installed_spool_angles(robot), wrong_branch_angle=math.pi)


def test_a_wrong_branch_is_seen_by_the_filter_and_stops_the_mission(fly, blind_imu):
    summary, records, _ = fly("maze2d", "IN", "GOAL", edit=no_steer_at("J2"), config=blind_imu)
    assert summary.final_state == "aborted" and summary.reason == "wrong_branch", summary
    assert summary.wrong_branch == ["J2", "M3", "S2"]
    assert summary.extra["wrong_branch_by"] == "localization"
    seen = [r for r in records if r["type"] == "event" and r["name"] == "wrong_branch_seen"]
    assert len(seen) == 1 and seen[0]["by"] == "localization" and seen[0]["confidence"] >= 0.9
    assert summary.pipes_taken == ["M1", "M2", "S2"]
    assert [r["name"] for r in records if r["type"] == "state"][-1] == "aborted"


def test_without_the_filter_the_blind_imu_misses_it(fly, blind_imu):
    summary, _, _ = fly("maze2d", "IN", "GOAL", edit=no_steer_at("J2"), config=blind_imu,
                        localizer=None)
    assert summary.wrong_branch is None and not summary.goal_reached


def test_the_pipes_the_robot_took(plans):
    net, plan = plans("maze2d", "IN", "GOAL")
    assert taken_prefix(plan, net, ("J2", "M3", "S2")) == ["M1", "M2", "S2"]
    with pytest.raises(Exception, match="a junction and pipe of the plan"):
        taken_prefix(plan, net, ("J9", "M3", "S2"))


def test_replan_into_a_dead_end_is_the_planners_no(robot, plans):
    net, plan = plans("maze2d", "IN", "GOAL")
    with pytest.raises(InfeasibleRouteError, match="GOAL"):
        replan_from(net, robot, plan, ("J2", "M3", "S2"))  # S2 ends at X2


def test_replan_without_a_route_stops_with_the_planners_reason(fly):
    summary, records, _ = fly("maze2d", "IN", "GOAL", edit=no_steer_at("J2"), replan=True)
    assert summary.final_state == "aborted" and not summary.goal_reached, summary
    assert summary.reason == "no_route_after_wrong_branch"
    (info,) = summary.extra["replan"]
    assert info["feasible"] is False and "GOAL" in info["reason"]
    assert info["wrong_branch"] == ["J2", "M3", "S2"]
    states = [r["name"] for r in records if r["type"] == "state"]
    assert states[-2:] == ["release", "aborted"]  # tendons slack before it stops


def test_replan_goes_on_to_the_goal_when_a_route_exists(fly, plans):
    # the replanner finds the route to X2, at the end of the branch the tip took: the
    # supervisor releases, takes the new legs and grows on to X2 on the simulator
    _, to_x2 = plans("maze2d", "IN", "X2")

    def towards_x2(network, robot, plan, wrong, estimate):
        assert taken_prefix(plan, network, wrong, estimate) == list(to_x2.pipes)
        return to_x2, {"feasible": True, "pipes": list(to_x2.pipes)}

    summary, records, _ = fly("maze2d", "IN", "GOAL", edit=no_steer_at("J2"), replan=towards_x2)
    assert summary.final_state == "done" and summary.goal_reached and summary.success, summary
    assert summary.pipes_taken == ["M1", "M2", "S2"] == summary.planned_pipes
    assert summary.extra["first_planned_pipes"][:3] == ["M1", "M2", "M3"]
    states = [r["name"] for r in records if r["type"] == "state"]
    i = states.index("release")
    assert "done" == states[-1] and states[i + 1] == "passive"


class TruthLocalizer:
    """A perfect localization (the simulator's ground truth in the estimator's shape):
    tests what the supervisor does with an estimate, apart from the filter's accuracy."""

    def __init__(self, sim, stretches):
        self.sim, self.stretches = sim, stretches

    def update(self, tm):
        from vineplan.localization import Estimate

        truth = self.sim.truth().to_record()
        here = [r for r in self.stretches if r.pipe == truth["pipe"]
                and r.start_m <= truth["arc_m"] + 1e-9]
        if not here:
            return Estimate(tm.t, truth["tip_position"], truth["tip_heading"], truth["arc_m"])
        r = here[-1]
        s = truth["arc_m"] - r.start_m
        return Estimate(tm.t, truth["tip_position"], truth["tip_heading"], truth["arc_m"],
                        pipe=r.pipe, confidence=1.0, to_node=r.to_node,
                        remaining_m=max(r.length_m - s, 0.0), pipe_arc_m=s)


@pytest.mark.parametrize("use_estimate", [True, False], ids=["estimate", "odometry"])
def test_the_estimate_places_the_steer_start_where_the_odometry_slips(plans, robot, tmp_path,
                                                                     use_estimate):
    # the base encoder loses 20 % of the material from 2 s on: by odometry alone the tip
    # is 5 cm past J2's steer start when the supervisor steers, and takes the dead end S2
    import sims
    from sims.device import installed_spool_angles
    from vineplan.mission import route_stretches, run_mission

    net, plan = plans("maze2d", "IN", "GOAL")
    sim = sims.VineSim(robot, net, start="IN", seed=0,
                       faults=[sims.EncoderSlip(at_t=2.0, fraction=0.2)])
    loc = TruthLocalizer(sim, route_stretches(plan, net)) if use_estimate else None
    summary = run_mission(plan, robot, net, sim, tmp_path / "log.jsonl", localizer=loc,
                          config=SupervisorConfig(spool_start=installed_spool_angles(robot)),
                          truth=lambda: sim.truth().to_record())
    if use_estimate:  # every steer start placed by the estimate: every branch taken
        assert summary.pipes_taken == list(plan.pipes), summary
        assert "verify_failed" not in summary.faults
    else:
        assert summary.pipes_taken == ["M1", "M2", "S2"] and not summary.goal_reached, summary
