"""Burrow mapping: extents against ground truth, readings along the path, exports."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from tests.localization.helpers import initial_frame
from vineplan.errors import InvalidInputError
from vineplan.localization import DeadReckoning, make_estimator, run
from vineplan.mapping import channel_extents, plot_channel, reconstruct_channel, resample_path
from vineplan.network import load_network, save_network
from vineplan.route_geometry import route_path
from vineplan.synthetic import SensorNoise, synthetic_stream


def test_true_burrow_extents_are_the_papers(burrow):
    e = channel_extents(route_path(burrow).points)
    assert (e.dx, e.dy, e.dz) == pytest.approx((-0.425, 0.797, 0.073), abs=1e-9)
    assert e.bend_deg == pytest.approx(62.0, abs=0.05)      # paper Sec. VII-D: 62.0 deg


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("frame", ["world", "initial"])
def test_burrow_extents_within_5_percent(burrow, seed, frame):
    # the heading the centreline's tangent: the mapping is tested apart from the tip
    # section (the synthetic tip does not droop, so its heading lags the tip by its
    # whole 88 mm on the burrow's bend: dx 19-22 % short; the simulator's drooping tip,
    # with the chord model: test_burrow_on_simulator.py; docs/localization.md)
    s = synthetic_stream(burrow, seed=seed, tip_chord_m=0.0)
    est = run(make_estimator("dead-reckoning", burrow, frame=frame), s.telemetry)
    got = reconstruct_channel(est, s.telemetry).extents()
    path = route_path(burrow)
    truth_pts = path.points if frame == "world" else initial_frame(path.points, path.heading_at(0))
    want = channel_extents(truth_pts)
    for a, b in ((got.dx, want.dx), (got.dy, want.dy), (got.dz, want.dz),
                 (got.bend_deg, want.bend_deg)):
        assert a == pytest.approx(b, rel=0.05)


def test_readings_are_placed_where_they_were_taken(burrow):
    s = synthetic_stream(burrow, noise=SensorNoise.none(), speed_m_s=0.05)
    m = reconstruct_channel(run(DeadReckoning(frozen_samples=None), s.telemetry), s.telemetry)
    taken = [(tm.environment, r["arc_m"]) for tm, r in zip(s.telemetry, s.truth) if tm.environment]
    assert len(m.reading_arc) == len(taken) > 5
    assert m.reading_arc == pytest.approx([a for _, a in taken], abs=1e-6)
    assert m.reading_temperature_c == pytest.approx([e.temperature_c for e, _ in taken])
    # interpolated along the path, between the readings' range
    assert np.nanmin(m.temperature_c) >= m.reading_temperature_c.min() - 1e-9
    assert m.temperature_c[-1] == pytest.approx(17.2, abs=0.05)
    assert m.relative_humidity[-1] == pytest.approx(0.394, abs=0.002)


def test_retraction_does_not_redraw_the_path():
    from tests.localization.test_dead_reckoning import sample

    dr = DeadReckoning(frozen_samples=None)
    lengths = [0.0, 0.02, 0.04, 0.03, 0.02, 0.04, 0.06]
    est = [dr.update(sample(float(k), x)) for k, x in enumerate(lengths)]
    tms = [sample(float(k), x) for k, x in enumerate(lengths)]
    m = reconstruct_channel(est, tms, spacing_m=0.001)
    assert m.arc[-1] == pytest.approx(0.03)
    assert np.all(np.diff(m.points[:, 0]) > 0)


def test_exports(tmp_path, burrow):
    s = synthetic_stream(burrow, seed=3)
    m = reconstruct_channel(run(make_estimator("dead-reckoning", burrow), s.telemetry), s.telemetry)
    with open(m.to_csv(tmp_path / "c.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["arc_m", "x", "y", "z", "temperature_c", "relative_humidity"]
    assert len(rows) == len(m.arc)
    net = m.to_network("burrow_map", diameter_m=0.05)
    again = load_network(save_network(net, tmp_path / "c.yaml"))
    assert again == net
    assert channel_extents(again.centreline("C1")).dx == pytest.approx(m.extents().dx, abs=1e-6)
    mesh = m.to_mesh(diameter_m=0.05)
    assert len(mesh.faces) > 100
    lo, hi = mesh.bounds
    assert np.all(lo <= m.points.min(axis=0) + 1e-9) and np.all(hi >= m.points.max(axis=0) - 1e-9)
    assert np.all(lo >= m.points.min(axis=0) - 0.025 - 1e-6)     # within the wall radius
    out = plot_channel(m, tmp_path / "c.png")
    assert out.stat().st_size > 20_000


def test_bad_inputs():
    with pytest.raises(InvalidInputError, match="spacing_m"):
        resample_path(np.zeros((3, 3)), 0.0)
    with pytest.raises(InvalidInputError, match="moved"):
        resample_path(np.zeros((3, 3)), 0.01)
    with pytest.raises(InvalidInputError, match="one per telemetry"):
        reconstruct_channel([], [None])
