"""End-to-end dry runs through the simulator: every bundled network to every feasible
goal, one run per fault kind, the anti-gravity branch as the default plan flies it
(unbraced) and, for a body soft in torsion, with a brace that grips and one that does
not, a steer left out seen as a wrong branch, and the same log from the same seed."""

from __future__ import annotations

import dataclasses

import pytest

from vineplan.fault_injection import EXPECTED_END, FAULT_KINDS
from vineplan.recording import command_from_dict

#: every bundled network from its entry to every end point the planner finds feasible
#: (all of them: tests/mission checks the planner agrees in test_cli)
MISSIONS = [("antigravity", "IN", "STRAIGHT_END"), ("antigravity", "IN", "UP_END"),
            ("burrow", "ENTRY", "DEAD_END"), ("lab3d", "IN", "OUT")] + [
            ("maze2d", "IN", g) for g in ("GOAL", "X1", "X2", "X3", "X4", "X5", "X6", "X7")]


@pytest.mark.slow
@pytest.mark.parametrize("network,start,goal", MISSIONS)
def test_the_goal_is_reached_along_the_planned_branches(fly, network, start, goal):
    summary, records, plan = fly(network, start, goal)
    assert summary.final_state == "done" and summary.goal_reached and summary.success, summary
    assert summary.pipes_taken == list(plan.pipes)
    truths = [r for r in records if r["type"] == "truth"]
    assert truths and truths[-1]["route"] == list(plan.pipes)


@pytest.mark.slow
@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_each_fault_ends_in_its_documented_state(fly, kind):
    summary, records, _ = fly("maze2d", "IN", "GOAL", {kind: 20.0})
    assert summary.final_state == EXPECTED_END[kind], summary
    if EXPECTED_END[kind] != "done":
        assert not summary.goal_reached and summary.faults
    # nothing lost: the log parses to its end, every command once, the summary last
    assert records[0]["type"] == "meta" and records[-1]["name"] == "summary"
    commands = [command_from_dict(r) for r in records if r["type"] == "command"]
    assert commands, "no command in the log"
    states = [r["name"] for r in records if r["type"] == "state"]
    assert states[-1] == summary.final_state


def test_a_steer_left_out_takes_the_other_branch_and_is_seen(fly):
    # the plan's J2 steer made a passive pass: the straight tip grows on into S2 and
    # the IMU, once the tip section lies in that pipe, is nearer S2 than M3
    def no_steer_at_j2(plan):
        return dataclasses.replace(plan, decisions=tuple(
            dataclasses.replace(d, kind="passive", spool_angles=None) if d.junction == "J2"
            else d for d in plan.decisions))

    summary, _, _ = fly("maze2d", "IN", "GOAL", edit=no_steer_at_j2)
    assert summary.final_state == "aborted" and summary.reason == "wrong_branch", summary
    assert summary.wrong_branch == ["J2", "M3", "S2"]
    assert summary.pipes_taken == ["M1", "M2", "S2"]


def _states(records):
    return [r["name"] for r in records if r["type"] == "state"]


def _brace_commands(records):
    return [r["fields"]["extend"] for r in records
            if r["type"] == "command" and r["command"] == "Brace"]


@pytest.mark.parametrize("grip", [True, False], ids=["brace-grips", "brace-slips"])
def test_the_anti_gravity_branch_follows_its_unbraced_plan(fly, grip):
    # the default body holds the pure up steer unbraced (no roll torque in the roll
    # model, docs/planner.md), so the plan does not brace and the brace plays no part
    summary, records, plan = fly("antigravity", "IN", "UP_END", grip=grip)
    assert [(d.junction, d.brace) for d in plan.steers] == [("ELBOW", False)]
    assert summary.success and summary.pipes_taken == ["FEED", "UP"], summary
    names = _states(records)
    assert "hold" not in names and "brace" not in names
    assert names[names.index("steer"):names.index("steer") + 3] == ["steer", "verify",
                                                                      "grow_through"]
    assert True not in _brace_commands(records)


def test_a_body_soft_in_torsion_braces_on_the_anti_gravity_branch_and_succeeds(fly, soft_roll):
    summary, records, plan = fly("antigravity", "IN", "UP_END", robot=soft_roll)
    assert [(d.junction, d.brace) for d in plan.steers] == [("ELBOW", True)]
    assert summary.success and summary.pipes_taken == ["FEED", "UP"], summary
    names = _states(records)
    i = names.index("hold")
    assert names[i:i + 4] == ["hold", "brace", "steer", "verify"]
    braces = _brace_commands(records)
    assert True in braces and braces[-1] is False  # extended, then released


def test_without_a_gripping_brace_it_fails_safely(fly, soft_roll):
    summary, records, _ = fly("antigravity", "IN", "UP_END", grip=False, robot=soft_roll)
    assert summary.final_state == "aborted" and not summary.goal_reached
    assert "UP" not in summary.pipes_taken  # never grew into the branch
    last = [r for r in records if r["type"] == "command"][-3:]
    assert {"command": "StopMotors", "fields": {}} in [
        {"command": r["command"], "fields": r["fields"]} for r in last]


def test_same_seed_same_log(fly, tmp_path):
    fly("lab3d", "IN", "OUT", seed=3, log=tmp_path / "a.jsonl")
    fly("lab3d", "IN", "OUT", seed=3, log=tmp_path / "b.jsonl")
    a, b = (tmp_path / "a.jsonl").read_text(), (tmp_path / "b.jsonl").read_text()
    assert a == b and len(a.splitlines()) > 100
