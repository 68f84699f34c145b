"""The dry run's shared clock (hardware_io.clock): a stall of the process or a world
that falls behind does not look like a lost link; a host that really stops its
heartbeat still trips the dead man. Stalls are injected as jumps of a fake wall clock."""

from __future__ import annotations

import time

import pytest

from hardware_io import codec as C
from hardware_io.clock import ScaledClock
from hardware_io.firmware import Firmware
from tests.hardware_io.doubles import SensorPort
from tests.hardware_io.test_firmware import connect
from tests.port.contract import poll_until
from vineplan import port as P
from vineplan.errors import InvalidInputError


class Wall:
    """A wall clock the test moves (s)."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_stall_counts_as_one_step_at_most():
    wall = Wall()
    clk = ScaledClock(10.0, max_step_s=0.05, lead_s=1e9, wall=wall)
    times = []
    for _ in range(10):
        wall.t += 0.01
        times.append(clk.now())
    assert times == pytest.approx([0.1 * (i + 1) for i in range(10)])
    wall.t += 30.0                              # the process was not scheduled for 30 s
    assert clk.now() == pytest.approx(1.0 + 0.5)
    assert clk.frozen_s == pytest.approx(29.95)


def test_the_clock_waits_for_the_world():
    wall = Wall()
    clk = ScaledClock(10.0, lead_s=0.5, wall=wall)
    clk.held_to(0.0)
    for _ in range(20):                         # the world computes nothing meanwhile
        wall.t += 0.01
        clk.now()
    assert clk.now() == pytest.approx(0.5) and clk.held_s == pytest.approx(1.5)
    clk.held_to(0.5)
    wall.t += 0.01
    assert clk.now() == pytest.approx(0.6)      # runs on once the world caught up
    clk.release()
    wall.t += 0.04
    assert clk.now() == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [{"speed": 0.0}, {"max_step_s": float("nan")}, {"lead_s": -1}])
def test_bad_clock_settings_are_named(bad):
    with pytest.raises(InvalidInputError, match=next(iter(bad))):
        ScaledClock(**bad)


def _host_and_device(clock):
    """A firmware (0.5 s heartbeat periods, dead man at 2.5 s) and a host talking to it;
    ``live(seconds)`` runs both the way the virtual device's loop and a live host do:
    10 ms wall steps, the host's heartbeat every 0.2 s of the clock."""
    fw = Firmware(SensorPort(), heartbeat_period_s=0.5, heartbeat_timeout_periods=5.0)
    host = connect(fw)
    state = {"hb": -1.0}
    decoder = C.Decoder()

    def take(data):
        host.reports += [f.body for f in decoder.feed(data) if isinstance(f.body, C.StateReport)]

    def live(wall, seconds, heartbeats=True):
        end = wall.t + seconds
        while wall.t < end:
            wall.t += 0.01
            now = clock()
            take(fw.step(now))                  # the device's step first, then its input
            if hasattr(clock, "held_to"):
                clock.held_to(fw.now)
            if heartbeats and now - state["hb"] >= 0.2:
                host.send(P.Heartbeat(), now)
                state["hb"] = now
    return fw, host, live


def test_a_stall_of_both_ends_does_not_trip_the_dead_man_on_the_shared_clock():
    wall = Wall()
    clk = ScaledClock(10.0, wall=wall)
    fw, host, live = _host_and_device(clk)
    live(wall, 1.0)
    wall.t += 2.0                               # both ends stalled: 20 s of a plain x10 clock
    live(wall, 1.0)
    assert fw.latch == "ok" and fw.stats["heartbeat_trips"] == 0
    assert P.Fault.HEARTBEAT_LOST not in host.reports[-1].faults


def test_the_same_stall_on_a_plain_scaled_clock_trips_it():
    wall = Wall()
    t0 = wall.t
    fw, _, live = _host_and_device(lambda: (wall.t - t0) * 10.0)
    live(wall, 1.0)
    wall.t += 2.0
    live(wall, 0.05)
    assert fw.latch == "hb_lost"


def test_a_host_that_stops_its_heartbeat_still_trips_it_on_the_shared_clock():
    wall = Wall()
    clk = ScaledClock(10.0, wall=wall)
    fw, host, live = _host_and_device(clk)
    live(wall, 1.0)
    t_last = clk()
    live(wall, 1.0, heartbeats=False)           # 10 s of the clock without the host
    assert fw.latch == "hb_lost"
    tripped = [r for r in host.reports if P.Fault.HEARTBEAT_LOST in r.faults]
    assert tripped and tripped[0].t_ms / 1000 - t_last <= 2.5 + 0.5


class StallingWall:
    """The monotonic clock plus the stalls injected so far (s)."""

    def __init__(self) -> None:
        self.offset = 0.0

    def __call__(self) -> float:
        return time.monotonic() + self.offset


def test_a_stall_through_the_virtual_device_and_the_link_is_not_a_lost_link(make_device,
                                                                            make_link):
    wall = StallingWall()
    clk = ScaledClock(10.0, wall=wall)
    dev = make_device(clock=clk, heartbeat_period_s=0.5, heartbeat_timeout_periods=5.0)
    link = make_link(dev, clock=clk, auto_heartbeat=False, device_timeout_periods=10.0)

    def beat(tm):
        link.send(P.Heartbeat())
        return False

    link.send(P.Heartbeat())
    poll_until(link, beat, 2.0)
    wall.offset += 60.0                         # 10 min of a plain x10 clock in one jump
    poll_until(link, beat, 2.0)
    assert clk.frozen_s >= 59.0
    assert dev.firmware.latch == "ok" and link.health().lost is None
    # the heartbeat stops for real: the device trips on the same clock
    tm = poll_until(link, lambda tm: P.Fault.HEARTBEAT_LOST in tm.faults, 10.0)
    assert tm is not None and dev.firmware.stats["heartbeat_trips"] == 1
