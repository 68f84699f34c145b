"""The transition table: every state has its exits, the diagram is drawn from it."""

from __future__ import annotations

import pytest

from vineplan import supervisor as sv
from vineplan.supervisor import ACTIVE, TERMINAL, TRANSITIONS, State

S = State


def exits(state, event):
    return {t.target for t in TRANSITIONS if t.source is state and t.event == event}


@pytest.mark.parametrize("state", list(State))
def test_safe_is_one_event_away_from_every_state(state):
    assert exits(state, "estop") == {S.SAFE}
    if state is S.SAFE:
        assert exits(state, "rearm") == {S.HOLD}


@pytest.mark.parametrize("state", ACTIVE)
@pytest.mark.parametrize("event,targets", [
    ("link_lost", {S.SAFE}), ("heartbeat_lost", {S.SAFE}), ("abort", {S.ABORTED}),
])
def test_latching_faults_go_to_safe(state, event, targets):
    assert exits(state, event) == targets


@pytest.mark.parametrize("state", ACTIVE)
def test_every_active_state_has_a_stall_exit_and_a_timeout(state):
    assert exits(state, "motor_stall") == ({S.ABORTED} if state is S.RELEASE else {S.RELEASE})
    assert exits(state, "timeout") == {sv.TIMEOUT_EXIT[state]}
    assert sv.TIMEOUT_EXIT[state] in (S.ABORTED, S.RELEASE)


@pytest.mark.parametrize("state", [s for s in ACTIVE if s not in (S.PREFLIGHT, S.HOLD)])
def test_sensor_faults_hold(state):
    assert exits(state, "sensor_fault") == {S.HOLD}


def test_wrong_branch_only_while_growing():
    sources = {t.source for t in TRANSITIONS if t.event == "wrong_branch"}
    assert sources == {S.APPROACH, S.GROW_THROUGH, S.PASSIVE}
    # stop, or with a replanner release the tendons and go on along the new route
    assert {(t.target, t.guard) for t in TRANSITIONS if t.event == "wrong_branch"} == {
        (S.ABORTED, "no replan"), (S.RELEASE, "replan")}
    assert {(t.target, t.guard) for t in TRANSITIONS if t.source is S.RELEASE
            and t.event == "released" and ("replan" in t.guard or "new route" in t.guard)} == {
        (S.PASSIVE, "replanned"), (S.ABORTED, "no new route: abort")}


def test_terminal_states_only_leave_for_safe():
    for t in TRANSITIONS:
        if t.source in TERMINAL:
            assert t.event == "estop" and t.target is S.SAFE
    assert {t.event for t in TRANSITIONS if t.source is S.SAFE} == {"estop", "rearm"}


def test_every_state_is_reachable_from_idle_and_has_an_entry_action():
    seen, todo = {S.IDLE}, [S.IDLE]
    while todo:
        s = todo.pop()
        for t in TRANSITIONS:
            if t.source is s and t.target not in seen:
                seen.add(t.target)
                todo.append(t.target)
    assert seen == set(State)
    for s in State:
        assert callable(getattr(sv.Supervisor, f"_on_{s.value}"))


def test_guarded_choices_are_named():
    by_key = {}
    for t in TRANSITIONS:
        by_key.setdefault((t.source, t.event), []).append(t)
    for rows in by_key.values():
        if len({t.target for t in rows}) > 1:
            assert all(t.guard for t in rows), rows


def test_mermaid_draws_every_state():
    text = sv.mermaid()
    assert text.startswith("stateDiagram-v2")
    for s in State:
        assert s.value in text
    assert "verify --> steer: off_target [re-steers left]" in text


def test_the_documented_diagram_is_the_generated_one():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "supervisor.md").read_text()
    block = doc.split("```mermaid\n", 1)[1].split("```", 1)[0]
    assert block.strip() == sv.mermaid().strip()
