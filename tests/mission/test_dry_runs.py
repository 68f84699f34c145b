"""End-to-end dry runs through the simulator: every bundled network to every feasible
goal, one run per fault kind, the anti-gravity branch with and without its brace, and
the same log from the same seed."""

from __future__ import annotations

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


def test_the_anti_gravity_branch_braces_and_succeeds(fly):
    summary, records, _ = fly("antigravity", "IN", "UP_END")
    assert summary.success and summary.pipes_taken == ["FEED", "UP"]
    names = [r["name"] for r in records if r["type"] == "state"]
    i = names.index("hold")
    assert names[i:i + 4] == ["hold", "brace", "steer", "verify"]
    braces = [r["fields"]["extend"] for r in records
              if r["type"] == "command" and r["command"] == "Brace"]
    assert True in braces and braces[-1] is False  # extended, then released


def test_without_a_gripping_brace_it_fails_safely(fly):
    summary, records, _ = fly("antigravity", "IN", "UP_END", grip=False)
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
