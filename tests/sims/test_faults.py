"""Every injected fault shows in the telemetry, as it would on the hardware."""

from __future__ import annotations

import math

import pytest

import sims
from vineplan import port as P
from vineplan.errors import InvalidInputError

from tests.sims.conftest import grow_to, keep_alive


def _growing(make_sim, network="antigravity", **options):
    sim = make_sim(network, **options)
    sim.send(P.SetPressure(5500.0))
    keep_alive(sim, 2.0)
    return sim


def _imu_pitch_deg(tm):
    """Angle (deg) of the tip's forward axis (y of {imu}) above the horizontal."""
    w, x, y, z = tm.imu.orientation
    fwd_z = 2 * (y * z + w * x)
    return math.degrees(math.asin(max(-1.0, min(1.0, fwd_z))))


def test_motor_stall_shows_as_stalled_motor_and_no_motion(make_sim):
    sim = make_sim(faults=[sims.MotorStall(motor=0, at_t=1.0)])
    keep_alive(sim, 1.5)
    before = sim.truth().spool_angles[0]
    sim.send(P.MotorPWM(0, 1.0, 2.0))
    tm = keep_alive(sim, 1.0)
    assert tm.motors[0].running and tm.motors[0].stalled
    assert P.Fault.MOTOR_STALL in tm.faults
    assert sim.truth().spool_angles[0] == before


def test_a_healthy_motor_does_not_stall_in_free_motion(make_sim):
    sim = make_sim()
    sim.send(P.MotorPWM(0, 1.0, 2.0))
    tm = keep_alive(sim, 1.0)
    assert tm.motors[0].running and not tm.motors[0].stalled and not tm.faults


def test_tendon_snap_the_motor_runs_free_and_the_tip_relaxes(make_sim, antigravity):
    sim = make_sim(antigravity, start_arc=0.29)
    sim.send(P.Brace(True))
    keep_alive(sim, 6.0)
    sim.send(P.MotorPWM(2, 1.0, 8.0))
    up = keep_alive(sim, 8.5)
    assert _imu_pitch_deg(up) > 40.0                     # steered up at the elbow
    sim.applied_faults.clear()
    sim._pending = [sims.TendonSnap(motor=2)]            # noqa: SLF001 - inject now
    sim.send(P.MotorPWM(2, 1.0, 8.0))
    tm = keep_alive(sim, 2.0)
    assert tm.motors[2].running and not tm.motors[2].stalled
    assert _imu_pitch_deg(tm) < 0.0                      # fell back onto the floor
    assert sim.truth().tensions[2] == 0.0


def test_pressure_leak_pressure_falls_and_growth_stops(make_sim):
    sim = _growing(make_sim, faults=[sims.PressureLeak(leak_per_s=10.0, at_arc=0.1)])
    grow_to(sim, 0.3, timeout_s=60.0)
    sim.send(P.Feed(0.02))
    tm = keep_alive(sim, 2.0)
    assert tm.pressure_pa < 1500.0
    assert P.Fault.PRESSURE_LOW in tm.faults
    assert sim.truth().blocked == "pressure"
    assert 0.1 <= sim.truth().arc_m < 0.11


@pytest.mark.parametrize("fault", [sims.ImuFrozen(at_t=1.0), sims.ImuNan(at_t=1.0)])
def test_imu_faults_are_flagged_stale(make_sim, fault):
    sim = make_sim(faults=[fault])
    healthy = keep_alive(sim, 0.9)
    assert P.Fault.IMU_STALE not in healthy.faults
    sim.send(P.MotorPWM(0, 1.0, 5.0))                    # the tip moves: samples must change
    tm = keep_alive(sim, 1.0)
    assert P.Fault.IMU_STALE in tm.faults
    if isinstance(fault, sims.ImuNan):
        assert not tm.imu.is_finite()
    else:
        assert tm.imu == sim.step(0.1).imu


def test_encoder_slip_released_length_falls_behind_the_feed(make_sim):
    sim = _growing(make_sim, faults=[sims.EncoderSlip(fraction=0.5, at_t=0.0)])
    sim.send(P.Feed(0.02))
    tm = keep_alive(sim, 10.0)
    assert sim.truth().released_m == pytest.approx(0.2, rel=1e-6)
    assert tm.released_length_m == pytest.approx(0.1, abs=1e-3)


def test_obstruction_stalls_growth_until_the_pressure_beats_it(make_sim, robot):
    sim = _growing(make_sim, faults=[sims.ObstructionFault(at_arc=0.1, length_m=0.05,
                                                           resistance_n=6.0)])
    grow_to(sim, 0.3, timeout_s=60.0)
    sim.send(P.Feed(0.02))
    held = keep_alive(sim, 1.0).released_length_m
    assert sim.truth().blocked == "pressure" and sim.truth().arc_m == pytest.approx(0.1, abs=2e-3)
    assert keep_alive(sim, 2.0).released_length_m == held      # the telemetry shows the stall
    sim.send(P.SetPressure(robot.max_pressure))                # 15 kPa: 14.7 N > 6.3 N
    grow_to(sim, 0.3, timeout_s=60.0)
    assert sim.truth().arc_m >= 0.3


def test_environment_obstruction_on_a_pipe(make_sim):
    sim = _growing(make_sim, obstructions=[sims.Obstruction("FEED", 0.2, 0.25, 6.0)])
    grow_to(sim, 0.3, timeout_s=60.0)
    sim.send(P.Feed(0.02))
    keep_alive(sim, 0.5)
    assert sim.truth().blocked == "pressure" and sim.truth().arc_m == pytest.approx(0.2, abs=2e-3)


def test_tip_wedged_at_the_next_junction(make_sim):
    sim = _growing(make_sim, faults=[sims.TipWedged(at_arc=0.2)])
    grow_to(sim, 0.5, timeout_s=60.0)
    tr = sim.truth()
    assert tr.blocked == "wedged" and tr.arc_m == pytest.approx(0.3, abs=1e-9)
    held = keep_alive(sim, 0.5).released_length_m
    sim.send(P.Feed(0.02))
    assert keep_alive(sim, 2.0).released_length_m == held


def test_brace_that_fails_to_grip_lets_the_body_roll(make_sim, antigravity):
    sim = make_sim(antigravity, start_arc=0.29, faults=[sims.BraceNoGrip()])
    sim.send(P.Brace(True))
    tm = keep_alive(sim, 6.0)
    assert tm.brace is P.BraceState.EXTENDED and tm.brace_grip is None   # no grip sensing
    sim.send(P.MotorPWM(2, 1.0, 8.0))
    keep_alive(sim, 8.5)
    assert abs(math.degrees(sim.truth().roll)) > 45.0
    assert not sim.truth().braced


@pytest.mark.parametrize("make", [lambda: sims.MotorStall(motor=3),
                                  lambda: sims.EncoderSlip(fraction=1.5)])
def test_bad_fault_parameters_are_refused(make):
    with pytest.raises(InvalidInputError):
        make()
