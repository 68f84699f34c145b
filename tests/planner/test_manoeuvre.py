"""The junction-fit manoeuvre (python-fcl walls, OMPL RRTConnect over (s, e, a1, a2)):
deterministic, monotone by construction, cached by shape on disk."""

from __future__ import annotations

import itertools
import json
import math

import pytest

from vineplan import manoeuvre as mv
from vineplan.errors import InvalidInputError
from vineplan.manoeuvre import junction_checker, junction_fits, trivial_fit_diameter


def test_trivial_fit_is_the_longest_rigid_section_diagonal(robot):
    longest = max(robot.proximal_length, robot.tip_length)
    assert trivial_fit_diameter(robot) == pytest.approx(math.hypot(longest, robot.outer_diameter))


def test_configuration_validity_straight_bent_and_beyond_the_limits(robot):
    valid, s0, s1, e_max = junction_checker(mv.robot_geometry(robot), 30, 80, 80)
    assert valid(s0, 0.0, 0.0, 0.0) and valid(s1, 0.0, 0.0, 0.0)
    assert not valid(s0, 0.0, robot.proximal_joint_limit + 0.01, 0.0)   # joint limit
    assert not valid(s0, 0.0, 0.0, robot.joint_limit + 0.01)
    assert not valid(s0, e_max, 0.0, 0.0)                                  # into the wall
    assert e_max == pytest.approx(0.04)


def test_geometry_settles_narrow_and_wide_pipes_without_a_search(robot):
    narrow = junction_fits(robot, 60, 40, 53)
    assert not narrow.fits and narrow.planner == "geometry"
    assert narrow.detail == "the device (44 mm) does not fit the 40 mm pipe"
    wide = junction_fits(robot, 170, 90, 100)
    assert wide.fits and wide.planner == "geometry"


def test_one_search_is_reproducible_here_and_in_a_fresh_interpreter(robot, monkeypatch):
    g = mv.robot_geometry(robot)
    here = mv.junction_search(g, 90, 80, 80, 4000)
    assert here == mv.junction_search(g, 90, 80, 80, 4000)
    monkeypatch.setattr(mv, "seed_is_ours", lambda: False)
    fresh = mv.junction_search(g, 90, 80, 80, 4000)
    assert fresh[0] == here[0] and fresh[1] == pytest.approx(here[1], abs=1e-12)


def test_a_sharp_turn_in_a_roomy_pipe_fits_and_90_deg_in_53_mm_does_not(robot):
    roomy = junction_fits(robot, 60, 80, 80)
    assert roomy.fits and roomy.planner == "RRTConnect"
    # 70 mm x 44 mm rigid segment 2 in a 53 mm mitred elbow: geometrically impossible
    tight = junction_fits(robot, 90, 53, 53)
    assert not tight.fits and "sharpest turn through 52 mm pipes" in tight.detail


@pytest.mark.parametrize("budget", [0, -5, 1.5, "many", True])
def test_bad_budget_is_refused(robot, budget):
    with pytest.raises(InvalidInputError, match="budget"):
        junction_fits(robot, 60, 80, 80, budget=budget)


#: bend radii (mm) of the monotonicity grid: sharp, tighter than the curved-bend model,
#: at its bound (41.3 mm for the paper device), the paper's set-ups, long radii
RADII_MM = (0, 30, 41, 42, 60, 80, 100, 150, 400)


def test_monotone_over_a_grid_of_turns_diameters_and_radii(robot):
    # monotone along each axis of the grid is monotone over it: check every neighbour
    turns, dias = list(range(0, 181, 5)), list(range(40, 92, 3))
    fits = {(t, a, b, r): junction_fits(robot, t, a, b, r).fits
            for t in turns for a in dias for b in dias for r in RADII_MM}
    assert any(fits.values()) and not all(fits.values())
    # the radius decides somewhere: the same turn and pipes fit with one radius, not another
    assert any(fits[(t, a, b, 0)] != fits[(t, a, b, 400)] for t in turns for a in dias for b in dias)
    larger = dict(itertools.pairwise(RADII_MM))
    for (t, a, b, r), ok in fits.items():
        if ok:
            for easier in ((t - 5, a, b, r), (t, a + 3, b, r), (t, a, b + 3, r),
                           (t, a, b, larger.get(r, -1))):
                assert fits.get(easier, True), f"{t} deg in {a}/{b} mm, radius {r} mm fits " \
                    f"but {easier} does not"


def test_thresholds_are_cached_on_disk_across_processes(robot, tmp_path, monkeypatch):
    monkeypatch.setenv("VINEPLAN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(mv, "_MEMORY", {})
    monkeypatch.setattr(mv, "_shipped", dict)
    calls = []
    monkeypatch.setattr(mv, "_raw_threshold", lambda g, m, b, floor, known:
                        calls.append(m) or max(floor, known, 60 if m >= 50 else 0))
    assert mv.fit_threshold(mv.robot_geometry(robot), 50) == 60
    assert calls == [44, 46, 48, 50]
    data = json.loads((tmp_path / "junction_fits.json").read_text())
    ((key, table),) = data.items()
    assert table == {"44": 0, "46": 0, "48": 0, "50": 60}     # every turn, from 0 deg
    assert json.loads(key)[-1] == mv.TABLE_VERSION
    monkeypatch.setattr(mv, "_MEMORY", {})          # a new process: read from disk only
    assert mv.fit_threshold(mv.robot_geometry(robot), 50) == 60 and len(calls) == 4
