"""`vineplan mission` and `vineplan replay` end to end, with their files."""

from __future__ import annotations

import json

import pytest

from vineplan.cli import main


def test_mission_sim_json_writes_plan_log_pictures_and_replay_agrees(tmp_path, capsys):
    out = tmp_path / "m"
    status = main(["mission", "lab3d", "--sim", "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert status == 0
    assert summary["success"] and summary["final_state"] == "done" and summary["goal_reached"]
    assert summary["start"] == "IN" and summary["goal"] == "OUT"   # the defaults
    assert summary["pipes_taken"] == ["P1", "P2", "P3", "P4", "P5", "P6"]
    assert summary["junctions"] == 5 and summary["sim_time_s"] > 10 and summary["faults"] == []
    for name in ("plan.json", "log.jsonl", "route.png", "timeline.png"):
        assert (out / name).stat().st_size > 0, name
    (out / "route.png").unlink()
    assert main(["replay", str(out), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert (out / "route.png").is_file()
    for key in ("success", "final_state", "goal_reached", "junctions", "pipes_taken",
                "sim_time_s", "faults"):
        assert again[key] == summary[key], key


def test_an_injected_fault_shows_in_the_summary(tmp_path, capsys):
    status = main(["mission", "maze2d", "--goal", "GOAL", "--sim", "--inject", "link-drop@15",
                   "--out", str(tmp_path), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert status == 1 and summary["final_state"] == "safe" and "link_lost" in summary["faults"]


def test_an_infeasible_mission_stops_before_moving(tmp_path, capsys, robot):
    from vineplan.cli import build_parser
    from vineplan.cli.mission import run

    args = build_parser().parse_args(["mission", "maze2d", "--goal", "GOAL", "--sim", "--out",
                                      str(tmp_path), "--json"])
    with pytest.raises(Exception, match="no feasible route") as info:
        run(args, robot=robot.with_(tail_length=0.2))
    printed = json.loads(capsys.readouterr().out)
    assert printed["success"] is False and printed["final_state"] == "aborted"
    assert printed["reason"].startswith("infeasible: ") and str(info.value) in printed["reason"]
    assert not (tmp_path / "log.jsonl").exists()  # nothing was sent


@pytest.mark.parametrize("bad", ["gremlins@3", "link-drop@soon", "link-drop@-1"])
def test_bad_inject_is_one_line_and_status_2(tmp_path, capsys, bad):
    assert main(["mission", "lab3d", "--sim", "--inject", bad, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "KIND@SECONDS" in err[0]


def test_replay_of_a_folder_without_a_log(tmp_path, capsys):
    assert main(["replay", str(tmp_path)]) == 2
    assert "log.jsonl" in capsys.readouterr().err


@pytest.mark.slow
def test_mission_through_the_virtual_device(tmp_path, capsys):
    status = main(["mission", "lab3d", "--virtual", "--speed", "10", "--out", str(tmp_path),
                   "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert status == 0 and summary["success"], summary
    assert summary["pipes_taken"] == ["P1", "P2", "P3", "P4", "P5", "P6"]


def test_replan_on_the_command_line_stops_with_the_planners_reason(tmp_path, capsys):
    # the tendons snap as the tip grows through J2 (verified at 32.8 s): the straightened
    # tip takes the dead end S2, from where no route reaches GOAL
    status = main(["mission", "maze2d", "--goal", "GOAL", "--sim", "--inject", "tendon-snap@33",
                   "--replan", "--out", str(tmp_path), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert status == 1 and summary["final_state"] == "aborted"
    assert summary["wrong_branch"] == ["J2", "M3", "S2"]
    assert summary["reason"] == "no_route_after_wrong_branch"
    (replan,) = summary["replan"]
    assert replan["feasible"] is False and "GOAL" in replan["reason"]
