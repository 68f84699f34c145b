"""The link over a real pseudo-terminal against the virtual device: the port contract,
acknowledgements lost or doubled, garbage, unplug and replug, the dead man, paper mode.
Every wait is a poll with a timeout on the link's clock, or an event."""

from __future__ import annotations

import random
import socket
import threading
from collections import Counter

import pytest

from hardware_io import codec as C
from hardware_io.firmware import DeviceLimits, Firmware
from hardware_io.link import SerialLink
from tests.hardware_io.doubles import SensorPort
from tests.port.contract import PortContract, poll_until
from vineplan import port as P
from vineplan.errors import CommandRefusedError, LinkError, LinkLostError, LinkTimeoutError


class TestLinkOverVirtualDevice(PortContract):
    @pytest.fixture
    def port(self, make_device, make_link):
        return make_link(make_device(speed=2.0))


class AckMangler(Firmware):
    """Firmware whose replies to commands get lost or doubled on the way back."""

    def __init__(self, port, *, drop: int = 0, double: bool = False, **kw):
        super().__init__(port, **kw)
        self.drop = drop                         # replies lost per command (first ones)
        self.double = double
        self.seen: dict[int, int] = {}

    def receive(self, data: bytes, now: float) -> bytes:
        out = super().receive(data, now)
        kept = bytearray()
        for line in out.splitlines(keepends=True):
            frame = C.decode_line(line)
            if isinstance(frame.body, (C.Ack, C.Nak)):
                n = self.seen.get(frame.body.ack, 0)
                self.seen[frame.body.ack] = n + 1
                if n < self.drop:
                    continue
                if self.double:
                    kept += line
            kept += line
        return bytes(kept)


def executed(fw: Firmware, cmd) -> int:
    return sum(1 for _, c in fw.executed if c == cmd)


def test_lost_acks_are_retried_and_executed_once(make_device, make_link):
    fw = AckMangler(SensorPort(), drop=2)
    link = make_link(make_device(fw), ack_timeout_s=0.2, retries=3)
    link.send(P.SetPressure(4000.0))
    assert executed(fw, P.SetPressure(4000.0)) == 1
    h = link.health()
    assert h.retries == 2 and h.failures == 0 and fw.stats["duplicates"] == 2


def test_doubled_acks_are_counted_and_executed_once(make_device, make_link):
    fw = AckMangler(SensorPort(), double=True)
    link = make_link(make_device(fw))
    for pa in (1000.0, 2000.0, 3000.0):
        link.send(P.SetPressure(pa))
    assert [executed(fw, P.SetPressure(pa)) for pa in (1000.0, 2000.0, 3000.0)] == [1, 1, 1]
    assert poll_until(link, lambda tm: link.health().late_acks >= 3, 1.0) is not None
    assert link.health().retries == 0


def test_no_ack_at_all_is_a_reported_failure_after_bounded_retries(make_device, make_link):
    fw = AckMangler(SensorPort(), drop=10)
    link = make_link(make_device(fw), ack_timeout_s=0.03, retries=2)
    with pytest.raises(LinkTimeoutError) as info:
        link.send(P.Brace(True))
    assert info.value.tries == 3
    assert poll_until(link, lambda tm: fw.stats["duplicates"] >= 2, 2.0) is not None
    assert executed(fw, P.Brace(True)) == 1
    assert link.health().failures == 1 and fw.stats["duplicates"] == 2


def test_a_nak_for_a_bad_value_raises_and_is_not_executed(make_device, make_link):
    dev = make_device()
    link = make_link(dev)
    with pytest.raises(CommandRefusedError) as info:
        link.send(P.SetPressure(50_000.0))
    assert info.value.code == "RANGE"
    assert P.SetPressure(50_000.0) not in dev.firmware.port.sent


