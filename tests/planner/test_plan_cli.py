"""`vineplan plan` command line."""

from __future__ import annotations

import json

from vineplan.cli import main
from vineplan.robot import bundled_robot_path


def test_plan_json(capsys):
    assert main(["plan", "maze2d", "--start", "IN", "--goal", "GOAL", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pipes"] == ["M1", "M2", "M3", "M4", "M5", "M6", "M7", "M8"]
    assert [d["junction"] for d in data["decisions"] if d["kind"] != "passive"] == ["J2", "J4", "J7"]
    assert data["planner"]["name"] == "TransitionGraphPlanner"
    assert {d["bend_radius_m"] for d in data["decisions"]} == {0.08}


def test_plan_text_and_plot(tmp_path, capsys):
    png = tmp_path / "route.png"
    # the default body braces the vented up steer (docs/robot_model.md)
    assert main(["plan", "antigravity", "--start", "IN", "--goal", "UP_END",
                 "--cost", "length", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "ELBOW" in out and "BRACE" in out and "length cost" in out
    assert "turn 45.0 deg (bend radius 80 mm)" in out          # the branch's radius, shown
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_with_another_robot_file(capsys):
    path = str(bundled_robot_path("long_reach"))
    assert main(["--robot", path, "plan", "lab3d", "--start", "IN", "--goal", "OUT", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["robot"] == "qin2025-long-reach"


def test_plan_errors_are_one_line(capsys):
    assert main(["plan", "maze2d", "--start", "IN", "--goal", "GOL"]) == 2
    assert capsys.readouterr().err == "vineplan plan: error: unknown node 'GOL'; did you mean: GOAL?\n"
    assert main(["plan", "maze2d", "--start", "IN", "--goal", "GOAL", "--cost", "lenght"]) == 2
    assert "Unknown cost 'lenght'. Available: default, length." in capsys.readouterr().err
    assert main(["--robot", str(bundled_robot_path("default")), "plan", "maze2d", "--start", "IN",
                 "--goal", "X1"]) in (0, 2)


def test_epanet_drawings_are_scaled_to_real_lengths_by_default(capsys):
    # Net3 read with its coordinates as metres exaggerates every slope ~200 times: 15 -> 3
    # had no route; scaled so drawn lengths match real ones (the default) it has one
    from tests.planner.planner_helpers import epanet_path

    robot = str(bundled_robot_path("long_reach"))
    net3 = str(epanet_path("Net3"))
    assert main(["--robot", robot, "plan", net3, "--start", "15", "--goal", "3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Route 15 -> 3") and "xy scale: 224.564 m per drawing unit" in out
    assert main(["--robot", robot, "plan", net3, "--start", "15", "--goal", "3",
                 "--xy-scale", "1"]) == 2
    assert "no feasible route from '15' to '3'" in capsys.readouterr().err
