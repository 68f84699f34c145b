"""The frozen result model (vineplan.plan)."""

from __future__ import annotations

import dataclasses
import json

import pytest

from vineplan.plan import BranchPlan, Decision

ISSUE_KEYS = {"start", "goal", "cost", "length_m", "nodes", "pipes", "decisions", "planner"}
DECISION_KEYS = {"junction", "from_pipe", "to_pipe", "distance_m", "turn_deg", "tip_direction",
                 "brace", "growth_pressure_pa"}


@pytest.fixture
def plan() -> BranchPlan:
    d = Decision("J2", "M2", "M3", 0.3, 0.7853981633974483, (-0.7071, 0.0, 0.7071), True, 1886.8,
                 "active", 0.0, -0.785398)
    return BranchPlan("IN", "GOAL", "default", 3.4, 1.2, ("IN", "J2", "GOAL"), ("M2", "M3"), (d,),
                      0.785398, 0.2356, 0.38, 1886.8, "TransitionGraphPlanner", 0.001, "robot")


def test_to_dict_has_the_issue_keys_and_is_serialisable(plan):
    data = plan.to_dict()
    assert ISSUE_KEYS <= set(data)
    assert DECISION_KEYS <= set(data["decisions"][0])
    assert data["planner"] == {"name": "TransitionGraphPlanner", "time_s": 0.001}
    assert data["decisions"][0]["turn_deg"] == 45.0
    assert json.loads(json.dumps(data)) == data


def test_models_are_frozen(plan):
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.cost = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.decisions[0].brace = False
    assert plan.braces == 1