def test_telemetry_carries_every_field(make_device, make_link):
    link = make_link(make_device())
    link.send(P.Feed(0.05))
    link.send(P.Brace(True))
    tm = poll_until(link, lambda tm: tm.environment is not None and tm.encoder_count > 0
                    and tm.brace is P.BraceState.EXTENDED, 2.0)
    assert tm is not None
    assert tm.imu is not None and tm.imu.is_finite() and tm.imu.calibration == (3, 3, 2, 1)
    assert tm.environment == P.Environment(17.2, 0.394)
    assert tm.link_quality == 0.9
    h = link.health()
    assert h.seq_gaps == 0 and h.rx_errors == {} and h.telemetry_dropped == 0
    assert h.rtt_median_s is not None and h.device_heartbeat_age_s < 1.0


def test_long_motions_are_refreshed_past_the_device_cap(make_device, make_link):
    dev = make_device(speed=2.0)
    link = make_link(dev)
    cap = link.capabilities.max_pwm_duration_s
    link.send(P.MotorPWM(2, 0.4, 3 * cap))
    start = link.now()
    assert poll_until(link, lambda tm: link.now() - start > 2 * cap
                      and not tm.motors[2].running, 2 * cap) is None, "stopped at the cap"
    assert poll_until(link, lambda tm: not tm.motors[2].running, 2 * cap) is not None
    refreshes = [c for _, c in dev.firmware.executed if isinstance(c, P.MotorPWM)]
    assert len(refreshes) >= 3 and all(c.duration_s <= cap for c in refreshes)


def test_garbage_on_the_wire_is_counted_and_never_stops_the_link(make_device, make_link):
    dev = make_device()
    link = make_link(dev)
    before = Counter(link.health().rx_errors)     # a line cut by the flush at connect
    dev.inject(b"ets Jun  8 2016 00:22:57\r\nrst:0x1 (POWERON_RESET)\n" + b"\x00\xff" * 300
               + b"\n$1,STA,1,2*0000\n$5,WARP*" + b"%04X" % C.crc16(b"5,WARP") + b"\n")
    assert poll_until(link, lambda tm: sum(link.health().rx_errors.values())
                      - sum(before.values()) >= 5, 2.0)
    errors = Counter(link.health().rx_errors) - before
    assert errors == {"noise": 2, "oversized": 1, "crc": 1, "type": 1}
    link.send(P.SetPressure(100.0))                 # still talking


def test_unplug_is_reported_at_once_and_replug_reconnects(make_device, make_link):
    dev = make_device()
    link = make_link(dev)
    assert link.poll(1.0) is not None
    dev.unplug()
    with pytest.raises(LinkLostError, match="serial"):
        poll_until(link, lambda tm: False, 5.0)
    with pytest.raises(LinkLostError):
        link.send(P.Heartbeat())
    with pytest.raises(LinkError):                  # still unplugged: back-off, then give up
        link.reconnect(attempts=2, backoff_s=0.01)
    with pytest.raises(LinkLostError, match="reconnect failed"):
        link.poll(0.1)
    dev.replug()
    link.reconnect(attempts=5, backoff_s=0.01)
    assert link.health().connected and link.health().reconnects == 1
    assert poll_until(link, lambda tm: True, 1.0) is not None
    link.send(P.Rearm())                            # the device tripped while unplugged
    assert poll_until(link, lambda tm: not tm.faults, 1.0) is not None


def test_host_heartbeat_stops_device_stops_motors(make_device, make_link):
    dev = make_device(heartbeat_period_s=0.1, limits=DeviceLimits(max_pwm_duration_s=5.0))
    link = make_link(dev, auto_heartbeat=False)
    period = link.capabilities.heartbeat_period_s
    link.send(P.Heartbeat())
    link.send(P.MotorPWM(0, 0.5, 5.0))              # only the dead man can stop it early
    t_last = link.now()                             # acknowledged: the device saw the host
    seen: list[P.Telemetry] = []
    tm = poll_until(link, lambda tm: seen.append(tm) or not tm.motors[0].running, 10 * period)
    assert tm is not None and P.Fault.HEARTBEAT_LOST in tm.faults
    assert any(r.motors[0].running for r in seen)
    assert tm.t - t_last <= 3 * period
    assert dev.firmware.stats["heartbeat_trips"] == 1


