"""`vineplan network NETWORK [--plot FILE.png] [--json]`."""

from __future__ import annotations

import argparse
import json

import pytest

from tests.network.conftest import epanet_path
from vineplan.cli import main
from vineplan.cli.network import run


def test_text_summary_of_a_bundled_network(capsys):
    assert main(["network", "maze2d"]) == 0
    out = capsys.readouterr().out
    assert "Pipe network 'maze2d'" in out
    assert "16 (7 junctions of degree >= 3, 9 end points)" in out
    assert "inner diameter : 53 mm" in out and "2.25 m real" in out


def test_json_summary_and_plot(capsys, tmp_path):
    png = tmp_path / "lab3d.png"
    assert main(["network", "lab3d", "--json", "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["nodes"], data["pipes"]) == (7, 6)
    assert data["total_length_m"] == pytest.approx(1.2)
    assert data["diameter_min_m"] == data["diameter_max_m"] == 0.05
    assert data["plot"] == str(png) and png.stat().st_size > 0


def test_epanet_path_with_auto_scale(capsys):
    assert main(["network", str(epanet_path("Net1")), "--json", "--xy-scale", "auto"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pipe_kinds"] == {"pipe": 12, "pump": 1}


@pytest.mark.parametrize("argv, message", [
    (["network", "nowhere.yaml"], "file not found"),
    (["network", "maze"], "no bundled network 'maze' (did you mean: maze2d?"),
    (["network", "maze.txt"], "unknown file type '.txt'"),
    (["network", "maze2d", "--xy-scale", "big"], "--xy-scale='big'"),
])
def test_errors_exit_2_with_one_line(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("vineplan network: error: ") and message in err
    assert len(err.strip().splitlines()) == 1


def test_injected_network(capsys, bundled):
    args = argparse.Namespace(network="ignored", plot=None, json=True, ids=False, xy_scale=None)
    assert run(args, network=bundled["burrow"]) == 0
    assert json.loads(capsys.readouterr().out)["name"] == "burrow"
