"""What the base-station ESP32 does, as a pure state machine on an injected clock.

``Firmware`` wraps any RobotPort (the simulator, a test double) and answers the wire
the way the project's firmware would, in either protocol mode: ``receive(data, now)``
takes bytes from the host, ``step(now)`` advances the wrapped port to ``now`` (device
seconds since boot) with ``poll`` and emits reports, heartbeats and safety stops; both
return the bytes to send back. No I/O, no threads, no wall clock: the pty runner
(hardware_io.virtual) paces it, tests drive it with any clock they like.

Device-side safety, as firmware should enforce it:
- every motor stops when its duration ends (the device never trusts the wrapped port
  or the host for that);
- robust mode: when no host heartbeat (or command) came for ``heartbeat_timeout_periods``
  periods, motors stop, the feed holds, and the latch ``hb_lost`` refuses motion until
  Rearm (pressure is held: venting would collapse the body in the pipe);
- EStop latches the same way; out-of-range values get a NAK and are not executed;
- a retried command (same sequence number) is answered again, never executed twice.
"""

from __future__ import annotations

from collections import Counter, OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass

from hardware_io import codec as C
from hardware_io import paper as PP
from vineplan import port as P
from vineplan.errors import InvalidInputError, VineplanError

PROTOCOLS = ("robust", "paper")
_CLOCK_SLACK_S = 1e-6


def check_protocol(protocol: str) -> str:
    if protocol not in PROTOCOLS:
        raise InvalidInputError("protocol", protocol, "'robust' or 'paper'")
    return protocol


@dataclass(frozen=True)
class DeviceLimits:
    """What the firmware accepts; beyond it a command gets NAK RANGE.

    max_pressure_pa: 20 kPa, estimate (about 4x the paper's 5.5 kPa operating pressure,
    well under what a thin LDPE body bursts at). max_feed_m_s: 0.2 m/s, estimate (the
    paper grows a few cm/s). max_pwm_duration_s: 0.5 s, our dead-man cap: a longer
    motion is refreshed by the host (hardware_io.link does it).
    """

    max_pressure_pa: float = 20_000.0
    max_feed_m_s: float = 0.2
    max_pwm_duration_s: float = 0.5


