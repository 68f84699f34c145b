"""The robot model file: paper figures, provenance, and one bad-file test per error kind."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

import vineplan
from vineplan.errors import ModelFileError
from vineplan.robot import default_robot_path, load_robot, robot_summary


def test_effective_radius_is_the_papers(robot):
    assert robot.r_eff == pytest.approx(0.0883, abs=1e-7)


def test_joint_limit_is_52_5_deg_and_matches_the_geometry(robot):
    assert math.degrees(robot.joint_limit) == pytest.approx(52.5)
    # the limit is where the rigid containers touch: 2 atan(h / r)
    assert math.degrees(2 * math.atan(robot.h / robot.r)) == pytest.approx(52.5, abs=0.01)


def test_spool_radius_is_derived_from_the_blocked_force_test(robot):
    # tau_m = r_m F_t with 13.0 N*mm and 7.40 N
    assert robot.stall_torque == pytest.approx(13.0e-3)
    assert robot.blocked_force == pytest.approx(7.40)
    assert robot.spool_radius == pytest.approx(robot.stall_torque / robot.blocked_force, rel=1e-4)


def test_paper_constants(robot):
    assert robot.gear_ratio == 700
    assert robot.operating_pressure == pytest.approx(5500.0)
    assert robot.brace_diameter == pytest.approx(0.061)
    assert robot.body_diameter == pytest.approx(0.050)
    assert robot.outer_diameter < 0.050  # the device fits the paper's 5 cm pipes


def test_every_parameter_has_provenance(robot):
    rows = robot_summary(robot)
    assert len(rows) == 25
    for name, _value, source in rows:
        assert source.split(":")[0].split()[0] in {"paper", "derived", "estimate"}, name


def test_load_robot_default_equals_explicit_path(robot):
    assert load_robot(default_robot_path()) == robot
    assert vineplan.load_robot(None) == robot


def test_model_is_frozen(robot):
    with pytest.raises(AttributeError):
        robot.joint_limit = 1.0  # type: ignore[misc]


def _write(tmp_path: Path, data) -> Path:
    path = tmp_path / "robot.yaml"
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _default_data():
    return yaml.safe_load(default_robot_path().read_text())


@pytest.mark.parametrize(
    ("mutate", "where", "expected"),
    [
        (lambda d: d["geometry"].pop("joint_radius"), "geometry.joint_radius", "missing key"),
        (lambda d: d.pop("actuation"), "actuation", "missing section"),
        (lambda d: d["geometry"]["tip_length"].update(unit="inch"), "geometry.tip_length", "not a length unit"),
        (lambda d: d["geometry"]["tip_length"].update(value=-5.0), "geometry.tip_length", "out of range"),
        (lambda d: d["geometry"]["joint_limit"].update(value=95.0), "geometry.joint_limit", "(0, 90) deg"),
        (lambda d: d["geometry"]["joint_limit"].update(value=0.0), "geometry.joint_limit", "(0, 90) deg"),
        (lambda d: d["tip"]["mass"].update(value="heavy"), "tip.mass", "not a finite number"),
        (lambda d: d["tip"]["mass"].update(value=float("nan")), "tip.mass", "not a finite number"),
        (lambda d: d["tip"]["mass"].pop("source"), "tip.mass", "missing 'source'"),
        (lambda d: d["actuation"].update(stall_torque=13.0), "actuation.stall_torque", "'value', 'unit'"),
        (lambda d: d["actuation"]["torque_derating"].update(value=1.5), "actuation.torque_derating", "(0, 1]"),
        (lambda d: d["growth"]["max_pressure"].update(value=1.0), "growth.max_pressure", "operating_pressure"),
        (lambda d: d["brace"]["extended_diameter"].update(value=40.0), "brace.extended_diameter", "brace"),
        (lambda d: d["actuation"]["min_tension"].update(value=0.2), "actuation.min_tension",
         "antagonist_pretension"),
        (lambda d: d["actuation"]["min_tension"].update(value=-0.01), "actuation.min_tension", "out of range"),
        (lambda d: (d["actuation"]["min_tension"].update(value=7.0),
                    d["actuation"]["antagonist_pretension"].update(value=8.0)),
         "actuation.min_tension", "holding limit"),
    ],
)
def test_bad_file_names_file_key_and_expectation(tmp_path, mutate, where, expected):
    data = _default_data()
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(ModelFileError) as err:
        load_robot(path)
    message = str(err.value)
    assert str(path) in message
    assert where in message
    assert expected in message
    assert err.value.where == where


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match="file not found"):
        load_robot(tmp_path / "nope.yaml")


def test_not_yaml(tmp_path):
    path = _write(tmp_path, "geometry: [unclosed\n  joint: {")
    with pytest.raises(ModelFileError, match="not valid YAML") as err:
        load_robot(path)
    assert "line" in err.value.where


def test_not_a_mapping(tmp_path):
    with pytest.raises(ModelFileError, match="expected a mapping"):
        load_robot(_write(tmp_path, "- just\n- a list\n"))


def test_units_are_converted_to_si(tmp_path):
    data = _default_data()
    data["geometry"]["tip_length"] = {"value": 5.8437, "unit": "cm", "source": "estimate: test"}
    data["geometry"]["joint_limit"] = {"value": math.radians(52.5), "unit": "rad", "source": "paper"}
    robot = load_robot(_write(tmp_path, data))
    assert robot.r_eff == pytest.approx(0.0883, abs=1e-7)
    assert robot.joint_limit == pytest.approx(math.radians(52.5))
