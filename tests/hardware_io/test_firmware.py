"""The firmware state machine on an injected clock: acks, NAKs, once-only execution,
durations, the heartbeat dead man, bit flips. No pty, no threads, no wall clock."""

from __future__ import annotations

import random

import pytest

from hardware_io import codec as C
from hardware_io.firmware import DeviceLimits, Firmware
from tests.hardware_io.doubles import SensorPort
from tests.port.fake_port import FakePort
from vineplan import port as P


class StubbornPort(FakePort):
    """Motors run until StopMotors, whatever duration they were given."""

    def send(self, command):
        if isinstance(command, P.MotorPWM):
            command = P.MotorPWM(command.motor, command.duty, P.MAX_PWM_DURATION_S)
        super().send(command)


class Host:
    """Talks to a Firmware the way the link does, on a clock the test moves."""

    def __init__(self, fw: Firmware):
        self.fw = fw
        self.dec = C.Decoder()
        self.seq = 0
        self.reports: list[C.StateReport] = []
        self.replies: list[C.Body] = []

    def _take(self, data: bytes) -> None:
        for frame in self.dec.feed(data):
            if isinstance(frame.body, C.StateReport):
                self.reports.append(frame.body)
            elif isinstance(frame.body, (C.Ack, C.Nak, C.Caps)):
                self.replies.append(frame.body)

    def send(self, body, now: float, seq: int | None = None) -> C.Body | None:
        if seq is None:
            self.seq += 1
            seq = self.seq
        n = len(self.replies)
        self._take(self.fw.receive(C.encode(C.Frame(seq, body)), now))
        return self.replies[-1] if len(self.replies) > n else None

    def run(self, until: float, dt: float, now: float) -> float:
        while now < until:
            now = min(until, now + dt)
            self._take(self.fw.step(now))
        return now


def connect(fw: Firmware) -> Host:
    host = Host(fw)
    caps = host.send(C.Hello(), 0.0)
    assert isinstance(caps, C.Caps) and caps.version == C.PROTOCOL_VERSION
    return host


def test_hello_answers_with_the_capabilities():
    fw = Firmware(SensorPort(), heartbeat_period_s=0.05, board="esp32-base")
    caps = connect(fw).replies[0]
    assert caps.board == "esp32-base"
    assert caps.capabilities.heartbeat_period_s == 0.05
    assert caps.capabilities.max_pwm_duration_s == fw.limits.max_pwm_duration_s
    assert not caps.capabilities.spool_encoders


def test_wrong_version_is_refused():
    reply = Host(Firmware(SensorPort())).send(C.Hello(version=99), 0.0)
    assert isinstance(reply, C.Nak) and reply.code == "VERSION"


@pytest.mark.parametrize("cmd", [
    P.MotorPWM(0, 0.5, 0.6), P.SetPressure(25_000.0), P.Feed(0.5), P.Feed(-0.3),
])
def test_out_of_range_values_get_a_nak_and_are_not_executed(cmd):
    port = SensorPort()
    host = connect(Firmware(port))
    reply = host.send(cmd, 0.01)
    assert isinstance(reply, C.Nak) and reply.code == "RANGE"
    assert port.sent == []


def test_a_retry_is_answered_again_but_executed_once():
    port = SensorPort()
    host = connect(Firmware(port))
    first = host.send(P.SetPressure(5000.0), 0.01, seq=17)
    again = host.send(P.SetPressure(5000.0), 0.02, seq=17)
    assert first == again == C.Ack(17)
    assert port.sent == [P.SetPressure(5000.0)]
    assert host.fw.stats["duplicates"] == 1


def test_a_motor_stops_when_its_duration_ends_even_if_the_port_does_not_stop_it():
    port = StubbornPort()
    host = connect(Firmware(port))
    host.send(P.Heartbeat(), 0.0)
    host.send(P.MotorPWM(1, 0.5, 0.3), 0.0)
    host.send(P.MotorPWM(2, 0.5, 0.5), 0.0)
    now = host.run(0.25, 0.01, 0.0)
    host.send(P.Heartbeat(), now)
    host.run(0.45, 0.01, now)
    late = [r for r in host.reports if r.t_ms >= 330]
    assert late and not any(r.motors[1].running for r in late)
    assert all(r.motors[2].running for r in late if r.t_ms < 480)    # the other one goes on
    assert host.fw.stats["deadline_stops"] >= 1


