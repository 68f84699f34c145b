"""Fixtures: bundled networks planned once, and the rail double behind the link-fault wrapper."""

from __future__ import annotations

import pytest

from tests.supervisor.rail_robot import RailRobot
from vineplan.fault_injection import LINK_FAULTS, LinkFaults
from vineplan.network.io import load_network
from vineplan.planner import plan_route

#: (network, start, goal) dry-run missions, the paper's set-ups
MISSIONS = {"maze2d": ("IN", "GOAL"), "antigravity": ("IN", "UP_END")}


@pytest.fixture(scope="session")
def planned(robot):
    """{name: (network, plan)} for :data:`MISSIONS`."""
    out = {}
    for name, (start, goal) in MISSIONS.items():
        net = load_network(name)
        out[name] = (net, plan_route(net, robot, start, goal))
    return out


@pytest.fixture(scope="session")
def braced(planned):
    """(network, plan) of the anti-gravity branch: its up steer is made vented and the
    vented body cannot hold it unbraced, so the plan holds, braces, steers, grows
    through, releases (the paper's sequence, Sec. VII-C)."""
    net, plan = planned["antigravity"]
    assert any(d.brace for d in plan.decisions), "the anti-gravity plan no longer braces"
    return net, plan


def make_port(robot, network, start, faults=None, *, brace_works=True, seed=0):
    """The rail double with robot faults, wrapped for link faults (kind -> port time)."""
    faults = dict(faults or {})
    link = {k: t for k, t in faults.items() if k in LINK_FAULTS}
    world = {k: t for k, t in faults.items() if k not in LINK_FAULTS}
    return LinkFaults(RailRobot(robot, network, start, faults=world, brace_works=brace_works,
                                seed=seed), link, seed=seed)
