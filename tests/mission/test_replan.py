"""Re-planning from the node ahead of a wrong branch."""

from __future__ import annotations

from vineplan.mission import replan_from
from vineplan.network.io import load_network


def test_replan_from_the_node_ahead(robot):
    net = load_network("maze2d")
    dead = replan_from(net, robot, ("J1", "M2", "S1"), "GOAL")
    assert dead["from"] == "X1" and dead["feasible"] is False and "X1" in dead["reason"]
    # had the tip gone down M3 from J3 the wrong way round, J2 is ahead and GOAL reachable
    on = replan_from(net, robot, ("J3", "M4", "M3"), "GOAL")
    assert on["from"] == "J2" and on["feasible"] is True
    assert on["pipes"][0] == "M3" and on["pipes"][-1] == "M8"
