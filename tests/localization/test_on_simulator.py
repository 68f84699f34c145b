"""The estimators on the simulator's streams (sims.VineSim, its own sensor models).

The simulator's tip heading is its tip section's: it droops about 6.6 deg under gravity
on straight pipes and turns through each 45 deg connector over about 6 cm, so the map
matcher runs with ``tip_chord_m=0.06``. Figures (seed 0), for the README: see
docs/localization.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from vineplan import port as P
from vineplan.localization_eval import localize, read_stream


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
    mm = localize(sim_log, "map", lab3d, seed=0, tip_chord_m=0.06).evaluation
    # the matcher stays on the centreline and beats dead reckoning several times over
    assert mm.mean_tracking_error_m < 1e-6
    assert mm.mean_error_m < dr.mean_error_m / 3
    assert mm.right_pipe_fraction > 0.9
    assert dr.mean_error_m > 0.02        # the droop and the corners cost dead reckoning
    assert np.isfinite([dr.std_error_m, mm.std_error_m]).all()
