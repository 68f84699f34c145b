"""`vineplan ik`: thin edge over solve_ik."""

from __future__ import annotations

import json
import math

import pytest

import vineplan
from vineplan.cli import main


def test_json_output_is_the_solution(capsys):
    assert main(["ik", "0.3", "0.2", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["reachable"] is True and data["backend"] == "ipopt"
    assert len(data["spool_angles"]) == 3 and data["error"] < 1e-6
    assert data["theta"] == pytest.approx(-math.asin(0.2 / math.sqrt(1.13)), abs=1e-6)


def test_text_output_names_motors_and_limits(capsys):
    assert main(["ik", "1", "0", "0"]) == 0
    out = capsys.readouterr().out
    assert "NOT reachable" in out and "joint" in out
    for motor in ("right", "left", "up"):
        assert motor in out


def test_options_reach_the_solver(capsys):
    # (without gravity the straight tip is out of reach since issue 9: the up tendon's
    # holding tension tilts it up; device pointing down, 11 deg up is held)
    args = ["ik", "0", "0.2", "1", "--gravity", "0", "0", "9.81", "--payload", "0.05",
            "--backend", "fast", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["backend"] == "fast" and data["reachable"] is True
    # every tendon keeps its holding tension (min_tension)
    assert min(data["tendon_tensions"]) >= vineplan.load_robot().min_tension - 1e-12


def test_payload_limit_is_reported(capsys):
    assert main(["ik", "0", "0", "1", "--payload", "0.15", "--json"]) == 0
    assert "torque" in json.loads(capsys.readouterr().out)["limiting"]


def test_bad_input_is_one_line_and_exit_2(capsys):
    assert main(["ik", "0", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vineplan ik: error:") and "non-zero" in err
    assert main(["ik", "0", "0", "1", "--payload", "-1"]) == 2
    assert "payload" in capsys.readouterr().err


def test_unknown_backend_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit):
        main(["ik", "0", "0", "1", "--backend", "ipop"])
    assert "ipopt" in capsys.readouterr().err
