"""`vineplan demo` (what `make demo` runs): both missions reach their goals, files written."""

from __future__ import annotations

import pytest

from vineplan.cli import main


@pytest.mark.slow
def test_demo_flies_the_maze_through_the_virtual_device_and_the_anti_gravity_branch(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "2 of 2 missions reached their goal" in text
    assert "virtual serial device" in text and "pipes taken        : FEED UP" in text
    for name in ("maze2d", "antigravity"):
        for f in ("plan.json", "log.jsonl", "route.png", "timeline.png"):
            assert (tmp_path / name / f).stat().st_size > 0
