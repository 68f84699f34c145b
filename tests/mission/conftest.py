"""Fixtures: dry-run missions through the simulator (sims.VineSim)."""

from __future__ import annotations

import pytest

from vineplan.fault_injection import LINK_FAULTS, LinkFaults
from vineplan.mission import run_mission
from vineplan.network.io import load_network
from vineplan.planner import plan_route
from vineplan.recording import read_recording
from vineplan.supervisor import SupervisorConfig

SIM_FAULTS = {"motor-stall": "MotorStall", "tendon-snap": "TendonSnap",
              "pressure-leak": "PressureLeak", "imu-freeze": "ImuFrozen"}


@pytest.fixture(scope="session")
def plans(robot):
    """plans(network, start, goal, model=default robot) -> (network, plan), each planned once."""
    cache = {}

    def get(name, start, goal, model=None):
        model = model or robot
        key = (name, start, goal, model)
        if key not in cache:
            net = load_network(name)
            cache[key] = (net, plan_route(net, model, start, goal))
        return cache[key]
    return get


@pytest.fixture
def fly(robot, plans, tmp_path):
    """fly(network, start, goal, faults={kind: t}, seed=0, grip=True, robot=default,
    edit=None, config=None, **run_mission options) -> (summary, records, plan);
    ``edit(plan) -> plan`` changes the plan flown; ``config`` replaces the supervisor's
    (default: the simulator's installed tendon slack)."""
    import sims
    from sims.device import installed_spool_angles

    default = robot

    def run(name, start, goal, faults=None, *, seed=0, grip=True, log=None, robot=None,
            edit=None, config=None, **kw):
        robot = robot or default
        net, plan = plans(name, start, goal, robot)
        plan = edit(plan) if edit is not None else plan
        faults = dict(faults or {})
        world = []
        for kind, t in faults.items():
            if kind in SIM_FAULTS:
                cls = getattr(sims, SIM_FAULTS[kind])
                motors = {"motor-stall": (0, 1, 2), "tendon-snap": (0, 2)}.get(kind)
                world += [cls(at_t=t, motor=m) for m in motors] if motors else [cls(at_t=t)]
        if not grip:
            world.append(sims.BraceNoGrip())
        sim = sims.VineSim(robot, net, start=start, seed=seed, faults=world)
        port = LinkFaults(sim, {k: t for k, t in faults.items() if k in LINK_FAULTS}, seed=seed)
        log = log or tmp_path / "log.jsonl"
        summary = run_mission(plan, robot, net, port, log,
                              config=config or SupervisorConfig(
                                  spool_start=installed_spool_angles(robot)),
                              truth=lambda: sim.truth().to_record(), **kw)
        return summary, list(read_recording(log)), plan
    return run
