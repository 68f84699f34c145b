"""Streams in (recording, CSV), errors out; the paper's tracking error."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vineplan.errors import InvalidInputError, ModelFileError, OutputFileError
from vineplan.localization import make_estimator, run
from vineplan.localization_eval import (
    Stream,
    evaluate,
    heading_error,
    localize,
    plot_localization,
    read_stream,
    write_csv_stream,
)
from vineplan.route_geometry import closest_distances


@pytest.fixture(scope="module")
def short(lab3d):
    from vineplan.synthetic import synthetic_stream

    return synthetic_stream(lab3d, seed=11, speed_m_s=0.1)


def test_recording_round_trip_gives_the_same_estimates(tmp_path, lab3d, short):
    path = short.write(tmp_path / "run.jsonl")
    stream = read_stream(path)
    assert stream.meta["network"] == "lab3d" and stream.has_truth
    assert stream.telemetry == short.telemetry
    a = run(make_estimator("map", lab3d, seed=1), short.telemetry)
    b = run(make_estimator("map", lab3d, seed=1), stream.telemetry)
    assert np.array_equal([e.position for e in a], [e.position for e in b])


def test_csv_round_trip(tmp_path, lab3d, short):
    path = write_csv_stream(Stream(short.telemetry, short.truth), tmp_path / "run.csv")
    stream = read_stream(path)
    assert len(stream.telemetry) == len(short.telemetry)
    for x, y in zip(stream.telemetry, short.telemetry):
        assert x.imu == y.imu and x.released_length_m == y.released_length_m
        assert x.environment == y.environment
    r = localize(stream, "map", lab3d, seed=0)
    assert r.evaluation.right_pipe_fraction > 0.99


def test_minimal_csv_without_truth(tmp_path):
    path = tmp_path / "min.csv"
    path.write_text("t,qw,qx,qy,qz,released_length_m\n"
                    "0,0.7071067811865476,0,0,-0.7071067811865476,0\n"
                    "1,0.7071067811865476,0,0,-0.7071067811865476,0.02\n")
    r = localize(read_stream(path), "dead-reckoning")
    assert r.estimates[-1].position == pytest.approx([0.01, 0.0, 0.0])
    assert r.evaluation.mean_error_m is None and r.evaluation.right_pipe_fraction is None
    assert r.evaluation.mean_tracking_error_m is None


@pytest.mark.parametrize("text, where", [
    ("t,qw,qx,qy\n0,1,0,0\n", "header"),
    ("t,qw,qx,qy,qz,released_length_m\n0,1,0,0,0,abc\n", "line 2, column released_length_m"),
    ("", "header and at least one row"),
])
def test_malformed_csv(tmp_path, text, where):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ModelFileError, match=where):
        read_stream(path)


def test_malformed_recording(tmp_path):
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps({"type": "meta", "t": 0}) + "\n")
    with pytest.raises(ModelFileError, match="telemetry records"):
        read_stream(path)
    path.write_text(json.dumps({"type": "truth", "t": 0, "pipe": "P1"}) + "\n")
    with pytest.raises(ModelFileError, match="tip_position"):
        read_stream(path)


def test_closest_distance_is_to_segments_not_vertices():
    line = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    pts = np.array([[0.5, 0.3, 0.0], [1.2, 0.5, 0.0], [-1.0, 0.0, 0.0], [0.5, 0.0, 0.4]])
    assert closest_distances(pts, line) == pytest.approx([0.3, 0.2, 1.0, 0.4])


def test_tracking_error_against_truth_error(lab3d):
    """A tip displaced 10 mm along the pipe has zero tracking error but 10 mm true error."""
    from vineplan.localization import Estimate

    est = [Estimate(0.0, np.array([0.11, 0.0, 0.0]), np.array([1.0, 0, 0]), 0.11),
           Estimate(1.0, np.array([0.12, 0.0, 0.02]), np.array([1.0, 0, 0]), 0.12)]
    truth = [{"t": 0.0, "tip_position": [0.10, 0, 0]}, {"t": 1.0, "tip_position": [0.12, 0, 0]}]
    from vineplan.route_geometry import route_path

    ev = evaluate("x", est, truth, route_path(lab3d).points)
    assert ev.mean_error_m == pytest.approx(0.015)
    assert ev.mean_tracking_error_m == pytest.approx(0.01)
    assert ev.std_tracking_error_m == pytest.approx(0.01)
    assert ev.right_pipe_fraction is None


def test_plot(tmp_path, lab3d, short):
    r = localize(Stream(short.telemetry, short.truth), "dead-reckoning", lab3d)
    out = plot_localization(r, tmp_path / "p.png", network=lab3d)
    assert out.stat().st_size > 10_000
    with pytest.raises(OutputFileError, match="jpg"):
        plot_localization(r, tmp_path / "p.jpg")


def test_heading_error_is_the_imus_azimuth_against_the_truth(lab3d):
    """Zero on a noise-free stream whose IMU is the truth; a yaw turn of every sample
    shows as that error; a stream without truth is refused."""
    import dataclasses

    from vineplan.synthetic import SensorNoise, synthetic_stream

    s = synthetic_stream(lab3d, noise=SensorNoise.none(), speed_m_s=0.1, tip_chord_m=0.0)
    arc, e = heading_error(s)
    assert len(arc) > 100 and np.all(np.diff(arc) >= 0)
    assert np.abs(e).max() < 1e-3                       # the quaternion's 2^-14 steps
    yaw = 0.05                                          # rad, about world z
    q = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))

    def turned(tm):
        if tm.imu is None:
            return tm
        w, x, y, z = tm.imu.orientation
        a = q
        r = (a[0] * w - a[3] * z, a[0] * x - a[3] * y, a[0] * y + a[3] * x, a[0] * z + a[3] * w)
        return dataclasses.replace(tm, imu=dataclasses.replace(tm.imu, orientation=r))

    _, e2 = heading_error(Stream([turned(tm) for tm in s.telemetry], s.truth, s.meta))
    assert e2 == pytest.approx(e + yaw, abs=1e-3)
    with pytest.raises(InvalidInputError, match="truth"):
        heading_error(Stream(s.telemetry, None, {}))
