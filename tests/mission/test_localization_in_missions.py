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
