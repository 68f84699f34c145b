"""`vineplan sensitivity`: table, JSON, errors."""

from __future__ import annotations

import json

import pytest

from vineplan.cli import main
from vineplan.robot import load_robot

ROBOT = load_robot()


def test_cli_json_round_trip(capsys):
    assert main(["sensitivity", "--json", "--no-plans", "--parameter", "tip_mass", "--factor", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    (row,) = data["variations"]
    assert row["parameter"] == "tip_mass" and row["factor"] == 2.0
    assert row["value"] == pytest.approx(2 * ROBOT.tip_mass)
    assert row["figures"]["passive_droop"] > data["base"]["figures"]["passive_droop"]
    assert "passive_droop" in row["moved"]


def test_cli_table(capsys):
    assert main(["sensitivity", "--parameter", "roll_stiffness"]) == 0
    out = capsys.readouterr().out
    assert "roll_stiffness" in out and "maze2d" in out and "*" in out


def test_cli_unknown_parameter_is_one_line_exit_2(capsys):
    assert main(["sensitivity", "--parameter", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope" in err
