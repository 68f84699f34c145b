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
def braced(soft_roll):
    """(network, plan) of the anti-gravity branch for the body soft in torsion: its up
    steer needs the brace, so the plan holds, braces, steers, grows through, releases
    (the default body holds that steer unbraced and its plan never braces)."""
    net = load_network("antigravity")
    plan = plan_route(net, soft_roll, *MISSIONS["antigravity"])
    assert any(d.brace for d in plan.decisions), "the soft-roll plan no longer braces"
    return net, plan


def make_port(robot, network, start, faults=None, *, brace_works=True, seed=0):
    """The rail double with robot faults, wrapped for link faults (kind -> port time)."""
    faults = dict(faults or {})
    link = {k: t for k, t in faults.items() if k in LINK_FAULTS}
    world = {k: t for k, t in faults.items() if k not in LINK_FAULTS}
    return LinkFaults(RailRobot(robot, network, start, faults=world, brace_works=brace_works,
                                seed=seed), link, seed=seed)
