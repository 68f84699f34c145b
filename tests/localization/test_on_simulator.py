"""The estimators on the simulator's streams (sims.VineSim, its own sensor models).

The simulator's tip heading is its tip section's: it droops about 6.6 deg below the body
on straight pipes and turns through each 45 deg connector over the section's length, so
the map matcher runs with the paper device's tip section, ``tip_chord_m=TIP_CHORD_M``
(88.3 mm), and both estimators optionally with ``pitch_offset_deg=6.6``. Figures:
docs/localization.md.
"""

from __future__ import annotations

import pytest

from vineplan import port as P
from vineplan.localization import TIP_CHORD_M
from vineplan.localization_eval import localize, read_stream

DROOP_DEG = 6.6     # the simulator's passive tip droop on the lab pipes (its truth: theta)


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory, lab3d):
    from sims import VineSim

    path = tmp_path_factory.mktemp("sim") / "lab3d.jsonl"
    sim = VineSim(network=lab3d, seed=0, recorder=path)
    sim.send(P.SetPressure(5500.0))       # the paper's 5.5 kPa, passive growth
    sim.send(P.Feed(0.04))                # the tip grows 2 cm/s
    while sim.now() < 80.0 and sim.truth().arc_m < 1.19:
        sim.poll(0.1)
    sim.close()
    return read_stream(path)


def test_simulator_stream_has_truth(sim_log):
    assert sim_log.has_truth and len(sim_log.telemetry) > 2000
    assert sim_log.truth[-1]["pipe"] == "P6"


def test_map_matching_on_the_simulator(sim_log, lab3d):
    dr = localize(sim_log, "dead-reckoning", lab3d).evaluation
    naive = localize(sim_log, "map", lab3d, seed=0).evaluation
    mm = localize(sim_log, "map", lab3d, seed=0, tip_chord_m=TIP_CHORD_M).evaluation
    assert mm.mean_tracking_error_m < 1e-6          # on the network by construction
    assert mm.mean_error_m <= 0.010                  # issue 14's 10 mm target
    assert mm.right_pipe_fraction > 0.93             # the 99 % target is missed here
    assert dr.mean_error_m > 0.05                    # the droop costs dead reckoning
    assert naive.mean_error_m > 5 * mm.mean_error_m  # the chord model matters


def test_droop_offset_helps_both(sim_log, lab3d):
    dr = localize(sim_log, "dead-reckoning", lab3d).evaluation
    dr6 = localize(sim_log, "dead-reckoning", lab3d, pitch_offset_deg=DROOP_DEG).evaluation
    mm6 = localize(sim_log, "map", lab3d, seed=0, tip_chord_m=TIP_CHORD_M,
                   pitch_offset_deg=DROOP_DEG).evaluation
    assert dr6.mean_error_m < dr.mean_error_m / 2
    assert mm6.mean_error_m <= 0.006 and mm6.right_pipe_fraction > 0.95
