"""The estimators on the simulator's streams (sims.VineSim, its own sensor models).

The simulator's tip heading is its tip section's: held within its play of the lumen's
chord, it droops about 6.2 deg below the body on straight pipes and turns through each
45 deg connector over the section's length. The map matcher's defaults model that (the
robot's tip section, its play, the droop estimated online); issue 14's targets on
lab3d: mean position error <= 10 mm, the right pipe >= 99 % of the time. Seeds 0 and 1
of the simulator (fixed). Figures: docs/localization.md.
"""

from __future__ import annotations

import math

import pytest

from vineplan import port as P
from vineplan.localization import make_estimator
from vineplan.localization_eval import localize, read_stream

DROOP_DEG = 6.6     # the droop as a pitch offset given by hand (the earlier calibration)


@pytest.fixture(scope="module", params=[0, 1])
def sim_log(request, tmp_path_factory, lab3d):
    from sims import VineSim

    path = tmp_path_factory.mktemp("sim") / f"lab3d_{request.param}.jsonl"
    sim = VineSim(network=lab3d, seed=request.param, recorder=path)
    sim.send(P.SetPressure(5500.0))       # the paper's 5.5 kPa, passive growth
    sim.send(P.Feed(0.04))                # the tip grows 2 cm/s
    while sim.now() < 80.0 and sim.truth().arc_m < 1.19:
        sim.poll(0.1)
    sim.close()
    return read_stream(path)


def test_simulator_stream_has_truth(sim_log):
    assert sim_log.has_truth and len(sim_log.telemetry) > 2000
    assert sim_log.truth[-1]["pipe"] == "P6"


def test_map_matching_meets_the_targets_on_the_simulator(sim_log, lab3d):
    mm = localize(sim_log, "map", lab3d, seed=0).evaluation
    assert mm.mean_tracking_error_m < 1e-6          # on the network by construction
    assert mm.mean_error_m <= 0.010                  # issue 14: <= 10 mm
    assert mm.right_pipe_fraction >= 0.99            # issue 14: the right pipe >= 99 %


def test_each_part_of_the_tip_model_matters(sim_log, lab3d):
    mm = localize(sim_log, "map", lab3d, seed=0).evaluation
    no_chord = localize(sim_log, "map", lab3d, seed=0, tip_chord_m=0.0).evaluation
    no_droop = localize(sim_log, "map", lab3d, seed=0, droop_estimation=False).evaluation
    assert no_chord.mean_error_m > 20 * mm.mean_error_m
    assert no_droop.mean_error_m > 1.3 * mm.mean_error_m
    assert no_droop.right_pipe_fraction < mm.right_pipe_fraction


def test_droop_is_estimated_online(sim_log, lab3d):
    """The estimate converges on the simulator's droop (its truth: theta on straight
    pipes) without being given it."""
    mm = make_estimator("map", lab3d, seed=0)
    for tm in sim_log.telemetry:
        mm.update(tm)
    straight = [r["theta"] for r in sim_log.truth[-200:] if r is not None]
    assert math.degrees(mm.droop) == pytest.approx(math.degrees(straight[-1]), abs=0.5)


def test_droop_offset_helps_dead_reckoning(sim_log, lab3d):
    dr = localize(sim_log, "dead-reckoning", lab3d).evaluation
    dr6 = localize(sim_log, "dead-reckoning", lab3d, pitch_offset_deg=DROOP_DEG).evaluation
    assert dr.mean_error_m > 0.05                    # the droop costs dead reckoning
    assert dr6.mean_error_m < 0.6 * dr.mean_error_m
