"""A minimal in-memory RobotPort: the test double the contract is first checked on.

It has a clock of its own (advanced only by ``poll``), motors that run for their
duration, a latched e-stop and a first-order pressure regulator. No physics.
"""

from __future__ import annotations

from vineplan import port as P
from vineplan.errors import LinkError


class FakePort:
    period_s = 0.01

    def __init__(self) -> None:
        self._t = 0.0
        self._until = [0.0, 0.0, 0.0]
        self._duty = [0.0, 0.0, 0.0]
        self._pressure = 0.0
        self._set_point = 0.0
        self._estop = False
        self._closed = False
        self.sent: list[P.Command] = []
        self._caps = P.Capabilities(name="fake")

    @property
    def capabilities(self) -> P.Capabilities:
        return self._caps

    def send(self, command: P.Command) -> None:
        P.check_command(command)
        if self._closed:
            raise LinkError("fake port is closed")
        self.sent.append(command)
        if isinstance(command, P.MotorPWM) and not self._estop:
            self._until[command.motor] = self._t + command.duration_s
            self._duty[command.motor] = command.duty
        elif isinstance(command, (P.StopMotors, P.EStop)):
            self._until = [0.0, 0.0, 0.0]
            self._estop = self._estop or isinstance(command, P.EStop)
        elif isinstance(command, P.Rearm):
            self._estop = False
        elif isinstance(command, P.SetPressure):
            self._set_point = command.pa

    def poll(self, timeout_s: float) -> P.Telemetry | None:
        if self._closed:
            raise LinkError("fake port is closed")
        if timeout_s < self.period_s:
            self._t += timeout_s
            return None
        self._t += self.period_s
        self._pressure += (self._set_point - self._pressure) * 0.1
        motors = tuple(
            P.MotorState(running=self._t < self._until[i],
                         duty=self._duty[i] if self._t < self._until[i] else 0.0)
            for i in range(3)
        )
        faults = frozenset({P.Fault.ESTOP}) if self._estop else frozenset()
        return P.Telemetry(t=self._t, pressure_pa=self._pressure, motors=motors, faults=faults)

    def now(self) -> float:
        return self._t

    def close(self) -> None:
        self._closed = True