class Firmware:
    """The virtual base-station firmware around ``port`` (any RobotPort).

    protocol : "robust" (default) or "paper". heartbeat_period_s : device time between
    DHB lines, and the period the host must keep (robust). report_period_s : device time
    between reports (the firmware's loop; each advances the wrapped port with poll).
    on_latch : called with "estop" or "hb_lost" when a latch engages (tests wait on it).
    version : the protocol version the firmware speaks (a HELLO of another gets NAK).
    """

    def __init__(self, port: P.RobotPort, *, protocol: str = "robust",
                 board: str = "virtual-esp32", heartbeat_period_s: float = 0.1,
                 heartbeat_timeout_periods: float = 2.5, report_period_s: float = 0.01,
                 limits: DeviceLimits = DeviceLimits(),
                 paper_full_scale: int = PP.PAPER_FULL_SCALE,
                 on_latch: Callable[[str], None] | None = None,
                 version: int = C.PROTOCOL_VERSION):
        self.port = port
        self.protocol = check_protocol(protocol)
        self.board = board
        self.heartbeat_period_s = heartbeat_period_s
        self.heartbeat_timeout_s = heartbeat_timeout_periods * heartbeat_period_s
        self.report_period_s = report_period_s
        self.limits = limits
        self.full_scale = paper_full_scale
        self.on_latch = on_latch
        self.version = version
        self._port_t0 = port.now()
        self._decoder: C.Decoder | PP.PaperDecoder = (
            C.Decoder() if protocol == "robust" else PP.PaperDecoder("command", paper_full_scale))
        self._seq = 0
        self._answered: OrderedDict[int, bytes] = OrderedDict()   # host seq -> reply
        self._deadline = [0.0, 0.0, 0.0]
        self._duty = [0.0, 0.0, 0.0]
        self._running_reported = [False, False, False]
        self._host_seen_at: float | None = None
        self.latch = "ok"        # "ok", "estop", "hb_lost"
        self._next_report = 0.0
        self._next_hb = 0.0
        self._last_imu: P.ImuSample | None = None
        self._report_t = 0.0
        self.now = 0.0
        self.stats: Counter[str] = Counter()
        self.executed: deque[tuple[int, P.Command]] = deque(maxlen=100_000)

    # ------------------------------------------------------------------ host input

    @property
    def decode_errors(self) -> Counter[str]:
        return self._decoder.errors

    def receive(self, data: bytes, now: float) -> bytes:
        """Handle bytes from the host at device time ``now``; returns the reply bytes."""
        self.now = max(self.now, now)
        out = bytearray()
        for msg in self._decoder.feed(data):
            if self.protocol == "robust":
                out += self._robust(msg)
            else:
                self._paper(msg)
        return bytes(out)

    def _frame(self, body: C.Body) -> bytes:
        self._seq = (self._seq + 1) % C.SEQ_MODULO
        return C.encode(C.Frame(self._seq, body))

    def _robust(self, frame: C.Frame) -> bytes:
        body = frame.body
        if isinstance(body, P.Heartbeat):
            self._host_seen_at = self.now
            self.stats["host_heartbeats"] += 1
            return b""
        if not isinstance(body, (C.Hello, *P.COMMAND_TYPES)):
            self.stats["wrong_direction"] += 1       # telemetry types are device -> host
            return b""
        if isinstance(body, C.Hello):
            self._answered.clear()
        elif frame.seq in self._answered:            # a retry: answer again, do not execute
            self.stats["duplicates"] += 1
            self._answered.move_to_end(frame.seq)
            return self._answered[frame.seq]
        self._host_seen_at = self.now
        reply = self._frame(self._execute(frame.seq, body))
        self._answered[frame.seq] = reply
        while len(self._answered) > 64:
            self._answered.popitem(last=False)
        return reply

    def _execute(self, seq: int, body) -> C.Body:
        lim = self.limits
        if isinstance(body, C.Hello):
            if body.version != self.version:
                return C.Nak(seq, "VERSION", f"device speaks {self.version}")
            return C.Caps(seq, self.version, self.board, self.capabilities)
        moving = isinstance(body, P.MotorPWM) or (isinstance(body, P.Feed) and body.rate_m_s)
        if moving and self.latch != "ok":
            self.stats["refused"] += 1
            return C.Nak(seq, "LATCHED", f"{self.latch} latched, Rearm first")
        if isinstance(body, P.MotorPWM) and body.duration_s > lim.max_pwm_duration_s:
            return self._range(seq, f"duration over {lim.max_pwm_duration_s:g} s, refresh")
        if isinstance(body, P.SetPressure) and body.pa > lim.max_pressure_pa:
            return self._range(seq, f"pressure over {lim.max_pressure_pa:g} Pa")
        if isinstance(body, P.Feed) and abs(body.rate_m_s) > lim.max_feed_m_s:
            return self._range(seq, f"feed over {lim.max_feed_m_s:g} m/s")
        try:
            self._apply(body)
        except VineplanError as exc:
            self.stats["refused"] += 1
            return C.Nak(seq, "BUSY", str(exc)[:60].replace(",", ";").replace("*", "x"))
        self.executed.append((seq, body))
        self.stats["executed"] += 1
        return C.Ack(seq)

    def _latch(self, why: str) -> None:
        self.latch = why
        if self.on_latch is not None:
            self.on_latch(why)

    def _range(self, seq: int, why: str) -> C.Nak:
        self.stats["refused"] += 1
        return C.Nak(seq, "RANGE", why)

    def _apply(self, cmd: P.Command) -> None:
        """Execute a checked command on the wrapped port and the device's own state."""
        if isinstance(cmd, P.MotorPWM):
            self._deadline[cmd.motor] = self.now + cmd.duration_s
            self._duty[cmd.motor] = cmd.duty
        elif isinstance(cmd, (P.StopMotors, P.EStop)):
            self._deadline = [0.0, 0.0, 0.0]
            if isinstance(cmd, P.EStop):
                self._latch("estop")
        elif isinstance(cmd, P.Rearm):
            self.latch = "ok"
            self._host_seen_at = self.now
        self.port.send(cmd)

    def _paper(self, cmd: PP.PaperCommand) -> None:
        self.stats["executed"] += 1
        if cmd.pwm == 0 or cmd.duration_s == 0.0:
            self._stop_motor(cmd.motor)
            self.executed.append((-1, P.StopMotors()))
            return
        pwm = P.MotorPWM(cmd.motor, cmd.pwm / self.full_scale, cmd.duration_s)
        self._apply(pwm)
        self.executed.append((-1, pwm))

    def _stop_motor(self, motor: int) -> None:
        """Stop one motor: the port stops all, so the others are restarted with what is
        left of their durations."""
        self._deadline[motor] = 0.0
        self.port.send(P.StopMotors())
        for m in range(3):
            left = self._deadline[m] - self.now
            if left > 1e-6:
                self.port.send(P.MotorPWM(m, self._duty[m], min(left, P.MAX_PWM_DURATION_S)))

    # ------------------------------------------------------------------ time steps

    @property
    def capabilities(self) -> P.Capabilities:
        inner = self.port.capabilities
        robust = self.protocol == "robust"
        return P.Capabilities(
            name=self.board, spool_encoders=inner.spool_encoders,
            motor_current=inner.motor_current, brace_sensing=inner.brace_sensing,
            base_encoder=inner.base_encoder, imu=inner.imu,
            environment=inner.environment and robust,
            pressure_sensor=inner.pressure_sensor and robust,
            max_pwm_duration_s=self.limits.max_pwm_duration_s if robust
            else P.MAX_PWM_DURATION_S,
            heartbeat_period_s=self.heartbeat_period_s if robust else None)

    @property
    def next_due(self) -> float:
        """Device time of the next report or heartbeat (a runner may sleep until then)."""
        return min(self._next_report, self._next_hb if self.protocol == "robust" else 1e300)

    def step(self, now: float) -> bytes:
        """Advance to device time ``now``: safety, reports, heartbeat. Returns bytes out."""
        self.now = max(self.now, now)
        out = bytearray()
        self._watchdog()
        while self._next_report <= self.now:
            out += self._advance(self._next_report)
            self._next_report += self.report_period_s
        self._enforce_deadlines()
        if self.protocol == "robust" and self._next_hb <= self.now:
            out += self._frame(C.DeviceHeartbeat(self._ms(self.now), self.latch))
            self._next_hb = self.now + self.heartbeat_period_s
        return bytes(out)

    def _watchdog(self) -> None:
        if self.protocol != "robust" or self._host_seen_at is None or self.latch != "ok":
            return
        if self.now - self._host_seen_at > self.heartbeat_timeout_s:
            self._latch("hb_lost")
            self.stats["heartbeat_trips"] += 1
            self._deadline = [0.0, 0.0, 0.0]
            self.port.send(P.StopMotors())
            self.port.send(P.Feed(0.0))

    def _enforce_deadlines(self) -> None:
        # a report taken a loop after a deadline that still shows the motor running
        late = [m for m in range(3) if self._running_reported[m]
                and self._deadline[m] + self.report_period_s < self._report_t]
        for m in late:
            self.stats["deadline_stops"] += 1
            self._stop_motor(m)
            self._running_reported[m] = False

    @staticmethod
    def _ms(t: float) -> int:
        return max(0, round(t * 1000.0)) % 2**32

    def _advance(self, t: float) -> bytes:
        """Poll the wrapped port up to device time ``t``; one report per telemetry."""
        out = bytearray()
        target = self._port_t0 + t
        for _ in range(1000):                   # bound: a port whose clock does not move
            left = target - self.port.now()
            if left <= _CLOCK_SLACK_S:
                break
            # the slack keeps float drift from cutting a poll just short of a report
            tm = self.port.poll(left + _CLOCK_SLACK_S)
            if tm is not None:
                out += self._report(tm)
        return bytes(out)

    def _report(self, tm: P.Telemetry) -> bytes:
        t_ms = self._ms(tm.t - self._port_t0)
        self._running_reported = [m.running for m in tm.motors]
        self._report_t = tm.t - self._port_t0
        faults = set(tm.faults)
        if self.latch == "estop":
            faults.add(P.Fault.ESTOP)
        if self.latch == "hb_lost":
            faults.add(P.Fault.HEARTBEAT_LOST)
        imu = tm.imu
        if imu is not None and not imu.is_finite():
            faults.add(P.Fault.IMU_STALE)      # the firmware never puts a NaN on the wire
            imu = None
        if self.protocol == "paper":
            self._last_imu = imu or self._last_imu
            if self._last_imu is None:
                return b""
            self.stats["reports"] += 1
            return PP.encode_report(PP.PaperReport(t_ms, self._last_imu, tm.encoder_count))
        out = bytearray()
        if imu is not None:
            out += self._frame(C.ImuReport(t_ms, imu))
        if tm.environment is not None:
            out += self._frame(C.EnvReport(t_ms, tm.environment))
        if tm.link_quality is not None:
            out += self._frame(C.LinkReport(t_ms, min(1.0, max(0.0, tm.link_quality))))
        self.stats["reports"] += 1
        out += self._frame(C.StateReport(
            t_ms, tm.encoder_count, tm.released_length_m, tm.pressure_pa, tm.brace,
            tm.brace_grip, tm.motors, frozenset(faults)))
        return bytes(out)
