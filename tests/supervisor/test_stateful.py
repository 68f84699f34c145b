"""Stateful property test: random fault, operator and time sequences against the supervisor.

Invariants: never growing while a fault is latched; the safe state one event away from
every state; no actuator command after safe until re-armed; every command one the plan,
the operator or the safety reflexes asked for. Events include wrong branches, with a
replanner that finds a route (the same one again) or not.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
    run_state_machine_as_test,
)

from tests.supervisor.conftest import make_port
from vineplan import port as P
from vineplan.errors import InfeasibleRouteError
from vineplan.mission import legs_from_plan, route_stretches
from vineplan.supervisor import (
    ACTUATOR_COMMANDS,
    TRANSITIONS,
    NewRoute,
    State,
    Supervisor,
    SupervisorConfig,
)

S = State


@pytest.fixture(scope="module")
def machine_class(robot, braced):
    net, plan = braced  # it holds, braces, steers, grows through, releases
    legs = legs_from_plan(plan, robot, net)
    cfg = SupervisorConfig()

    class SupervisorMachine(RuleBasedStateMachine):
        @initialize(seed=st.integers(0, 3), warm=st.integers(0, 9))
        def start(self, seed, warm):
            """Start the mission and let it run through ``warm`` state changes, so the
            random events also meet it deep in its cycle."""
            self.port = make_port(robot, net, plan.start, seed=seed)
            self.route_found = True
            self.sup = Supervisor(self.port, robot, legs, plan.length_m, config=cfg,
                                  route=route_stretches(plan, net), replanner=self.replanner)
            self.sup.start()
            self.operator_rearms = 0
            for _ in range(warm):
                self.until_the_state_changes()

        def _ticks(self, n):
            for _ in range(n):
                self.sup.tick()
                VISITED.add(self.sup.state)

        def replanner(self, sup, wrong, estimate):
            REPLANNED.add(self.route_found)
            if not self.route_found:
                raise InfeasibleRouteError(plan.start, plan.goal, [(wrong[0], "no way on")])
            return NewRoute(tuple(legs), plan.length_m, route_stretches(plan, net))

        @rule(found=st.booleans())
        def wrong_branch(self, found):
            """The tip is seen in another pipe; the re-plan finds a route or not."""
            if self.sup.state in (S.APPROACH, S.GROW_THROUGH, S.PASSIVE):
                self.route_found = found
                leg = self.sup.legs[min(self.sup.k, len(self.sup.legs) - 1)]
                self.sup.wrong_branch = (leg.junction, leg.to_pipe, "elsewhere")
                self.sup.fire("wrong_branch")
                assert self.sup.state in (S.RELEASE, S.ABORTED)
                VISITED.add(self.sup.state)
                self.until_the_state_changes()

        @rule(n=st.integers(1, 400))
        def let_time_pass(self, n):
            self._ticks(n)

        @rule()
        def until_the_state_changes(self):
            before = self.sup.state
            for _ in range(3000):
                self._ticks(1)
                if self.sup.state is not before:
                    break

        @rule(n=st.integers(1, 40))
        def link_drop(self, n):
            self.port.dropped = True
            self._ticks(n)
            self.port.dropped = False
            self._ticks(2)  # the link is back: what was lost gets through

        @rule()
        def operator_estop(self):
            t = self.port.now()
            self.sup.estop()
            self._ticks(1)
            assert self.sup.state is S.SAFE
            estops = [tc for tc, c, _, _ in self.sup.sent if isinstance(c, P.EStop) and tc >= t]
            assert estops and estops[0] - t <= 0.1

        @rule()
        def operator_rearm(self):
            if self.sup.state is S.SAFE:
                self.operator_rearms += 1
            self.sup.rearm()
            self.sup.tick()

        @rule()
        def operator_abort(self):
            self.sup.abort()
            self.sup.tick()
            VISITED.add(self.sup.state)

        @rule(kind=st.sampled_from(["motor-stall", "pressure-leak", "imu-freeze", "tendon-snap"]))
        def robot_fault(self, kind):
            self.port.inner.faults[kind] = self.port.now()

        @rule(kind=st.sampled_from(["motor-stall", "pressure-leak", "imu-freeze", "tendon-snap"]))
        def robot_fault_clears(self, kind):
            self.port.inner.faults.pop(kind, None)
            self.port.inner._snapped = set()

        @invariant()
        def safe_is_one_event_away(self):
            if self.sup.state is not S.SAFE:
                assert any(t.source is self.sup.state and t.event == "estop"
                           and t.target is S.SAFE for t in TRANSITIONS)

        @invariant()
        def nothing_moves_while_latched(self):
            latched = False
            for _, command, reason, state in self.sup.sent:
                if isinstance(command, P.EStop):
                    latched = True
                elif isinstance(command, P.Rearm):
                    assert reason == "operator"
                    latched = False
                elif latched and isinstance(command, ACTUATOR_COMMANDS):
                    assert reason == "safe" and command == P.SetPressure(0.0), command
            if self.sup.state is S.SAFE and self.port.now() - self.sup.safe_since > 2 * cfg.tick_s:
                world = self.port.inner  # the device behind the link is latched too
                assert world.estop_latched or world.heartbeat_lost
                assert world.feed_rate == 0.0 and all(p is None for p in world.pulses)

        @invariant()
        def every_command_is_asked_for(self):
            pressures = {0.0} | {min(max(g.pressure_pa, robot.operating_pressure),
                                     robot.max_pressure) for g in legs}
            rearms = 0
            for _, command, reason, state in self.sup.sent:
                assert reason in ("plan", "operator", "safety", "safe")
                if isinstance(command, P.MotorPWM):
                    assert state in (S.STEER, S.RELEASE, S.VERIFY), state
                elif isinstance(command, P.Brace) and command.extend:
                    assert state is S.BRACE and any(g.brace for g in legs)
                elif isinstance(command, P.SetPressure):
                    assert any(math.isclose(command.pa, p) for p in pressures), command
                elif isinstance(command, P.Feed):
                    assert command.rate_m_s in (0.0, cfg.grow_feed_m_s, cfg.approach_feed_m_s)
                    if command.rate_m_s > 0:
                        assert state in (S.PASSIVE, S.APPROACH, S.GROW_THROUGH), state
                elif isinstance(command, P.Rearm):
                    rearms += 1
            assert rearms <= self.operator_rearms

        @invariant()
        def never_growing_while_a_fault_is_latched(self):
            if self.sup.state is S.SAFE or (self.sup.tm is not None and (
                    P.Fault.ESTOP in self.sup.tm.faults or P.Fault.HEARTBEAT_LOST in self.sup.tm.faults)):
                assert self.sup.state not in (S.PASSIVE, S.APPROACH, S.GROW_THROUGH) \
                    or self.sup.tm.t <= self.sup.grace_until

    return SupervisorMachine


VISITED: set[State] = set()
REPLANNED: set[bool] = set()


def test_supervisor_invariants_hold_over_random_event_sequences(machine_class):
    run_state_machine_as_test(machine_class, settings=settings(
        max_examples=12, stateful_step_count=10, deadline=None, derandomize=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]))
    # the sequences got the mission through its cycle and its fault exits
    assert {S.HOLD, S.BRACE, S.STEER, S.SAFE, S.ABORTED, S.RELEASE} <= VISITED, VISITED
    assert REPLANNED  # wrong branches met the replanner (flying on: tests/mission)
