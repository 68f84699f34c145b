"""The recorder: telemetry, commands and truth as JSON lines; same seed, same bytes."""

from __future__ import annotations

import io

import pytest

import sims
from sims import VineSim
from tests.sims.conftest import Script, play, script
from vineplan import port as P
from vineplan.recording import read_recording, telemetry_from_dict


def _record(robot, seed, path, faults=()):
    """The maze run's first 60 s (through the first steer) with noisy sensors."""
    sim = VineSim(robot, "maze2d", seed=seed, recorder=path, faults=faults)
    sc = script("maze2d_teleop")
    play(sim, Script(sc.steps, 60.0))
    sim.close()
    return path.read_bytes()


def test_same_seed_same_recording_byte_for_byte(robot, tmp_path):
    faults = [sims.EncoderSlip(fraction=0.1, at_t=20.0), sims.ImuNan(at_arc=0.35)]
    a = _record(robot, 7, tmp_path / "a.jsonl", faults)
    b = _record(robot, 7, tmp_path / "b.jsonl", faults)
    assert a == b
    assert len(a) > 100_000 and b'"name":"fault","fault":"ImuNan"' in a


def test_another_seed_another_noise(robot, tmp_path):
    a = _record(robot, 7, tmp_path / "a.jsonl")
    b = _record(robot, 8, tmp_path / "b.jsonl")
    assert a != b


def test_recording_lines_carry_the_documented_fields(robot, tmp_path):
    path = tmp_path / "r.jsonl"
    sim = VineSim(robot, "antigravity", seed=1, recorder=path, truth_period_s=0.5,
                  faults=[sims.TipWedged(at_t=1.0)])
    sim.send(P.SetPressure(5500.0))
    sim.send(P.Heartbeat())
    tm = sim.step(1.2)
    sim.close()
    records = list(read_recording(path))
    assert records[0]["type"] == "meta" and records[0]["seed"] == 1
    kinds = {r["type"] for r in records}
    assert kinds == {"meta", "truth", "command", "telemetry", "event"}
    truth = [r for r in records if r["type"] == "truth"]
    assert [r["t"] for r in truth] == pytest.approx([0.0, 0.5, 1.0])
    for r in truth:
        assert {"tip_position", "tip_heading", "pipe", "arc_m", "roll"} <= set(r)
        assert len(r["tip_position"]) == 3 and r["pipe"] == "FEED"
    tel = [r for r in records if r["type"] == "telemetry"]
    assert len(tel) == 60                                   # 50 Hz for 1.2 s
    assert telemetry_from_dict(tel[-1]) == tm
    events = [r for r in records if r["type"] == "event"]
    assert events[0]["fault"] == "TipWedged" and events[0]["t"] == pytest.approx(1.0)
    commands = [r["command"] for r in records if r["type"] == "command"]
    assert commands == ["SetPressure", "Heartbeat"]


def test_recorder_on_a_stream_is_flushed_line_by_line(robot):
    stream = io.StringIO()
    sim = VineSim(robot, "maze2d", recorder=stream)
    sim.step(0.1)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith('{"type":"meta"') and len(lines) >= 6
    sim.close()
    assert not stream.closed                                # not ours to close
