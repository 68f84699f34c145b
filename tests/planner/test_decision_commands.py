"""Each planned decision carries the spool angles the supervisor sends (from the IK)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vineplan import kinematics
from vineplan.network.io import load_network
from vineplan.planner import plan_route


@pytest.mark.parametrize(("name", "start", "goal"), [("maze2d", "IN", "GOAL"), ("antigravity", "IN", "UP_END")])
def test_decisions_carry_ik_spool_angles(robot, name, start, goal):
    plan = plan_route(load_network(name), robot, start, goal)
    assert plan.steers
    for d in plan.steers:
        assert d.ik_status.startswith("reachable"), d
        expected = kinematics.spool_angles(robot, d.theta, d.beta)
        np.testing.assert_allclose(d.spool_angles, expected, atol=1e-5)
        # the right turns of the maze wind motor 0 (right); the up branch winds motor 2 (up)
        assert int(np.argmax(d.spool_angles)) == (0 if name == "maze2d" else 2)
    data = json.loads(json.dumps(plan.to_dict()))
    steered = [d for d in data["decisions"] if d["kind"] != "passive"]
    assert len(steered[0]["spool_angles"]) == 3 and steered[0]["ik_reachable"] is True
    # a passive pass is no command
    assert all(d["spool_angles"] is None for d in data["decisions"] if d["kind"] == "passive")


def test_without_ik_there_is_no_command(robot):
    plan = plan_route(load_network("maze2d"), robot, "IN", "GOAL", check_ik=False)
    assert all(d.spool_angles is None and d.ik_status == "" for d in plan.decisions)