def test_a_silent_device_is_a_lost_link(make_device, make_link):
    dev = make_device()
    link = make_link(dev, min_device_timeout_s=0.1)
    dev.stop()                                      # the board hangs; the pty stays
    with pytest.raises(LinkLostError, match="heartbeat"):
        poll_until(link, lambda tm: False, 5.0)


def test_no_handshake_is_a_clear_link_error(make_device):
    dev = make_device(protocol="paper")
    with pytest.raises(LinkError, match="handshake"):
        SerialLink(dev.path, connect_timeout_s=0.2, ack_timeout_s=0.05)


def test_a_missing_port_is_a_clear_link_error(tmp_path):
    with pytest.raises(LinkError, match="cannot open"):
        SerialLink(str(tmp_path / "ttyNONE"))


def test_paper_mode_drives_motors_and_reads_the_imu(make_device, make_link):
    dev = make_device(protocol="paper")
    link = make_link(dev)
    assert link.capabilities.heartbeat_period_s is None
    link.send(P.MotorPWM(1, 0.5, 0.3))
    tm = poll_until(link, lambda tm: tm.motors[1].running, 1.0)
    assert tm is not None and tm.imu is not None
    assert P.MotorPWM(1, 0.5, 0.3) in dev.firmware.port.sent
    assert poll_until(link, lambda tm: not tm.motors[1].running, 1.0) is not None
    with pytest.raises(CommandRefusedError, match="paper"):
        link.send(P.SetPressure(5500.0))
    link.send(P.EStop())
    link.send(P.MotorPWM(0, 0.5, 0.3))              # refused host side while latched
    assert poll_until(link, lambda tm: P.Fault.ESTOP in tm.faults, 1.0) is not None
    assert P.MotorPWM(0, 0.5, 0.3) not in dev.firmware.port.sent
    assert sum(1 for _, c in dev.firmware.executed if c == P.StopMotors()) >= 3


def test_a_host_that_stops_polling_loses_its_heartbeat(make_device, make_link):
    tripped = threading.Event()
    fw = Firmware(SensorPort(), on_latch=lambda why: why == "hb_lost" and tripped.set())
    link = make_link(make_device(fw))               # auto heartbeat, while the host is active
    link.send(P.MotorPWM(0, 0.5, 30.0))
    assert poll_until(link, lambda tm: tm.motors[0].running, 1.0) is not None
    assert not tripped.is_set()
    assert tripped.wait(5.0), "the device kept running for a host that stopped calling"
    tm = poll_until(link, lambda tm: P.Fault.HEARTBEAT_LOST in tm.faults, 1.0)
    assert tm is not None and not tm.motors[0].running


class BitFlipper(Firmware):
    """Firmware whose outgoing lines get one flipped bit at ``rate`` (never a newline)."""

    def __init__(self, port, rate: float, seed: int = 1, **kw):
        super().__init__(port, **kw)
        self.rng = random.Random(seed)
        self.rate = rate
        self.flipped = 0
        self.active = False

    def step(self, now: float) -> bytes:
        out = super().step(now)
        if not self.active:
            return out
        lines = []
        for line in out.splitlines(keepends=True):
            if self.rng.random() < self.rate:
                b = bytearray(line)
                i = self.rng.randrange(len(b) - 1)
                b[i] ^= 1 << self.rng.randrange(8)
                if b[i] != ord("\n"):
                    line = bytes(b)
                    self.flipped += 1
            lines.append(line)
        return b"".join(lines)


def test_bit_flips_from_the_device_are_counted_and_dropped(make_device, make_link):
    fw = BitFlipper(SensorPort(), rate=0.1, heartbeat_period_s=0.2)
    dev = make_device(fw, speed=2.0)
    link = make_link(dev)
    before = link.health()          # the line cut by the flush at connect is not a flip
    with dev.lock:
        fw.active = True
    seen = []
    poll_until(link, lambda tm: seen.append(tm) and False, 4.0)
    with dev.lock:
        fw.active = False
    poll_until(link, lambda tm: False, 0.5)          # what was in flight
    h = link.health()
    assert fw.flipped > 20
    assert sum(h.rx_errors.values()) - sum(before.rx_errors.values()) == fw.flipped
    assert h.seq_gaps - before.seq_gaps == fw.flipped   # each dropped line is one gap
    assert all(tm.imu is None or tm.imu.is_finite() for tm in seen)


