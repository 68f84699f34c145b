"""vineplan.sensitivity and `vineplan sensitivity`: which results move with each estimate."""

from __future__ import annotations

import math

import pytest

from vineplan.errors import InvalidInputError
from vineplan.robot import load_robot
from vineplan.sensitivity import FIGURES, estimated_parameters, figures, sensitivity

ROBOT = load_robot()


def test_estimated_parameters_are_the_files_estimates():
    names = estimated_parameters(ROBOT)
    assert {"joint_stiffness", "roll_stiffness", "tip_mass", "com_distance", "joint_radius"} <= set(names)
    # paper values and derived ones are not varied
    assert not {"stall_torque", "blocked_force", "joint_limit", "spool_radius", "joint_half_height"} & set(names)


def test_base_figures_are_the_models_predictions():
    f = figures(ROBOT)
    assert set(f) == set(FIGURES)
    assert f["blocked_force_z"] == pytest.approx(7.40, rel=1e-4)
    assert math.degrees(f["passive_droop"]) == pytest.approx(20.56, abs=0.01)
    assert math.degrees(f["max_steer_up"]) == pytest.approx(52.5)


@pytest.fixture(scope="module")
def report():
    return sensitivity(ROBOT, parameters=["joint_stiffness", "tip_mass", "roll_stiffness",
                                          "joint_radius", "torque_derating", "wall_friction"])


def _row(report, name, factor):
    return next(v for v in report.variations if v.parameter == name and v.factor == factor)


def test_joint_stiffness_moves_the_droop_not_the_steer_angles(report):
    soft, stiff = _row(report, "joint_stiffness", 0.5), _row(report, "joint_stiffness", 1.5)
    assert soft.outcome.figures["passive_droop"] > report.base.figures["passive_droop"] \
        > stiff.outcome.figures["passive_droop"]
    assert "passive_droop" in soft.moved(report.base)
    # device vertical, the stall tension still reaches the joint limit
    assert "max_steer_right" not in soft.moved(report.base) + stiff.moved(report.base)
    assert soft.outcome.figures["max_steer_up"] == pytest.approx(ROBOT.joint_limit)


def test_roll_stiffness_moves_the_roll_inversely(report):
    soft = _row(report, "roll_stiffness", 0.5).outcome.figures["roll_side_45"]
    assert soft < 1.9 * report.base.figures["roll_side_45"] < 0  # about twice the roll


def test_radius_change_rederives_h_and_the_moment_arm(report):
    half = _row(report, "joint_radius", 0.5)
    assert half.outcome.figures["free_tip_wall_force"] == pytest.approx(
        0.5 * report.base.figures["free_tip_wall_force"], rel=1e-3)


def test_inconsistent_variant_is_reported_not_computed(report):
    wide = _row(report, "joint_radius", 1.5)  # 30 mm containers in a 44 mm shell
    assert "does not fit" in wide.outcome.invalid and not wide.outcome.figures
    assert "out of range" in _row(report, "torque_derating", 1.5).outcome.invalid


def test_wall_friction_moves_the_plans(report):
    low = _row(report, "wall_friction", 0.5)
    assert low.outcome.plans["lab3d"].cost < report.base.plans["lab3d"].cost
    assert "lab3d" in low.moved(report.base)
    assert all(p.feasible for p in report.base.plans.values())


def test_bad_arguments():
    with pytest.raises(InvalidInputError, match="parameter"):
        sensitivity(ROBOT, parameters=["nope"], plans=False)
    with pytest.raises(InvalidInputError, match="factor"):
        sensitivity(ROBOT, parameters=["tip_mass"], factors=[0.0], plans=False)
