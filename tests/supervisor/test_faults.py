"""One dry run per fault kind, each ending in its documented state, nothing lost from the log."""

from __future__ import annotations

import pytest

from tests.supervisor.conftest import make_port
from vineplan.fault_injection import EXPECTED_END, FAULT_KINDS
from vineplan.mission import run_mission
from vineplan.recording import command_from_dict, read_recording
from vineplan.supervisor import ACTUATOR_COMMANDS, Supervisor, SupervisorConfig


def fly(robot, planned, tmp_path, name="maze2d", faults=None, **kw):
    net, plan = planned[name]
    port = make_port(robot, net, plan.start, faults, brace_works=kw.pop("brace_works", True))
    seen: list[Supervisor] = []
    summary = run_mission(plan, robot, net, port, tmp_path / "log.jsonl",
                          on_tick=lambda s: seen.append(s) if not seen else None, **kw)
    return summary, list(read_recording(tmp_path / "log.jsonl")), seen[0]


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_each_fault_ends_in_its_documented_state(robot, planned, tmp_path, kind):
    summary, records, sup = fly(robot, planned, tmp_path, faults={kind: 20.0})
    assert summary.final_state == EXPECTED_END[kind], summary
    assert summary.success is (EXPECTED_END[kind] == "done")
    # nothing lost: every command the supervisor sent is in the log, in order, and the
    # summary is the last line
    logged = [command_from_dict(r) for r in records if r["type"] == "command"]
    assert logged == [c for _, c, _, _ in sup.sent]
    assert records[-1]["type"] == "event" and records[-1]["name"] == "summary"
    assert records[-1]["final_state"] == summary.final_state
    if kind != "line-noise":
        assert summary.faults, "the fault left no trace in the summary"
        assert min(t for t, _ in sup.faults) >= 20.0


@pytest.mark.parametrize("kind", ["link-drop", "heartbeat-stop"])
def test_latched_faults_stop_everything(robot, planned, tmp_path, kind):
    # wait in safe long enough for the device's dead man (1 s without a heartbeat)
    _, records, sup = fly(robot, planned, tmp_path, faults={kind: 20.0}, safe_wait_s=2.0)
    safe_at = next(r["t"] for r in records if r["type"] == "state" and r["name"] == "safe")
    after = [c for t, c, why, _ in sup.sent if t >= safe_at and isinstance(c, ACTUATOR_COMMANDS)]
    assert after == []
    device = sup.port.inner
    assert device.heartbeat_lost or device.estop_latched
    assert device.feed_rate == 0.0 and all(p is None for p in device.pulses)


def test_operator_estop_is_sent_within_100_ms(robot, planned, tmp_path):
    net, plan = planned["maze2d"]
    port = make_port(robot, net, plan.start)
    asked = []

    def operator(s):
        if not asked and s.port.now() >= 30.0:
            asked.append(s.port.now())
            s.estop()

    summary = run_mission(plan, robot, net, port, tmp_path / "log.jsonl", on_tick=operator)
    assert summary.final_state == "safe"
    estops = [r for r in read_recording(tmp_path / "log.jsonl")
              if r["type"] == "command" and r["command"] == "EStop"]
    assert estops and 0.0 <= estops[0]["t"] - asked[0] <= 0.1


def test_rearm_after_a_link_drop_resumes_to_the_goal(robot, planned, tmp_path):
    net, plan = planned["maze2d"]
    port = make_port(robot, net, plan.start)
    state = {"dropped": None, "rearmed": False}

    def operator(s):
        t = s.port.now()
        if state["dropped"] is None and t >= 25.0:
            port.dropped, state["dropped"] = True, t
        elif state["dropped"] and port.dropped and t >= state["dropped"] + 3.0:
            port.dropped = False
        elif state["dropped"] and not port.dropped and not state["rearmed"] \
                and s.state.value == "safe":
            state["rearmed"] = True
            s.rearm()

    summary = run_mission(plan, robot, net, port, tmp_path / "log.jsonl", on_tick=operator,
                          safe_wait_s=10.0)
    assert state["rearmed"]
    assert summary.final_state == "done" and summary.goal_reached, summary
    assert "link_lost" in summary.faults
    assert summary.pipes_taken == list(plan.pipes)


def test_verify_failures_re_steer_a_bounded_number_of_times(robot, planned, tmp_path):
    cfg = SupervisorConfig(max_resteers=2)
    summary, records, _ = fly(robot, planned, tmp_path, faults={"tendon-snap": 20.0},
                              config=cfg)
    corrections = [r for r in records if r["type"] == "event" and r["name"] == "off_target"]
    assert len(corrections) == 3  # two re-steers, then the third miss aborts
    assert summary.final_state == "aborted"


def test_stalls_retry_a_bounded_number_of_times(robot, planned, tmp_path):
    summary, records, _ = fly(robot, planned, tmp_path, faults={"motor-stall": 20.0},
                              config=SupervisorConfig(max_stall_retries=1))
    stalls = [r for r in records if r["type"] == "event" and r["name"] == "motor_stall"]
    assert len(stalls) == 2  # one retry, the second stall aborts
    assert summary.final_state == "aborted"


def test_a_wrong_branch_stops_and_reports_where(robot, planned, tmp_path):
    # the tendons break after verify passed at J2 and before the tip reaches the node:
    # the straightened tip takes J2's straight-on dead end S2 instead of M3
    summary, records, sup = fly(robot, planned, tmp_path, faults={"tendon-snap": 29.0},
                                replan=True)
    # re-planning from where the robot is (in S2): X2, the dead end ahead, has no way
    # to GOAL, so the mission stops with the planner's reason after the release
    assert summary.final_state == "aborted" and summary.reason == "no_route_after_wrong_branch"
    (replan,) = summary.extra["replan"]
    assert not replan["feasible"] and "GOAL" in replan["reason"]
    assert summary.wrong_branch == ["J2", "M3", "S2"]
    assert summary.pipes_taken[-1] == "S2"
    seen = [r for r in records if r["type"] == "event" and r["name"] == "wrong_branch_seen"]
    assert seen and seen[0]["expected"] == "M3" and seen[0]["seen"] == "S2"
    # stopped: nothing grows after the report
    t_seen = seen[0]["t"]
    feeds = [c.rate_m_s for t, c, _, _ in sup.sent if t >= t_seen and type(c).__name__ == "Feed"]
    assert all(rate == 0.0 for rate in feeds)
