"""Fixtures of the simulator tests: networks, a simulator factory, helpers."""

from __future__ import annotations

import pytest

import vineplan
from sims import SensorConfig, VineSim
from vineplan import port as P


@pytest.fixture(scope="session")
def maze():
    return vineplan.load_network("maze2d")


@pytest.fixture(scope="session")
def antigravity():
    return vineplan.load_network("antigravity")


@pytest.fixture
def make_sim(robot):
    """``make_sim(network, **options)``: a fresh VineSim on the default robot."""
    made = []

    def make(network="maze2d", **options):
        options.setdefault("sensors", SensorConfig.ideal())
        sim = VineSim(robot, network, **options)
        made.append(sim)
        return sim

    yield make
    for sim in made:
        sim.close()


def keep_alive(sim: VineSim, seconds: float, every: float = 0.2) -> P.Telemetry | None:
    """Advance ``seconds`` of simulated time, sending a Heartbeat every ``every`` s."""
    end = sim.now() + seconds
    last = None
    while sim.now() < end - 1e-9:
        sim.send(P.Heartbeat())
        tm = sim.step(min(every, end - sim.now()))
        last = tm or last
    return last
