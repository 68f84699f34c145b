"""The junction-fit manoeuvre (python-fcl walls, OMPL RRTConnect over (s, e, a1, a2))."""

from __future__ import annotations

import math

import pytest

from vineplan.manoeuvre import junction_checker, junction_fits, trivial_fit_diameter


def geometry(robot):
    return (robot.joint_half_height, robot.tip_length, robot.proximal_length,
            robot.outer_diameter, robot.joint_limit, robot.proximal_joint_limit)


def test_trivial_fit_is_the_longest_rigid_section_diagonal(robot):
    longest = max(robot.proximal_length, robot.tip_length)
    assert trivial_fit_diameter(robot) == pytest.approx(math.hypot(longest, robot.outer_diameter))


def test_configuration_validity_straight_bent_and_beyond_the_limits(robot):
    valid, s0, s1, e_max = junction_checker(geometry(robot), 30, 80, 80)
    assert valid(s0, 0.0, 0.0, 0.0) and valid(s1, 0.0, 0.0, 0.0)
    assert not valid(s0, 0.0, robot.proximal_joint_limit + 0.01, 0.0)   # joint limit
    assert not valid(s0, 0.0, 0.0, robot.joint_limit + 0.01)
    assert not valid(s0, e_max, 0.0, 0.0)                                  # into the wall
    assert e_max == pytest.approx(0.04)


def test_a_sharp_turn_in_a_roomy_pipe_fits(robot):
    res = junction_fits(robot, 60, 80, 80, time_budget=2.0)
    assert res.fits and res.planner == "RRTConnect"
    assert len(res.path) >= 2 and res.path[0][0] < res.path[-1][0]   # it advanced


def test_straight_device_does_not_fit_a_pipe_of_its_own_diameter(robot):
    res = junction_fits(robot, 60, 44, 53)
    assert not res.fits
    assert res.detail == "the straight device (44 mm) does not fit the 44 mm incoming pipe"


def test_rigid_sections_do_not_turn_90_deg_in_53_mm_pipes(robot):
    # 70 mm x 44 mm rigid segment 2 in a 53 mm mitred elbow: geometrically impossible
    res = junction_fits(robot, 90, 53, 53, time_budget=0.2)
    assert not res.fits
    assert res.detail == "no collision-free manoeuvre found by RRTConnect in 0.2 s"


def test_results_are_cached_by_junction_shape(robot):
    first = junction_fits(robot, 60, 80, 80, time_budget=2.0)
    assert junction_fits(robot, 60, 80, 80, time_budget=2.0) is first
