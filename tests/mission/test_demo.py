"""`vineplan demo` (what `make demo` runs): both missions reach their goals, files written,
the anti-gravity branch braced."""

from __future__ import annotations

import pytest

from vineplan.cli import main
from vineplan.recording import read_recording


@pytest.mark.slow
def test_demo_flies_the_maze_through_the_virtual_device_and_the_anti_gravity_branch(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "2 of 2 missions reached their goal" in text
    assert "virtual serial device" in text and "pipes taken        : FEED UP" in text
    for name in ("maze2d", "antigravity"):
        for f in ("plan.json", "log.jsonl", "route.png", "timeline.png"):
            assert (tmp_path / name / f).stat().st_size > 0
    # the anti-gravity branch with the paper's sequence: vent, brace, steer, grow, release
    records = list(read_recording(tmp_path / "antigravity" / "log.jsonl"))
    states = [r["name"] for r in records if r["type"] == "state"]
    i = states.index("hold")
    assert states[i:i + 6] == ["hold", "brace", "steer", "verify", "grow_through", "release"]
    assert [r["fields"]["extend"] for r in records
            if r["type"] == "command" and r["command"] == "Brace"][-2:] == [True, False]
    assert "brace" not in [r["name"] for r in read_recording(tmp_path / "maze2d" / "log.jsonl")
                           if r["type"] == "state"]       # the maze's level turns: unbraced
