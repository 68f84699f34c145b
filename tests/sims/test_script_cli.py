"""Scripts (timed port commands as JSON lines) and `vineplan sim NETWORK --script FILE`."""

from __future__ import annotations

import json

import pytest

from sims.script import bundled_scripts, load_script, parse_script, script_path
from vineplan import port as P
from vineplan.cli import main
from vineplan.errors import ModelFileError
from vineplan.recording import read_recording


def test_bundled_scripts_parse_in_time_order():
    assert set(bundled_scripts()) >= {"maze2d_teleop", "antigravity_brace"}
    for name in bundled_scripts():
        sc = load_script(script_path(name))
        times = [s.t for s in sc.steps]
        assert times == sorted(times) and sc.end_t >= times[-1]


def test_a_script_line_gives_a_port_command():
    sc = parse_script(['# comment', '',
                       ('{"t": 2, "command": "MotorPWM", "fields": {"motor": 1, "duty": 0.5,'
                       ' "duration_s": 3}}'),
                       '{"t": 1, "command": "Brace", "fields": {"extend": true}}',
                       '{"t": 9, "end": true}'])
    assert [s.command for s in sc.steps] == [P.Brace(True), P.MotorPWM(1, 0.5, 3.0)]
    assert sc.end_t == 9.0


@pytest.mark.parametrize("line, expected", [
    ("not json", "line 1: one JSON object a line"),
    ('{"command": "Feed"}', 'line 1: an object with a "t" key'),
    ('{"t": -1, "command": "Feed", "fields": {"rate_m_s": 0}}', 'line 1: "t" a time >= 0 s'),
    ('{"t": 1, "command": "Fly", "fields": {}}', "line 1: one of MotorPWM"),
    ('{"t": 1, "command": "MotorPWM", "fields": {"motor": 7, "duty": 1, "duration_s": 1}}',
     "line 1: valid command fields"),
    ('{"t": 1}', 'line 1: a "command"'),
])
def test_bad_script_lines_name_the_line_and_what_was_expected(line, expected):
    with pytest.raises(ModelFileError, match=expected.replace("(", r"\(")):
        parse_script([line], "s.jsonl")


def test_cli_runs_a_bundled_script_and_writes_the_recording(tmp_path, capsys):
    out = tmp_path / "rec.jsonl"
    png = tmp_path / "run.png"
    assert main(["sim", "antigravity", "--script", "antigravity_brace", "--out", str(out),
                 "--json", "--seed", "4", "--plot", str(png)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["plot"] == str(png) and png.stat().st_size > 10_000
    assert summary["route"] == ["FEED", "UP"] and summary["seed"] == 4
    records = list(read_recording(out))
    assert records[0]["type"] == "meta" and records[0]["network"] == "antigravity"
    assert any(r["type"] == "truth" and r["pipe"] == "UP" for r in records)
    assert sum(r["type"] == "telemetry" for r in records) == summary["reports"]


def test_cli_script_file_and_start(tmp_path, capsys):
    script = tmp_path / "s.jsonl"
    script.write_text('{"t": 0, "command": "SetPressure", "fields": {"pa": 5500}}\n'
                      '{"t": 1, "command": "Feed", "fields": {"rate_m_s": 0.02}}\n'
                      '{"t": 6, "end": true}\n')
    assert main(["sim", "maze2d", "--script", str(script), "--start", "J6:M7",
                 "--out", str(tmp_path / "r.jsonl")]) == 0
    out = capsys.readouterr().out
    assert "route     : M7" in out and "Simulated 6.000 s" in out


@pytest.mark.parametrize("argv, expected", [
    (["sim", "maze2d", "--script", "nope"], "no such script file or bundled script"),
    (["sim", "maze2d", "--script", "maze2d_teleop", "--start", "J3"], "start"),
    (["sim", "nonet", "--script", "maze2d_teleop"], "nonet"),
])
def test_cli_bad_input_is_one_line_and_exit_2(argv, expected, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "r.jsonl")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and err.startswith("vineplan sim: error:")
