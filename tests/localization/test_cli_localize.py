"""`vineplan localize`."""

from __future__ import annotations

import json

import pytest

from vineplan.cli import main
from vineplan.synthetic import synthetic_stream


@pytest.fixture(scope="module")
def log(tmp_path_factory, lab3d):
    return synthetic_stream(lab3d, seed=21, speed_m_s=0.05).write(
        tmp_path_factory.mktemp("log") / "lab.jsonl")


def test_json_map(log, capsys):
    assert main(["localize", str(log), "--network", "lab3d", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "map"
    assert out["mean_error_m"] < 0.01 and out["right_pipe_fraction"] > 0.99
    assert {"std_error_m", "mean_tracking_error_m"} <= set(out)


def test_json_dead_reckoning_without_network(log, capsys):
    assert main(["localize", str(log), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "dead-reckoning"
    assert out["right_pipe_fraction"] is None and out["mean_tracking_error_m"] is None
    assert out["mean_error_m"] > 0


def test_text_plot_and_channel(tmp_path, log, capsys):
    png = tmp_path / "est.png"
    assert main(["localize", str(log), "--network", "lab3d", "--method", "dead-reckoning",
                 "--plot", str(png), "--channel", str(tmp_path / "ch" / "lab")]) == 0
    text = capsys.readouterr().out
    assert "tracking error" in text and "position error" in text and "channel" in text
    assert png.stat().st_size > 10_000
    for ext in ("csv", "yaml", "stl", "png"):
        assert (tmp_path / "ch" / f"lab.{ext}").is_file()


def test_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.jsonl"
    bad.write_text("not json\nalso not\n")
    assert main(["localize", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vineplan localize: error:") and err.count("\n") == 1
    assert main(["localize", str(bad), "--network", "nowhere"]) == 2


def test_channel_diameter_must_be_positive(tmp_path, log, capsys):
    assert main(["localize", str(log), "--channel", str(tmp_path / "ch"),
                 "--channel-diameter", "0"]) == 2
    err = capsys.readouterr().err
    assert "--channel-diameter" in err and err.count("\n") == 1
