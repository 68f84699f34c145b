"""Growth by eversion: tip = half the released material, capstan stall, dead ends."""

from __future__ import annotations

import math

import pytest

import vineplan
from sims import SensorConfig
from vineplan import growth
from vineplan import port as P

from tests.sims.conftest import grow_to, keep_alive


@pytest.mark.parametrize("rate", [0.01, 0.02, 0.05])
def test_straight_growth_advances_the_tip_half_the_released_material(make_sim, rate):
    sim = make_sim("antigravity")
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    start = sim.truth()
    sim.send(P.Feed(rate))
    tm = keep_alive(sim, 10.0)
    end = sim.truth()
    released = end.released_m - start.released_m
    assert released == pytest.approx(rate * 10.0, rel=1e-6)
    assert end.arc_m - start.arc_m == pytest.approx(0.5 * released, rel=1e-9)
    moved = [b - a for a, b in zip(start.tip_position, end.tip_position)]
    assert math.hypot(*moved) == pytest.approx(0.5 * released, rel=1e-9)   # straight pipe
    # the encoder counts the material, at its resolution
    cpm = SensorConfig().encoder_counts_per_m
    assert tm.released_length_m == pytest.approx(end.released_m, abs=1.0 / cpm)
    assert tm.encoder_count == math.floor(end.released_m * cpm + 1e-9)


def test_no_growth_without_pressure(make_sim):
    sim = make_sim("antigravity")
    sim.send(P.Feed(0.02))
    tm = keep_alive(sim, 5.0)
    assert sim.truth().arc_m == 0.0 and tm.released_length_m == 0.0
    assert sim.truth().blocked == "pressure"


def _bends_needed(robot, n_bends):
    mu_phi = robot.wall_friction * math.radians(45.0) * n_bends
    return growth.growth_pressure(robot, growth.tail_tension(robot, mu_phi, friction=1.0))


def test_growth_stalls_when_the_tail_tension_exceeds_what_the_pressure_gives(make_sim, robot):
    """lab3d: five 45 deg connectors. A pressure between what two and three bends need
    grows the body through the second connector's bend and stalls right after the third,
    at the capstan figure of vineplan.growth (one implementation)."""
    two, three = _bends_needed(robot, 2), _bends_needed(robot, 3)
    sim = make_sim("lab3d")
    sim.send(P.SetPressure(0.5 * (two + three)))
    keep_alive(sim, 3.0)
    grow_to(sim, 1.2, timeout_s=200.0)
    tr = sim.truth()
    assert tr.blocked == "pressure"
    assert tr.route == ("P1", "P2", "P3", "P4")
    c3 = 0.6   # arc of the third connector: three 0.2 m pipes
    assert c3 < tr.arc_m < c3 + 0.01
    # and the released length the telemetry shows stops growing with it
    before = sim.step(0.1).released_length_m
    sim.send(P.Feed(0.02))
    assert keep_alive(sim, 3.0).released_length_m == before


def test_more_pressure_grows_through(make_sim, robot):
    sim = make_sim("lab3d")
    sim.send(P.SetPressure(_bends_needed(robot, 5) + 100.0))
    keep_alive(sim, 3.0)
    grow_to(sim, 2.0, timeout_s=300.0)
    tr = sim.truth()
    assert tr.route == ("P1", "P2", "P3", "P4", "P5", "P6")
    assert tr.blocked == "dead_end"
    assert tr.arc_m == pytest.approx(vineplan.load_network("lab3d").total_length, abs=1e-3)


def test_dead_end_stops_growth(make_sim):
    sim = make_sim("antigravity")
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    grow_to(sim, 5.0)
    tr = sim.truth()
    assert tr.blocked == "dead_end" and tr.route == ("FEED", "STRAIGHT")
    assert tr.arc_m == pytest.approx(0.6, abs=1e-9)
    assert tr.released_m == pytest.approx(1.2, abs=1e-9)


def test_retracting_reels_the_tip_back(make_sim):
    sim = make_sim("antigravity")
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    grow_to(sim, 0.4)
    sim.send(P.Feed(-0.02))
    keep_alive(sim, 15.0)
    tr = sim.truth()
    assert tr.arc_m == pytest.approx(0.25, abs=1e-3) and tr.route == ("FEED",)
