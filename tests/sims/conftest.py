"""Fixtures of the simulator tests: a simulator factory and host-side helpers."""

from __future__ import annotations

from pathlib import Path

import pytest

import vineplan
from sims import SensorConfig, VineSim
from sims.script import Script, ScriptStep, load_script, run_script
from vineplan import port as P

SCRIPTS = Path(__file__).resolve().parents[2] / "sims" / "scripts"


@pytest.fixture(scope="session")
def maze():
    return vineplan.load_network("maze2d")


@pytest.fixture(scope="session")
def antigravity():
    return vineplan.load_network("antigravity")


@pytest.fixture
def make_sim(robot):
    """``make_sim(network, **options)``: a fresh VineSim on the default robot, ideal
    sensors unless ``sensors`` is given; closed after the test."""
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
    """Advance ``seconds`` of simulated time as a host would: a Heartbeat every ``every``
    s; returns the last telemetry report."""
    end = sim.now() + seconds
    last = None
    while sim.now() < end - 1e-9:
        sim.send(P.Heartbeat())
        tm = sim.step(min(every, end - sim.now()))
        last = tm or last
    return last


def grow_to(sim: VineSim, arc_m: float, rate: float = 0.02, timeout_s: float = 300.0) -> None:
    """Feed until the tip's true arc reaches ``arc_m`` (then hold the feed)."""
    sim.send(P.Feed(rate))
    end = sim.now() + timeout_s
    while sim.truth().arc_m < arc_m - 1e-9 and sim.now() < end:
        remaining = (arc_m - sim.truth().arc_m) / (0.5 * rate)
        keep_alive(sim, max(0.02, min(0.2, remaining)))
        if sim.truth().blocked:
            break
    sim.send(P.Feed(0.0))


def script(name: str) -> Script:
    return load_script(SCRIPTS / f"{name}.jsonl")


def without(sc: Script, *kinds: type) -> Script:
    """The script without its commands of the given types."""
    return Script(tuple(s for s in sc.steps if not isinstance(s.command, kinds)), sc.end_t)


def play(sim: VineSim, sc: Script, **options) -> list[P.Telemetry]:
    """Run a script on the simulator; returns every telemetry report."""
    reports: list[P.Telemetry] = []
    run_script(sim, sc, on_telemetry=reports.append, **options)
    return reports


__all__ = ["SCRIPTS", "Script", "ScriptStep", "grow_to", "keep_alive", "play", "script", "without"]
