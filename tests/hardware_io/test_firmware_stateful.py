"""A stateful property test of the firmware's safety: any sequence of commands, retries,
heartbeats and time steps, and never a motor running past its duration, past the dead
man, or while e-stopped; never a command executed twice or a refused one executed."""

from __future__ import annotations

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from hardware_io import codec as C
from hardware_io.firmware import Firmware
from tests.hardware_io.doubles import SensorPort
from vineplan import port as P

PERIOD = 0.05            # heartbeat period, s
SLACK = 0.025            # two report periods: a stop shows in the next reports


class FirmwareSafety(RuleBasedStateMachine):
    def __init__(self):
        super().__init__()
        self.port = SensorPort()
        self.fw = Firmware(self.port, heartbeat_period_s=PERIOD)
        self.dec = C.Decoder()
        self.t = 0.0
        self.seq = 0
        self.sent: dict[int, P.Command] = {}
        self.refused: set[int] = set()
        self.deadline = [0.0, 0.0, 0.0]      # latest end of an accepted motion
        self.host_seen = 0.0
        self.estop_at: float | None = None
        self.reports: list[C.StateReport] = []
        self._take(self.fw.receive(C.encode(C.Frame(0, C.Hello())), 0.0))

    def _take(self, data: bytes) -> list[C.Body]:
        replies = []
        for frame in self.dec.feed(data):
            if isinstance(frame.body, C.StateReport):
                self.reports.append(frame.body)
            elif isinstance(frame.body, (C.Ack, C.Nak)):
                replies.append(frame.body)
        return replies

    def _send(self, cmd: P.Command, seq: int | None = None) -> C.Body | None:
        if seq is None:
            self.seq += 1
            seq = self.seq
        self.sent.setdefault(seq, cmd)
        replies = self._take(self.fw.receive(C.encode(C.Frame(seq, cmd)), self.t))
        reply = replies[-1] if replies else None
        if isinstance(reply, C.Nak):
            self.refused.add(seq)
        return reply

    def _alive(self) -> None:
        if self.fw.latch == "ok":
            self.host_seen = self.t

    @rule(motor=st.integers(0, 2), duty=st.integers(-100, 100),
          dur_ms=st.integers(1, 700))
    def motor(self, motor, duty, dur_ms):
        self._alive()
        cmd = P.MotorPWM(motor, duty / 100, dur_ms / 1000)
        if isinstance(self._send(cmd), C.Ack):
            self.deadline[motor] = self.t + cmd.duration_s

    @precondition(lambda self: self.seq > 0)
    @rule(back=st.integers(0, 3))
    def retry(self, back):
        seq = max(1, self.seq - back)
        before = len(self.fw.executed)
        self._send(self.sent[seq], seq=seq)
        assert len(self.fw.executed) == before          # a retry never executes

    @rule()
    def stop(self):
        self._alive()
        if isinstance(self._send(P.StopMotors()), C.Ack):
            self.deadline = [min(d, self.t) for d in self.deadline]

    @rule()
    def estop(self):
        self._alive()
        if isinstance(self._send(P.EStop()), C.Ack):
            self.deadline = [min(d, self.t) for d in self.deadline]
            self.estop_at = self.t if self.estop_at is None else self.estop_at

    @rule()
    def rearm(self):
        if isinstance(self._send(P.Rearm()), C.Ack):
            self.estop_at = None
            self.host_seen = self.t

    @rule()
    def heartbeat(self):
        self._take(self.fw.receive(C.encode(C.Frame(0, P.Heartbeat())), self.t))
        self._alive()

    @rule(pa=st.integers(0, 30_000))
    def pressure(self, pa):
        self._alive()
        self._send(P.SetPressure(float(pa)))

    @rule(dt_ms=st.integers(1, 300))
    def wait(self, dt_ms):
        end = self.t + dt_ms / 1000
        n = len(self.reports)
        while self.t < end:
            self.t = min(end, self.t + 0.004)
            self._take(self.fw.step(self.t))
        for r in self.reports[n:]:
            t = r.t_ms / 1000
            for m, state in enumerate(r.motors):
                if state.running:
                    assert t <= self.deadline[m] + SLACK, "ran past its duration"
                    assert t <= self.host_seen + 2.5 * PERIOD + SLACK, "ran past the dead man"
                    assert self.estop_at is None or t <= self.estop_at + SLACK, "ran e-stopped"

    @invariant()
    def executed_once_and_never_refused(self):
        seqs = [s for s, _ in self.fw.executed]
        assert len(seqs) == len(set(seqs))
        assert not set(seqs) & self.refused
        assert all(self.sent[s] == c for s, c in self.fw.executed)


FirmwareSafety.TestCase.settings = settings(max_examples=60, stateful_step_count=40,
                                            deadline=None)
TestFirmwareSafety = FirmwareSafety.TestCase
