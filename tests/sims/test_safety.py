"""Device-side safety as the firmware does it: durations, heartbeat watchdog, e-stop."""

from __future__ import annotations

import pytest

from sims import VineSim
from tests.sims.conftest import keep_alive
from vineplan import port as P
from vineplan.errors import InvalidInputError


def test_capabilities_carry_the_heartbeat_period(robot):
    sim = VineSim(robot, "maze2d", heartbeat_period_s=0.25)
    assert sim.capabilities.heartbeat_period_s == 0.25
    assert sim.capabilities.ground_truth and not sim.capabilities.spool_encoders


def test_lost_heartbeat_stops_motors_and_feed_and_latches_until_rearm(make_sim):
    sim = make_sim("antigravity", heartbeat_period_s=0.5)
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    sim.send(P.Feed(0.02))
    sim.send(P.MotorPWM(0, 1.0, 30.0))
    sim.send(P.Heartbeat())
    # no more heartbeats: tripped after three periods
    tm = sim.run_until(lambda tm: P.Fault.HEARTBEAT_LOST in tm.faults, 5.0)
    assert tm is not None and 1.5 - 1e-6 <= tm.t - 2.0 <= 1.5 + 0.03
    assert not any(m.running for m in tm.motors)
    arc = sim.truth().arc_m
    sim.step(2.0)
    assert sim.truth().arc_m == arc                      # the feed is held
    sim.send(P.Heartbeat())
    sim.send(P.MotorPWM(0, 1.0, 5.0))                    # refused while latched
    tm = sim.step(0.1)
    assert P.Fault.HEARTBEAT_LOST in tm.faults and not tm.motors[0].running
    sim.send(P.Rearm())
    sim.send(P.Heartbeat())
    sim.send(P.MotorPWM(0, 1.0, 5.0))
    tm = sim.step(0.1)
    assert P.Fault.HEARTBEAT_LOST not in tm.faults and tm.motors[0].running


def test_no_watchdog_before_the_first_heartbeat(make_sim):
    sim = make_sim()
    assert P.Fault.HEARTBEAT_LOST not in sim.step(5.0).faults


def test_estop_holds_the_feed_until_rearmed(make_sim):
    sim = make_sim("antigravity")
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    sim.send(P.EStop())
    sim.send(P.Feed(0.02))
    keep_alive(sim, 2.0)
    assert sim.truth().arc_m == 0.0
    sim.send(P.Rearm())
    sim.send(P.Feed(0.02))
    keep_alive(sim, 2.0)
    assert sim.truth().arc_m == pytest.approx(0.02, abs=1e-9)


def test_a_new_pwm_replaces_the_running_one(make_sim):
    sim = make_sim()
    sim.send(P.MotorPWM(1, 1.0, 10.0))
    sim.step(0.5)
    sim.send(P.MotorPWM(1, -0.5, 0.2))
    assert sim.step(0.1).motors[1].duty == -0.5
    assert not sim.step(0.2).motors[1].running


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "x"])
def test_poll_refuses_a_bad_timeout(make_sim, bad):
    with pytest.raises(InvalidInputError, match="timeout_s"):
        make_sim().poll(bad)


def test_unknown_start_is_a_clear_error(robot):
    with pytest.raises(InvalidInputError, match="start"):
        VineSim(robot, "maze2d", start="J3")               # three pipes: which one?
    from vineplan.errors import UnknownIdError
    with pytest.raises(UnknownIdError):
        VineSim(robot, "maze2d", start="NOPE")
