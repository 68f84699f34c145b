"""The robot model file: paper figures, provenance, and one bad-file test per error kind."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

import vineplan
from vineplan.errors import ModelFileError
from vineplan.robot import default_robot_path, derived_values, load_robot, rederive, robot_summary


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
    assert len(rows) == 26
    for name, _value, source in rows:
        assert source.split(":")[0].split()[0] in {"paper", "derived", "estimate", "calibrated"}, name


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


# ---------------------------------------------------------------- derived parameters
@pytest.mark.parametrize(
    ("section", "key", "value", "where", "names"),
    [
        # the r_m = 13.0 / 7.40 = 1.757 mm: a file that says 1.9 mm contradicts it
        ("actuation", "spool_radius", 1.9, "actuation.spool_radius", ["1.9 mm", "1.75676 mm", "13 N*mm / 7.4 N"]),
        # h = r tan(q_max / 2) = 20 tan(26.25 deg) = 9.863 mm
        ("geometry", "joint_half_height", 12.0, "geometry.joint_half_height", ["12 mm", "9.86291 mm", "20 mm * tan(52.5 deg / 2)"]),
    ],
)
def test_derived_value_that_disagrees_names_both(tmp_path, section, key, value, where, names):
    data = _default_data()
    data[section][key]["value"] = value
    path = _write(tmp_path, data)
    with pytest.raises(ModelFileError) as err:
        load_robot(path)
    assert err.value.where == where
    for text in names:
        assert text in str(err.value)
    assert "overridden: true" in str(err.value)


@pytest.mark.parametrize(
    ("section", "key", "input_section", "input_key", "input_value", "where"),
    [
        # a stall torque changed without its spool radius
        ("actuation", "spool_radius", "actuation", "stall_torque", 15.0, "actuation.spool_radius"),
        # a container radius changed without h
        ("geometry", "joint_half_height", "geometry", "joint_radius", 18.0, "geometry.joint_half_height"),
    ],
)
def test_changed_input_without_its_derived_value_is_an_error(tmp_path, section, key, input_section,
                                                            input_key, input_value, where):
    data = _default_data()
    data[input_section][input_key]["value"] = input_value
    with pytest.raises(ModelFileError) as err:
        load_robot(_write(tmp_path, data))
    assert err.value.where == where


def test_overridden_derived_value_loads_and_is_recorded(tmp_path):
    data = _default_data()
    data["actuation"]["spool_radius"].update(value=1.9, overridden=True,
                                             source="estimate: spool re-measured with calipers")
    robot = load_robot(_write(tmp_path, data))
    assert robot.spool_radius == pytest.approx(1.9e-3)
    assert robot.overridden == frozenset({"spool_radius"})


def test_overridden_must_be_a_boolean(tmp_path):
    data = _default_data()
    data["actuation"]["spool_radius"]["overridden"] = "yes"
    with pytest.raises(ModelFileError, match="overridden") as err:
        load_robot(_write(tmp_path, data))
    assert err.value.where == "actuation.spool_radius"


def test_rounding_within_the_tolerance_passes(tmp_path):
    data = _default_data()
    data["actuation"]["spool_radius"]["value"] = 1.757  # 13.0 / 7.40 = 1.75676, 0.014 % off
    assert load_robot(_write(tmp_path, data)).spool_radius == pytest.approx(1.757e-3)


@pytest.mark.parametrize("name", ["default", "long_reach"])
def test_bundled_files_satisfy_their_derivations(name):
    robot = load_robot(vineplan.robot.bundled_robot_path(name))
    for field_name, expected in derived_values(robot).items():
        assert getattr(robot, field_name) == pytest.approx(expected, rel=1e-4)


def test_rederive_follows_the_inputs_and_keeps_r_eff(robot):
    wide = rederive(robot, joint_radius=0.030)
    assert wide.h == pytest.approx(0.030 * math.tan(robot.joint_limit / 2))
    assert wide.r_eff == pytest.approx(robot.r_eff)
    stronger = rederive(robot, stall_torque=0.026)
    assert stronger.spool_radius == pytest.approx(0.026 / robot.blocked_force)
