"""The live progress view and the summary count the plan's changes of heading (its
decisions, passive passes included), not the supervisor's legs (which add the junctions
the route goes straight through)."""

from __future__ import annotations

import io
import types

import pytest

from vineplan.cli.mission import Progress, format_summary
from vineplan.mission import heading_changes, legs_from_plan


@pytest.fixture(scope="module")
def maze_legs(plans, robot):
    net, plan = plans("maze2d", "IN", "GOAL")
    return plan, legs_from_plan(plan, robot, net)


def _line(legs, k, state="passive"):
    sup = types.SimpleNamespace(
        legs=legs, k=k, tm=None, arc_m=0.1, state=types.SimpleNamespace(value=state),
        port=types.SimpleNamespace(now=lambda: 1.0), cfg=types.SimpleNamespace(link_timeout_s=0.5))
    out = io.StringIO()
    Progress(out)(sup)
    return out.getvalue()


def test_the_progress_counts_the_plans_changes_of_heading(maze_legs):
    plan, legs = maze_legs
    # maze IN -> GOAL: 7 legs (J1..J7), of which J2, J4, J7 are the plan's decisions
    assert len(legs) == 7 and [g.junction for g in legs if g.decision is not None] == [
        d.junction for d in plan.decisions] == ["J2", "J4", "J7"]
    assert "change of heading 1/3" in _line(legs, 0)
    assert "change of heading 1/3" in _line(legs, 1)   # J1 passed straight: still J2 ahead
    assert "change of heading 2/3" in _line(legs, 2)   # J2 steered: J4 next
    assert "change of heading 3/3" in _line(legs, 5)
    assert "change of heading 3/3" in _line(legs, 7, "done")
    assert [heading_changes(legs, k) for k in (0, 2, 4, 7)] == [(1, 3), (2, 3), (3, 3), (3, 3)]


def test_the_summary_says_changes_of_heading_and_junctions(fly):
    summary, _, _ = fly("maze2d", "IN", "GOAL")
    data = summary.to_json()
    assert data["changes_of_heading"] == data["changes_of_heading_planned"] == 3
    assert data["junctions"] == data["legs"] == 7
    text = format_summary(data)
    assert "changes of heading : 3 of 3 (junctions passed: 7 of 7)" in text
