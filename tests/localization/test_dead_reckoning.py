"""Dead reckoning: exact on noise-free streams, the half-length odometry, frames, flags."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.localization.helpers import positions, straight_network, truth_positions
from vineplan import port as P
from vineplan.errors import InvalidInputError
from vineplan.localization import ADVANCE_RATIO, DeadReckoning, Flag, make_estimator, run
from vineplan.synthetic import SensorNoise, synthetic_stream

LEVEL_X = (math.cos(-math.pi / 4), 0.0, 0.0, math.sin(-math.pi / 4))  # {imu} y -> world +x


def sample(t: float, released: float, q=LEVEL_X, **kw) -> P.Telemetry:
    imu = P.ImuSample(q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (2e-5, 0.0, -4e-5))
    return P.Telemetry(t=t, imu=imu, released_length_m=released, **kw)


def test_noise_free_lab_system_gives_the_reference_path(lab3d_clean):
    est = run(DeadReckoning(frozen_samples=None), lab3d_clean.telemetry)
    err = np.linalg.norm(positions(est) - truth_positions(lab3d_clean), axis=1)
    assert err.max() < 1e-7
    # and the path is the centreline of the six 45 deg pipes, end to end
    assert np.allclose(est[-1].position, lab3d_clean.path.points[-1], atol=1e-7)
    assert est[-1].arc_m == pytest.approx(1.2, abs=1e-7)


@pytest.mark.parametrize("direction", [(1, 0, 0), (0.3, -0.4, 0.5), (0, 1, -1), (0, 0, 1)])
def test_straight_pipe_gives_its_length(direction):
    net = straight_network(0.73, direction)
    s = synthetic_stream(net, noise=SensorNoise.none(), speed_m_s=0.1)
    est = run(DeadReckoning(frozen_samples=None), s.telemetry)
    assert est[-1].arc_m == pytest.approx(0.73, abs=1e-7)
    assert np.linalg.norm(est[-1].position) == pytest.approx(0.73, abs=1e-7)
    assert np.allclose(est[-1].position, net.nodes["B"].position, atol=1e-7)


def test_tip_advances_half_the_released_length():
    dr = DeadReckoning(frozen_samples=None, max_step_m=1.0)
    dr.update(sample(0.0, 0.0))
    e = dr.update(sample(1.0, 0.2))            # 0.2 m of material released
    assert ADVANCE_RATIO == 0.5
    assert e.position == pytest.approx([0.1, 0.0, 0.0], abs=1e-12)
    assert e.arc_m == pytest.approx(0.1)
    e = dr.update(sample(2.0, 0.1))            # retraction: the tip comes back
    assert e.position == pytest.approx([0.05, 0.0, 0.0], abs=1e-12)


def test_encoder_counts_with_metres_per_count():
    dr = DeadReckoning(frozen_samples=None, metres_per_count=1e-4, max_step_m=1.0)
    dr.update(sample(0.0, 0.0, encoder_count=0))
    e = dr.update(sample(1.0, 999.0, encoder_count=3000))  # released_length ignored
    assert e.arc_m == pytest.approx(0.15)


def test_first_sample_sets_the_reference_length():
    dr = DeadReckoning(frozen_samples=None, origin=(1.0, 2.0, 3.0))
    e = dr.update(sample(0.0, 5.0))   # the spool had released 5 m before the run
    assert e.position == pytest.approx([1.0, 2.0, 3.0])
    e = dr.update(sample(1.0, 5.02))
    assert e.position == pytest.approx([1.01, 2.0, 3.0])


def test_initial_frame_cancels_a_constant_heading_bias(lab3d):
    """The paper's initial pose frame: the magnetometer's yaw bias drops out."""
    noise = SensorNoise(0.0, (0.0, 0.0, 7.0), 0.0, 0.0, 0.0, 0.0, 1e-9, 0.0)
    s = synthetic_stream(lab3d, noise=noise, speed_m_s=0.05, tip_chord_m=0.0)
    est = run(DeadReckoning(frame="initial", frozen_samples=None), s.telemetry)
    assert est[0].heading == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)   # y: first heading
    # truth in the initial frame: origin at the start, first heading along +y, z up
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # +x -> +y
    truth = (truth_positions(s) - truth_positions(s)[0]) @ rot.T
    assert np.abs(positions(est) - truth).max() < 1e-6
    # in the world frame without an anchor the bias stays (about 7 deg of 1.2 m)
    world = run(DeadReckoning(frozen_samples=None), s.telemetry)
    assert np.linalg.norm(world[-1].position - truth_positions(s)[-1]) > 0.05
    # anchoring the yaw on the entry pipe removes it
    anchored = run(DeadReckoning(frozen_samples=None, anchor_heading=(1, 0, 0)), s.telemetry)
    assert np.abs(positions(anchored) - truth_positions(s)).max() < 1e-6


def test_noisy_lab_system_is_reported_not_exact(lab3d, lab3d_noisy):
    est = run(make_estimator("dead-reckoning", lab3d), lab3d_noisy.telemetry)
    err = np.linalg.norm(positions(est) - truth_positions(lab3d_noisy), axis=1)
    assert 1e-3 < err.mean() < 0.05    # drift of odometry scale and heading: mm to cm
    assert not any(e.flags for e in est)


def test_frozen_imu_is_flagged_and_heading_held(lab3d):
    s = synthetic_stream(lab3d, seed=1, imu_freeze=(15.0, 22.0))
    est = run(make_estimator("dead-reckoning", lab3d), s.telemetry)
    frozen = [e.t for e in est if Flag.IMU_FROZEN in e.flags]
    assert frozen and 15.0 < frozen[0] < 15.2 and frozen[-1] == pytest.approx(22.0)
    assert not any(Flag.IMU_FROZEN in e.flags for e in est if e.t < 15.0 or e.t > 22.01)


def test_missing_or_nan_imu_holds_the_heading():
    dr = DeadReckoning(frozen_samples=None, max_step_m=1.0)
    dr.update(sample(0.0, 0.0))
    e = dr.update(P.Telemetry(t=1.0, imu=None, released_length_m=0.2))
    assert Flag.IMU_MISSING in e.flags and e.position == pytest.approx([0.1, 0, 0])
    nan = P.ImuSample((math.nan, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
    e = dr.update(P.Telemetry(t=2.0, imu=nan, released_length_m=0.4))
    assert Flag.IMU_MISSING in e.flags and e.position == pytest.approx([0.2, 0, 0])
    e = dr.update(sample(3.0, 0.6, faults=frozenset({P.Fault.IMU_STALE})))
    assert Flag.IMU_MISSING in e.flags


@pytest.mark.parametrize("bad", [
    {"released_length_m": math.nan},
    {"released_length_m": 1.0},          # a 0.5 m jump of the tip in one sample
    {"released_length_m": 0.001, "faults": frozenset({P.Fault.ENCODER_FAULT})},
])
def test_encoder_faults_are_flagged_and_not_integrated(bad):
    dr = DeadReckoning(frozen_samples=None)
    dr.update(sample(0.0, 0.0))
    imu = sample(0.0, 0.0).imu
    e = dr.update(P.Telemetry(t=1.0, imu=imu, **bad))
    assert Flag.ENCODER_FAULT in e.flags
    assert e.position == pytest.approx([0.0, 0.0, 0.0])


def test_ahrs_fusion_of_raw_sensors(lab3d):
    s = synthetic_stream(lab3d, seed=3)
    est = run(make_estimator("dead-reckoning", lab3d, orientation="ahrs"), s.telemetry)
    truth_h = np.array([r["tip_heading"] for r in s.truth])
    angle = np.degrees(np.arccos(np.clip((np.array([e.heading for e in est]) * truth_h).sum(1),
                                         -1.0, 1.0)))
    assert np.median(angle) < 2.0
    err = np.linalg.norm(positions(est) - truth_positions(s), axis=1)
    assert err.mean() < 0.03


def test_ahrs_needs_the_raw_accelerometer():
    dr = DeadReckoning(orientation="ahrs")
    with pytest.raises(InvalidInputError, match="acceleration"):
        dr.update(sample(0.0, 0.0))


@pytest.mark.parametrize("kwargs", [{"frame": "body"}, {"orientation": "euler"},
                                    {"advance_ratio": 0.0}, {"origin": (0, 0)},
                                    {"anchor_heading": (0, 0, 1)}, {"frozen_samples": 0},
                                    {"pitch_offset_deg": 95.0}, {"pitch_offset_deg": float("nan")},
                                    {"tip_chord_m": -0.01}, {"tip_chord_m": float("inf")},
                                    {"channel_diameter_m": 0.0}, {"channel_diameter_m": "5 cm"},
                                    {"channel_diameter_m": 0.05, "pitch_offset_deg": 6.0}])
def test_bad_options(kwargs):
    with pytest.raises(InvalidInputError):
        DeadReckoning(**kwargs)


def test_nan_time_is_an_error():
    with pytest.raises(InvalidInputError, match="telemetry.t"):
        DeadReckoning().update(sample(math.nan, 0.0))


def test_a_bad_channel_diameter_along_the_arc_names_the_arc():
    dr = DeadReckoning(frozen_samples=None, channel_diameter_m=lambda arc: math.nan)
    with pytest.raises(InvalidInputError, match="channel_diameter_m.*arc 0.000"):
        dr.update(sample(0.0, 0.0))


def test_droop_model_raises_a_level_heading_by_the_play():
    from vineplan.robot import load_robot
    from vineplan.transitions import tip_play

    dr = DeadReckoning(frozen_samples=None, channel_diameter_m=0.048, max_step_m=1.0)
    dr.update(sample(0.0, 0.0))
    e = dr.update(sample(1.0, 0.2))
    play = float(tip_play(load_robot(), 0.048))       # the passive droop is bounded by it
    assert dr.droop == pytest.approx(play)
    assert e.heading == pytest.approx([math.cos(play), 0.0, math.sin(play)], abs=1e-12)
    assert e.position == pytest.approx(0.1 * e.heading, abs=1e-12)


def level_stream(elevation_deg, arcs):
    """Samples of a tip heading along +y at the given elevations (deg), at the arcs (m)."""
    for k, (e, a) in enumerate(zip(elevation_deg, arcs)):
        h = math.radians(e) / 2.0           # about world x: {imu} y -> (0, cos e, sin e)
        yield sample(0.02 * k, 2.0 * a, (math.cos(h), math.sin(h), 0.0, 0.0))


def test_droop_steps_find_a_step_not_a_ramp_nor_a_turn():
    from vineplan.localization import DroopSteps

    arcs = np.arange(60) * 4e-4                       # 0.4 mm a sample
    flat = np.full(60, -6.1)
    cases = {
        "step": np.where(np.arange(60) < 40, -6.1, -4.0),
        "ramp": np.where(np.arange(60) < 40, -6.1, -6.1 + 500.0 * (arcs - arcs[40])),  # 0.5 deg/mm
        "flat": flat,
    }
    found = {}
    for name, el in cases.items():
        ds = DroopSteps()
        steps = [ds.push(a, np.array([0.0, math.cos(math.radians(e)), math.sin(math.radians(e))]))
                 for a, e in zip(arcs, el)]
        found[name] = [s for s in steps if s is not None]
    assert found["step"] == [pytest.approx(math.radians(2.1), abs=1e-9)]
    assert found["ramp"] == [] and found["flat"] == []
    # the same step after a turning stretch (a sharp corner's heading) is a turn's
    ds = DroopSteps()
    yaw = np.radians(np.where(np.arange(60) < 40, 0.5 * np.arange(60), 20.0))
    el = np.radians(cases["step"])
    turned = [ds.push(a, np.array([np.cos(e) * np.sin(y), np.cos(e) * np.cos(y), np.sin(e)]))
              for a, e, y in zip(arcs, el, yaw)]
    assert all(s is None for s in turned)


def test_an_estimated_droop_follows_a_narrowing_and_keeps_the_path_level():
    """A level pipe whose tip is raised from the widest play to 4 deg after 16 mm: the
    estimate keeps the path level (the heading of a channel as wide as the body first,
    the step found and the samples after it redone)."""
    from vineplan.robot import load_robot
    from vineplan.transitions import tip_play

    widest = math.degrees(float(tip_play(load_robot(), load_robot().body_diameter)))
    n = 100
    arcs = np.arange(n) * 4e-4
    el = np.where(np.arange(n) < 40, -widest, -4.0)
    dr = DeadReckoning(frozen_samples=None, channel_diameter_m="estimate")
    est = [dr.update(tm) for tm in level_stream(el, arcs)]
    assert len(dr.droop_steps) == 1
    assert dr.play == pytest.approx(math.radians(4.0), abs=1e-6)
    assert est[-1].position[2] == pytest.approx(0.0, abs=1e-6)
    assert est[-1].position[1] == pytest.approx(arcs[-1], abs=1e-6)