def test_a_device_of_another_protocol_version_is_named(make_device):
    dev = make_device(version=C.PROTOCOL_VERSION + 1)
    with pytest.raises(LinkError, match=f"VERSION.*device speaks {C.PROTOCOL_VERSION + 1}"):
        SerialLink(dev.path)


def test_a_silent_paper_device_is_a_lost_link(make_device, make_link):
    dev = make_device(protocol="paper")
    link = make_link(dev, paper_silence_s=0.2, min_device_timeout_s=0.1)
    assert link.poll(1.0) is not None
    dev.stop()
    with pytest.raises(LinkLostError, match="no report"):
        poll_until(link, lambda tm: False, 5.0)


def test_a_new_motion_replaces_a_refreshed_one(make_device, make_link):
    dev = make_device(speed=2.0)
    link = make_link(dev)
    link.send(P.MotorPWM(0, 0.4, 3.0))
    assert poll_until(link, lambda tm: tm.motors[0].duty == 0.4, 1.0) is not None
    link.send(P.MotorPWM(0, -0.3, 0.2))
    n = len(dev.firmware.executed)
    assert poll_until(link, lambda tm: not tm.motors[0].running, 1.0) is not None
    poll_until(link, lambda tm: False, 1.0)          # long enough for any stale refresh
    later = [c for _, c in list(dev.firmware.executed)[n:] if isinstance(c, P.MotorPWM)]
    assert later == []
    tm = link.poll(0.5)
    assert tm is not None and not tm.motors[0].running


def test_the_link_opens_any_serial_for_url_transport():
    # loop:// echoes: in paper mode the link reads its own command back, as noise
    with SerialLink("loop://", protocol="paper") as link:
        link.send(P.MotorPWM(0, 0.5, 0.3))
        assert poll_until(link, lambda tm: True, 0.3) is None
        assert link.health().rx_errors == {"noise": 1}


class TcpBridge:
    """A TCP server on localhost relaying one client to a serial port (ser2net's job)."""

    def __init__(self, path: str):
        import serial as pyserial

        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.ser = pyserial.serial_for_url(path, timeout=0.01)
        self.stop = threading.Event()
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        conn, _ = self.server.accept()
        conn.settimeout(0.01)
        while not self.stop.is_set():
            data = self.ser.read(4096)
            if data:
                conn.sendall(data)
            try:
                data = conn.recv(4096)
            except TimeoutError:
                continue
            if not data:
                break
            self.ser.write(data)
        conn.close()
        self.ser.close()

    def close(self):
        self.stop.set()
        self.server.close()


def test_the_link_works_over_socket_url(make_device):
    dev = make_device()
    bridge = TcpBridge(dev.path)
    try:
        with SerialLink(f"socket://127.0.0.1:{bridge.port}") as link:
            assert link.capabilities.name == "virtual-esp32"
            link.send(P.SetPressure(3000.0))
            assert poll_until(link, lambda tm: abs(tm.pressure_pa - 3000.0) < 300, 3.0)
    finally:
        bridge.close()


class BrokenPort(SensorPort):
    def poll(self, timeout_s):
        if self.n >= 5:
            raise RuntimeError("simulator bug")
        return super().poll(timeout_s)


def test_a_device_whose_port_fails_says_why_and_falls_silent(make_device, make_link):
    dev = make_device(BrokenPort())
    link = make_link(dev, min_device_timeout_s=0.1)
    with pytest.raises(LinkLostError, match="heartbeat"):
        poll_until(link, lambda tm: False, 5.0)
    assert isinstance(dev.error, RuntimeError)