def test_heartbeat_loss_stops_the_motors_within_three_periods_100_of_100():
    rng = random.Random(12)
    tripped = 0
    for _ in range(100):
        period = rng.uniform(0.02, 0.3)
        fw = Firmware(SensorPort(), heartbeat_period_s=period,
                      limits=DeviceLimits(max_pwm_duration_s=5.0))
        host = connect(fw)
        now = 0.0
        host.send(P.Heartbeat(), now)
        host.send(P.MotorPWM(rng.randrange(3), rng.choice([-1, 1]) * 0.6, 5.0), now)
        beats = rng.randint(1, 10)
        for _ in range(beats):                      # a live host, with some jitter
            now = host.run(now + period * rng.uniform(0.5, 1.2), period / 7, now)
            host.send(P.Heartbeat(), now)
        last_hb = now
        assert any(m.running for m in host.reports[-1].motors)
        host.run(last_hb + 5 * period, period * rng.uniform(0.02, 0.2), now)  # host died
        after = [r for r in host.reports if r.t_ms / 1000 > last_hb]
        stopped = [r for r in after if not any(m.running for m in r.motors)]
        assert stopped, "motors never stopped"
        first = stopped[0].t_ms / 1000
        assert first <= last_hb + 3 * period + 1e-3
        assert all(r in stopped for r in after if r.t_ms / 1000 >= first)
        assert P.Fault.HEARTBEAT_LOST in host.reports[-1].faults
        tripped += 1
    assert tripped == 100


def test_the_heartbeat_latch_holds_until_rearmed():
    fw = Firmware(SensorPort(), heartbeat_period_s=0.05)
    host = connect(fw)
    host.send(P.Heartbeat(), 0.0)
    host.run(0.5, 0.01, 0.0)
    assert fw.latch == "hb_lost"
    nak = host.send(P.MotorPWM(0, 0.5, 0.2), 0.5)
    assert isinstance(nak, C.Nak) and nak.code == "LATCHED"
    assert host.send(P.Rearm(), 0.5) == C.Ack(host.seq)
    assert fw.latch == "ok"
    assert isinstance(host.send(P.MotorPWM(0, 0.5, 0.2), 0.5), C.Ack)


def random_command(rng: random.Random) -> P.Command:
    return rng.choice([
        lambda: P.MotorPWM(rng.randrange(3), round(rng.uniform(-1, 1), 4),
                           round(rng.uniform(0.01, 0.5), 3)),
        lambda: P.SetPressure(round(rng.uniform(0, 20_000), 1)),
        lambda: P.Feed(round(rng.uniform(-0.2, 0.2), 5)),
        lambda: P.Brace(rng.random() < 0.5),
        lambda: P.StopMotors(),
    ])()


@pytest.mark.parametrize("error_rate", [0.01, 0.1, 0.5])
def test_bit_flips_at_a_set_rate_no_corrupted_command_executed(error_rate):
    rng = random.Random(int(error_rate * 1000))
    fw = Firmware(SensorPort())
    connect(fw)
    sent: dict[int, P.Command] = {}
    corrupted = 0
    for seq in range(100, 2100):
        cmd = random_command(rng)
        line = bytearray(C.encode(C.Frame(seq, cmd)))
        if rng.random() < error_rate:
            while True:
                i = rng.randrange(len(line) - 1)
                flipped = line[i] ^ (1 << rng.randrange(8))
                if flipped != ord("\n"):
                    break
            line[i] = flipped
            corrupted += 1
        else:
            sent[seq] = cmd
        fw.receive(bytes(line), 0.0)
    executed = dict(fw.executed)
    assert executed == sent                          # exactly the intact ones, as sent
    assert sum(fw.decode_errors.values()) == corrupted
    assert corrupted > 0
