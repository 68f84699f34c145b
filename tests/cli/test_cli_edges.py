"""The CLI's edges, as a new user meets them (issue 8): each ends in an answer or one line.

Every case here ended in a traceback, a wrong message or a silent wrong answer before.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import vineplan
from vineplan.cli import main
from vineplan.robot import bundled_robot_path, bundled_robots


def one_error_line(capsys, command: str, *fragments: str) -> str:
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"vineplan {command}: error: "), err
    for fragment in fragments:
        assert fragment in err, err
    return err


# --- pictures -------------------------------------------------------------------------
PLOTTING = {
    "plan": ["plan", "maze2d", "--start", "IN", "--goal", "GOAL"],
    "network": ["network", "maze2d"],
    "workspace": ["workspace"],
}


@pytest.mark.parametrize("command", sorted(PLOTTING))
def test_plot_into_a_missing_folder_is_one_line(capsys, command):
    assert main([*PLOTTING[command], "--plot", "/nonexistent/dir/x.png"]) == 2
    one_error_line(capsys, command, "/nonexistent/dir/x.png", "'/nonexistent/dir' does not exist")


@pytest.mark.parametrize("command", sorted(PLOTTING))
def test_one_rule_for_picture_formats(capsys, tmp_path, command):
    """jpg is refused by every command alike (it needs Pillow), before any work."""
    assert main([*PLOTTING[command], "--plot", str(tmp_path / "x.jpg")]) == 2
    one_error_line(capsys, command, "unsupported picture format '.jpg'", ".png, .svg or .pdf")
    assert not (tmp_path / "x.jpg").exists()
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("command", ["network", "workspace"])  # plan draws with network's plot
@pytest.mark.parametrize("suffix, magic", [(".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_svg_and_pdf_are_written(capsys, tmp_path, command, suffix, magic):
    picture = tmp_path / f"x{suffix}"
    assert main([*PLOTTING[command], "--plot", str(picture)]) == 0
    assert picture.read_bytes().startswith(magic)


def test_demo_out_naming_a_file_is_one_line(capsys, tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("not a folder")
    assert main(["demo", "--out", str(taken)]) == 2
    one_error_line(capsys, "demo", str(taken), "is not a folder")
    assert capsys.readouterr().out == ""  # checked before the tour starts


# --- numbers --------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["ik", "-0.1", "0", "1", "--json"],
    ["ik", "-1e-1", "0", "1", "--json"],
    ["ik", "0", "0", "1", "--gravity", "0", "-1e1", "0", "--json"],
    ["ik", "0", "0", "1", "--gravity", "-.5", "-9.81", "-0", "--json"],
])
def test_negative_numbers_are_arguments(capsys, argv):
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    if "--gravity" not in argv:
        assert data["target"][0] < 0 and data["beta"] < 0  # left, as asked
    assert data["reachable"]


def test_huge_direction_is_normalised_without_overflow(capsys):
    code = "import vineplan.cli as c; raise SystemExit(c.main(['ik', '1e300', '0', '1', '--json']))"
    out = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True,
                         text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""  # no numpy overflow warning
    assert json.loads(out.stdout)["target"] == [1.0, 0.0, 1e-300]


def test_solve_time_is_a_warm_call_and_says_so(capsys):
    assert main(["ik", "0.5", "0.3", "1"]) == 0
    line = capsys.readouterr().out.splitlines()[-1]
    assert "solve time" in line and "a second call; the first, building the solver, took" in line
    assert main(["ik", "0.5", "0.3", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert 0 < data["solve_time"] and 0 < data["first_call_time"]


# --- robots ---------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["--robot", "long_reach", "workspace", "--json"],
    ["workspace", "--robot", "long_reach", "--json"],
    ["workspace", "--json", "--robot", str(bundled_robot_path("long_reach"))],
    ["--robot", "default", "workspace", "--robot", "long_reach", "--json"],  # the later wins
])
def test_robot_by_bundled_name_or_path_before_or_after_the_command(capsys, argv, monkeypatch):
    seen = []
    import vineplan.cli.workspace as ws

    real = ws.load_robot
    monkeypatch.setattr(ws, "load_robot", lambda name: seen.append(real(name)) or seen[-1])
    assert main(argv) == 0
    assert [r.name for r in seen] == ["qin2025-long-reach"]


def test_unknown_robot_name_is_one_line_with_the_bundled_names(capsys):
    assert main(["ik", "0", "0", "1", "--robot", "long_rech"]) == 2
    one_error_line(capsys, "ik", "no bundled robot 'long_rech'", "did you mean: long_reach?",
                   "default, long_reach")


def test_robots_lists_the_bundled_robots(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in bundled_robots():
        assert f"  {name} " in out and str(bundled_robot_path(name)) in out
    assert main(["robots", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(bundled_robots()) == ["default", "long_reach"]


def test_bundled_robot_path_is_public():
    assert vineplan.bundled_robot_path("long_reach").name == "long_reach.yaml"
    assert "bundled_robot_path" in vineplan.__all__


# --- networks -------------------------------------------------------------------------
def test_network_ids_by_kind(capsys, tmp_path):
    assert main(["network", "maze2d", "--ids"]) == 0
    out = capsys.readouterr().out
    assert "  entries (1)      : IN" in out
    assert "  dead ends (8)    : GOAL X1 X2 X3 X4 X5 X6 X7" in out
    assert "  junctions (7)    : J1 J2 J3 J4 J5 J6 J7" in out
    assert "  reservoirs (0)   : (none)" in out
    assert "  pipes (15)       : M1 M2 M3 M4 M5 M6 M7 M8 S1 S2 S3 S4 S5 S6 S7" in out
    png = tmp_path / "ids.png"
    assert main(["network", "maze2d", "--ids", "--plot", str(png), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ids"]["junctions"] == [f"J{i}" for i in range(1, 8)]
    assert data["plot"] == str(png) and png.stat().st_size > 0


def test_epanet_ids_name_reservoirs_and_tanks(capsys):
    from tests.network.conftest import epanet_path

    assert main(["network", str(epanet_path("Net1")), "--ids", "--json"]) == 0
    ids = json.loads(capsys.readouterr().out)["ids"]
    assert ids["reservoirs"] == ["9"] and ids["tanks"] == ["2"]
    assert "9" in ids["pipes"]  # Net1 has a node 9 and a pipe 9: the groups tell them apart


# --- words ----------------------------------------------------------------------------
def test_workspace_quotes_the_paper_only_for_the_papers_device(capsys):
    assert main(["workspace"]) == 0
    assert "(paper: 88.3)" in capsys.readouterr().out
    assert main(["workspace", "--robot", "long_reach"]) == 0
    assert "paper:" not in capsys.readouterr().out


def test_demo_says_what_it_solves():
    import numpy as np

    from vineplan.cli.demo import describe_direction

    v = np.array([np.sin(np.radians(30)), np.sin(np.radians(20)), 1.0])
    assert describe_direction(v) == "26.6 deg right and 17.0 deg up (direction [0.428, 0.293, 0.855])"
    assert describe_direction(np.array([-1.0, -1.0, 1.0])).startswith("45.0 deg left and 35.3 deg down")


def test_dir_lists_the_lazy_public_api():
    listed = dir(vineplan)
    for name in ("solve_ik", "plan_route", "load_network", "PipeNetwork", "bundled_robot_path"):
        assert name in listed
    assert set(vineplan.__all__) <= set(listed)


# --- progress -------------------------------------------------------------------------
def test_progress_goes_to_stderr_when_asked(capsys, monkeypatch):
    from tests.network.conftest import epanet_path

    monkeypatch.setenv("VINEPLAN_PROGRESS", "1")
    assert main(["network", str(epanet_path("Net1"))]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("vineplan: reading EPANET file ") and "wntr" in captured.err
    assert "Pipe network" in captured.out
    monkeypatch.setenv("VINEPLAN_PROGRESS", "0")
    assert main(["network", str(epanet_path("Net1"))]) == 0
    assert capsys.readouterr().err == ""


def test_progress_before_planning_a_large_network(capsys, monkeypatch):
    from vineplan.cli import plan as plan_cli
    from vineplan.errors import InfeasibleRouteError
    from vineplan.network.generators import grid_network_with_pipes

    def no_route(network, robot, start, goal, cost):  # the line comes before the search
        raise InfeasibleRouteError(start, goal)

    monkeypatch.setenv("VINEPLAN_PROGRESS", "1")
    net = grid_network_with_pipes(plan_cli.LARGE_NETWORK_PIPES, diameter=0.1)
    start, goal = net.arrays.node_ids[:2]
    monkeypatch.setattr(plan_cli, "load_network", lambda name: net)
    monkeypatch.setattr(plan_cli, "plan_route", no_route)
    assert main(["plan", "grid", "--start", start, "--goal", goal]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"vineplan: planning {start} -> {goal} on {len(net.pipes)} pipes")
    assert err[1].startswith("vineplan plan: error: no feasible route")
    small = grid_network_with_pipes(plan_cli.LARGE_NETWORK_PIPES // 10, diameter=0.1)
    monkeypatch.setattr(plan_cli, "load_network", lambda name: small)
    assert main(["plan", "grid", "--start", start, "--goal", goal]) == 2
    assert "planning" not in capsys.readouterr().err
