"""The serial link: a RobotPort over ``serial.serial_for_url``.

``SerialLink(url)`` opens a real port (``/dev/ttyUSB0``), ``socket://host:port``, or the
virtual device's pseudo-terminal, reads it on pyserial's ``threaded.ReaderThread``,
decodes with the pure codecs (hardware_io.codec, hardware_io.paper) and implements the
port: ``send`` waits for the acknowledgement (robust mode), ``poll`` delivers telemetry.

Robust mode. On connect the link sends HELLO and waits for CAPS (protocol version,
board, sensors, the device's duration cap and heartbeat period). Each command is sent
with a new sequence number and retried with the same number (the device executes it
once) up to ``retries`` times, ``ack_timeout_s`` apart; no answer at all raises
LinkTimeoutError, a NAK raises CommandRefusedError -- except NAK LATCHED (motion while
the device is e-stopped or tripped), which is the robot's state: logged, counted and
reported by the ESTOP / HEARTBEAT_LOST fault flags in telemetry. A keeper thread sends
the host heartbeat every period and refreshes a MotorPWM longer than the device's cap,
but only while the host keeps calling ``send`` or ``poll`` (within
``host_idle_periods`` periods): a hung supervisor stops its heartbeat and the device
stops the motors (dead man).

Loss. A ``SerialException`` (USB unplugged) or device heartbeats missing for
``device_timeout_periods`` periods marks the link lost; every ``send`` and ``poll`` then
raises LinkLostError at once, and ``reconnect()`` retries with exponential back-off.
Health (heartbeat age, error counters, sequence gaps, round-trip times) is
``health()``.

Clock. ``now()`` is the host's monotonic clock since the link was built, times
``speed`` (default 1), or the ``clock`` it is given (a dry run's shared
hardware_io.clock.ScaledClock, which a stall of the process does not advance). A virtual device run at the same ``speed`` keeps all device
timing (durations, heartbeat periods, report times) in proportion; the transport's own
timeouts (``ack_timeout_s``, ``connect_timeout_s``) stay in wall seconds. A report's
``t`` is the device's time stamp mapped onto ``now()`` by the smallest observed offset
(so the report's age is the wire latency at most), never later than its reception.
"""

from __future__ import annotations

import itertools
import logging
import statistics
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Self

import serial
import serial.threaded

from hardware_io import codec as C
from hardware_io import paper as PP
from hardware_io.firmware import check_protocol
from hardware_io.reader import reader_thread
from vineplan import port as P
from vineplan.errors import (
    CommandRefusedError,
    InvalidInputError,
    LinkError,
    LinkLostError,
    LinkTimeoutError,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LinkHealth:
    """A snapshot of the link. Ages in port seconds, round trips in wall seconds.

    device_heartbeat_age_s: since the last valid line from the device (its heartbeat or
    any other). rx_errors: bad lines by kind (hardware_io.codec.Decoder). seq_gaps:
    device lines missing by their sequence numbers. late_acks: answers to no waiting
    command (doubled or after the timeout). events: the last 200 (port time, text).
    """

    connected: bool
    lost: str | None
    protocol: str
    device_heartbeat_age_s: float | None
    device_latch: str | None
    rtt_last_s: float | None
    rtt_median_s: float | None
    rtt_p99_s: float | None
    sent: int
    acked: int
    retries: int
    failures: int
    naks: int
    late_acks: int
    rx_frames: int
    rx_errors: dict[str, int]
    seq_gaps: int
    telemetry: int
    telemetry_dropped: int
    reconnects: int
    events: tuple[tuple[float, str], ...] = field(default=())


PAPER_CAPABILITIES = P.Capabilities(
    name="paper-esp32", pressure_sensor=False, environment=False,
    max_pwm_duration_s=P.MAX_PWM_DURATION_S, heartbeat_period_s=None)


class SerialLink:
    """The robot behind a serial line, as a RobotPort.

    url : anything ``serial.serial_for_url`` opens. protocol : "robust" or "paper".
    speed : time scale of ``now()`` (shared with a virtual device). ack_timeout_s : wall
    seconds to wait for each try's acknowledgement; retries : tries after the first.
    auto_heartbeat : the keeper thread sends the host heartbeat (while the host is
    active); False leaves the Heartbeat command as the only one. Raises LinkError when
    the port cannot be opened or the handshake fails.
    """

    def __init__(self, url: str, *, protocol: str = "robust", baudrate: int = 921600,
                 speed: float = 1.0, ack_timeout_s: float = 0.1, retries: int = 3,
                 connect_timeout_s: float = 2.0, auto_heartbeat: bool = True,
                 host_idle_periods: float = 2.0, device_timeout_periods: float = 3.0,
                 min_device_timeout_s: float = 0.5, queue_size: int = 10_000,
                 host: str = "vineplan", paper_full_scale: int = PP.PAPER_FULL_SCALE,
                 paper_silence_s: float = 1.0,
                 serial_kwargs: dict | None = None,
                 clock: Callable[[], float] | None = None):
        if not speed > 0:
            raise InvalidInputError("speed", speed, "a time scale > 0")
        self.url = url
        self.protocol = check_protocol(protocol)
        self.baudrate = baudrate
        self.speed = float(getattr(clock, "speed", speed))
        self._clock = clock
        self.ack_timeout_s = ack_timeout_s
        self.retries = retries
        self.connect_timeout_s = connect_timeout_s
        self.auto_heartbeat = auto_heartbeat
        self.host_idle_periods = host_idle_periods
        self.device_timeout_periods = device_timeout_periods
        self.min_device_timeout_s = min_device_timeout_s
        self.host = host
        self.full_scale = paper_full_scale
        self.paper_silence_s = paper_silence_s
        self._serial_kwargs = dict(serial_kwargs or {})
        self._t0 = time.monotonic()
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._queue: deque[P.Telemetry] = deque(maxlen=queue_size)
        self._events: deque[tuple[float, str]] = deque(maxlen=200)
        self._stats: Counter[str] = Counter()
        self._rtts: deque[float] = deque(maxlen=1000)
        self._caps = PAPER_CAPABILITIES if protocol == "paper" else None
        self._closed = False
        self._lost: str | None = None
        self._generation = 0
        self._reader: serial.threaded.ReaderThread | None = None
        self._keeper: threading.Thread | None = None
        self._stop_keeper = threading.Event()
        self._refresh: dict[int, tuple[float, float, float]] = {}  # motor -> duty, end, next
        self._motion = threading.Lock()   # motor commands and their refreshes, one at a time
        self._paper_until = [0.0, 0.0, 0.0]
        self._paper_duty = [0.0, 0.0, 0.0]
        self._host_latch = False
        self._listening_since: float | None = None
        self._last_touch = 0.0
        self._open()

    # ------------------------------------------------------------------ connection

    def _open(self) -> None:
        try:
            ser = serial.serial_for_url(self.url, baudrate=self.baudrate, timeout=None,
                                        **self._serial_kwargs)
            ser.reset_input_buffer()
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"cannot open serial port {self.url!r}: {exc}") from None
        with self._lock:
            self._generation += 1
            gen = self._generation
            self._decoder = (C.Decoder() if self.protocol == "robust"
                             else PP.PaperDecoder("report", self.full_scale))
            self._pending: dict[int, list] = {}
            self._seq = itertools.count(1)
            self._rx_seq: int | None = None
            self._partial: dict[str, object] = {}
            self._offset: float | None = None
            self._last_t = 0.0
            self._last_quality: float | None = None
            self._device_seen = self.now()
            self._device_latch: str | None = None
            self._lost = None
            self._refresh.clear()
        self._reader = reader_thread(ser, lambda data: self._on_data(data, gen),
                                     lambda exc: self._on_connection_lost(exc, gen))
        self._event(f"opened {self.url} ({self.protocol})")
        if self.protocol == "robust":
            self._handshake()
            self._stop_keeper = threading.Event()
            self._keeper = threading.Thread(target=self._keep, args=(self._stop_keeper, gen),
                                            name="vineplan-link-keeper", daemon=True)
            self._touch()
            self._keeper.start()

    def _handshake(self) -> None:
        deadline = time.monotonic() + self.connect_timeout_s
        tries = 0
        while time.monotonic() < deadline:
            tries += 1
            try:
                reply = self._request(C.Hello(C.PROTOCOL_VERSION, self.host), tries=1)
            except LinkTimeoutError:
                continue
            if isinstance(reply, C.Caps):
                self._caps = reply.capabilities
                self._event(f"handshake: {reply.board} v{reply.version}, {reply.capabilities}")
                return
            if isinstance(reply, C.Nak):
                self._teardown()
                raise LinkError(f"{self.url!r} refused the handshake ({reply.code}): "
                                f"{reply.reason}; this host speaks protocol "
                                f"{C.PROTOCOL_VERSION}")
        self._teardown()
        raise LinkError(f"no handshake from {self.url!r} within {self.connect_timeout_s:g} s "
                        f"({tries} HELLO sent): is it a vineplan device in robust mode?")

    def _teardown(self) -> None:
        self._stop_keeper.set()
        if self._keeper is not None and self._keeper is not threading.current_thread():
            self._keeper.join(2.0)
        reader, self._reader = self._reader, None
        if reader is not None:
            try:
                reader.close()
            except (serial.SerialException, OSError):
                pass

    def reconnect(self, attempts: int = 5, backoff_s: float = 0.05, factor: float = 2.0,
                  max_backoff_s: float = 1.0) -> None:
        """Close and reopen the port (and handshake), with exponential back-off between
        attempts (wall seconds). Raises LinkError naming the last failure."""
        if self._closed:
            raise LinkError("link closed")
        self._teardown()
        wait = backoff_s
        last: LinkError | None = None
        for i in range(attempts):
            try:
                self._open()
            except LinkError as exc:
                last = exc
                self._event(f"reconnect attempt {i + 1} failed: {exc}")
                threading.Event().wait(wait)
                wait = min(wait * factor, max_backoff_s)
                continue
            self._stats["reconnects"] += 1
            return
        with self._cond:
            self._lost = f"reconnect failed: {last}"      # still lost: poll and send say so
            self._cond.notify_all()
        raise LinkError(f"reconnect to {self.url!r} failed after {attempts} attempts: {last}")

    def _mark_lost(self, reason: str) -> None:
        with self._cond:
            if self._lost is not None:
                return
            self._lost = reason
            self._stats["losses"] += 1
            for slot in self._pending.values():
                slot[1].set()
            self._cond.notify_all()
        self._event(f"link lost: {reason}")
        log.error("link %s lost: %s", self.url, reason)

    def _on_connection_lost(self, exc: BaseException | None, generation: int) -> None:
        if generation == self._generation and not self._closed and exc is not None:
            self._mark_lost(f"serial error: {exc}")

    def _event(self, text: str) -> None:
        self._events.append((self.now(), text))
        log.info("link %s: %s", self.url, text)

    # ------------------------------------------------------------------ wire input

    def _on_data(self, data: bytes, generation: int) -> None:
        if generation != self._generation:
            return
        for msg in self._decoder.feed(data):
            if self.protocol == "robust":
                self._on_frame(msg)
            else:
                self._on_paper(msg)

    def _on_frame(self, frame: C.Frame) -> None:
        now = self.now()
        with self._cond:
            self._stats["rx_frames"] += 1
            if self._rx_seq is not None:
                gap = (frame.seq - self._rx_seq - 1) % C.SEQ_MODULO
                if gap and gap < C.SEQ_MODULO // 2:
                    self._stats["seq_gaps"] += gap
            self._rx_seq = frame.seq
            self._device_seen = now
            body = frame.body
            if isinstance(body, (C.Ack, C.Nak, C.Caps)):
                slot = self._pending.get(body.ack)
                if slot is None or slot[1].is_set():
                    self._stats["late_acks"] += 1
                else:
                    slot[0] = body
                    slot[1].set()
            elif isinstance(body, C.DeviceHeartbeat):
                self._device_latch = body.latch
            elif isinstance(body, (C.ImuReport, C.EnvReport, C.LinkReport)):
                self._partial[type(body).__name__] = body
            elif isinstance(body, C.StateReport):
                self._deliver(self._assemble(body, now))
            else:
                self._stats["wrong_direction"] += 1

    def _device_time(self, t_ms: int, now: float) -> float:
        dt = t_ms / 1000.0
        self._offset = now - dt if self._offset is None else min(self._offset, now - dt)
        t = min(max(self._last_t, dt + self._offset), now)
        self._last_t = t
        return t

    def _assemble(self, st: C.StateReport, now: float) -> P.Telemetry:
        parts, self._partial = self._partial, {}

        def part(name: str):
            p = parts.get(name)
            return p if p is not None and p.t_ms == st.t_ms else None

        imu, env, lnk = part("ImuReport"), part("EnvReport"), part("LinkReport")
        if lnk is not None:
            self._last_quality = lnk.quality
        return P.Telemetry(
            t=self._device_time(st.t_ms, now), imu=imu.imu if imu else None,
            encoder_count=st.encoder_count, released_length_m=st.released_length_m,
            pressure_pa=st.pressure_pa, brace=st.brace, brace_grip=st.brace_grip,
            motors=st.motors, environment=env.environment if env else None,
            link_quality=self._last_quality, faults=st.faults)

    def _on_paper(self, rep: PP.PaperReport) -> None:
        now = self.now()
        with self._cond:
            self._stats["rx_frames"] += 1
            self._device_seen = now
            t = self._device_time(rep.t_ms, now)
            motors = tuple(P.MotorState(running=t < self._paper_until[m],
                                        duty=self._paper_duty[m] if t < self._paper_until[m]
                                        else 0.0) for m in range(3))
            faults = frozenset({P.Fault.ESTOP}) if self._host_latch else frozenset()
            self._deliver(P.Telemetry(t=t, imu=rep.imu, encoder_count=rep.encoder_count,
                                      motors=motors, faults=faults))  # type: ignore[arg-type]

    def _deliver(self, tm: P.Telemetry) -> None:
        if len(self._queue) == self._queue.maxlen:
            self._stats["telemetry_dropped"] += 1
        self._queue.append(tm)
        self._stats["telemetry"] += 1
        self._cond.notify_all()

    # ------------------------------------------------------------------ wire output

    def _write(self, data: bytes) -> None:
        reader = self._reader
        if reader is None:
            raise LinkLostError(self._lost or "not connected")
        try:
            reader.write(data)
        except (serial.SerialException, OSError) as exc:
            self._mark_lost(f"serial error: {exc}")
            raise LinkLostError(self._lost or str(exc)) from None

    def _request(self, body: C.Body, tries: int | None = None) -> C.Body:
        """Send ``body`` and wait for its ACK/NAK/CAPS, retrying with the same seq."""
        tries = 1 + self.retries if tries is None else tries
        with self._lock:
            seq = next(self._seq) % C.SEQ_MODULO
            slot: list = [None, threading.Event()]
            self._pending[seq] = slot
        line = C.encode(C.Frame(seq, body))
        try:
            for attempt in range(tries):
                sent_at = time.perf_counter()
                self._write(line)
                self._stats["sent"] += 1
                if attempt:
                    self._stats["retries"] += 1
                if slot[1].wait(self.ack_timeout_s):
                    if self._lost is not None:
                        raise LinkLostError(self._lost)
                    if attempt == 0:                   # Karn: time only untried sends
                        self._rtts.append(time.perf_counter() - sent_at)
                    self._stats["acked"] += 1
                    return slot[0]
            self._stats["failures"] += 1
            raise LinkTimeoutError(body, tries)
        finally:
            with self._lock:
                self._pending.pop(seq, None)

    def _command(self, cmd: P.Command) -> bool:
        """Send and wait; True if taken, False if refused for a latch (module doc)."""
        reply = self._request(cmd)
        if isinstance(reply, C.Nak):
            self._stats["naks"] += 1
            if reply.code == "LATCHED":
                self._event(f"{cmd!r} refused: {reply.reason}")
                with self._lock:
                    self._refresh.clear()
                return False
            raise CommandRefusedError(cmd, reply.code, reply.reason)
        return True

    # ------------------------------------------------------------------ the port

    @property
    def capabilities(self) -> P.Capabilities:
        if self._caps is None:
            raise LinkError("no handshake yet")
        return self._caps

    def now(self) -> float:
        if self._clock is not None:
            return self._clock()
        return (time.monotonic() - self._t0) * self.speed

    def _check_open(self) -> None:
        if self._closed:
            raise LinkError(f"link to {self.url!r} is closed")
        if self._lost is not None:
            raise LinkLostError(self._lost)

    def _touch(self) -> None:
        self._last_touch = self.now()

    def send(self, command: P.Command) -> None:
        """Send ``command``; robust mode returns once the device acknowledged it."""
        P.check_command(command)
        self._check_open()
        self._touch()
        if self.protocol == "paper":
            return self._send_paper(command)
        if isinstance(command, P.Heartbeat):
            self._write(C.encode(C.Frame(next(self._seq) % C.SEQ_MODULO, command)))
            return
        cap = self.capabilities.max_pwm_duration_s
        if isinstance(command, P.MotorPWM):
            with self._motion:            # no refresh of the old motion slips in between
                with self._lock:
                    self._refresh.pop(command.motor, None)
                first = P.MotorPWM(command.motor, command.duty, min(command.duration_s, cap))
                if self._command(first) and command.duration_s > cap:
                    now = self.now()
                    with self._lock:
                        self._refresh[command.motor] = (
                            command.duty, now + command.duration_s, now + 0.5 * cap)
            return
        if isinstance(command, (P.StopMotors, P.EStop, P.Rearm)):
            with self._motion:
                with self._lock:
                    self._refresh.clear()
                self._command(command)
            return
        self._command(command)

    def _send_paper(self, cmd: P.Command) -> None:
        if isinstance(cmd, (P.Heartbeat,)):
            return                                   # nothing on the paper's wire
        if isinstance(cmd, P.Rearm):
            self._host_latch = False
            return
        if isinstance(cmd, (P.StopMotors, P.EStop)):
            self._host_latch = self._host_latch or isinstance(cmd, P.EStop)
            self._paper_until = [0.0, 0.0, 0.0]
            lines = b"".join(PP.encode_command(c) for c in PP.command_from_pwm(P.StopMotors()))
            self._write(lines * 3)                   # no ack: say it three times
            return
        if isinstance(cmd, P.MotorPWM):
            if self._host_latch:
                self._event(f"{cmd!r} refused: estop latched (host side)")
                return
            line = PP.encode_command(PP.command_from_pwm(cmd, self.full_scale)[0])
            self._write(line)
            self._paper_until[cmd.motor] = self.now() + cmd.duration_s
            self._paper_duty[cmd.motor] = cmd.duty
            return
        raise CommandRefusedError(cmd, "UNSUPPORTED", "the paper's protocol only has "
                                  "motor,pwm,duration")

    def poll(self, timeout_s: float) -> P.Telemetry | None:
        """The next report, or None if none came within ``timeout_s`` port seconds.
        Raises LinkLostError at once while the link is lost. Reports are queued (in
        order, none dropped while the queue has room) from the first ``poll`` on; the
        ones taken before it are discarded, so every report is on the port clock at or
        after the host began listening."""
        if self._closed:
            raise LinkError(f"link to {self.url!r} is closed")
        self._touch()
        deadline = time.monotonic() + max(0.0, timeout_s) / self.speed
        with self._cond:
            if self._listening_since is None:
                self._listening_since = self.now()
            while True:
                if self._lost is None and self.protocol == "paper":
                    self._paper_watchdog()
                if self._lost is not None:
                    raise LinkLostError(self._lost)
                while self._queue and self._queue[0].t < self._listening_since:
                    self._queue.popleft()            # taken before anyone listened
                    self._stats["telemetry_unheard"] += 1
                if self._queue:
                    return self._queue.popleft()
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)

    def _paper_watchdog(self) -> None:
        """Paper mode has no heartbeat: a device silent for ``paper_silence_s`` port
        seconds (and the wall-time floor) is a lost link."""
        silent = self.now() - self._device_seen
        if silent > max(self.paper_silence_s, self.min_device_timeout_s * self.speed):
            self._mark_lost(f"no report from the device for {silent:.3f} s")

    def drain(self) -> list[P.Telemetry]:
        """All queued reports (also after a loss, when poll raises)."""
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
            return out

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._teardown()
        with self._cond:
            self._cond.notify_all()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ keeper

    def _keep(self, stop: threading.Event, generation: int) -> None:
        """Host heartbeat, refresh of long motions, device-heartbeat watchdog."""
        period = self.capabilities.heartbeat_period_s or 0.1
        cap = self.capabilities.max_pwm_duration_s
        next_hb = self.now()
        while not stop.wait(min(period, cap * 0.25) / self.speed / 2):
            if self._closed or generation != self._generation or self._lost is not None:
                return
            now = self.now()
            silent = now - self._device_seen
            if silent > max(self.device_timeout_periods * period,
                            self.min_device_timeout_s * self.speed):
                self._mark_lost(f"no device heartbeat for {silent:.3f} s")
                return
            if now - self._last_touch > self.host_idle_periods * period:
                continue                             # host idle: let the dead man trip
            try:
                if self.auto_heartbeat and now >= next_hb:
                    self._write(C.encode(C.Frame(next(self._seq) % C.SEQ_MODULO,
                                                 P.Heartbeat())))
                    next_hb = now + period
                with self._motion:
                    with self._lock:
                        due = [(m, d, end) for m, (d, end, nxt) in self._refresh.items()
                               if now >= nxt]
                        for m, duty, end in due:
                            if end - now <= 1e-3:
                                self._refresh.pop(m, None)
                            else:
                                self._refresh[m] = (duty, end, now + 0.5 * cap)
                    for m, duty, end in due:
                        if end - now > 1e-3:
                            self._command(P.MotorPWM(m, duty, min(end - now, cap)))
            except LinkError as exc:                 # reported by the next send/poll
                self._event(f"keeper: {exc}")

    # ------------------------------------------------------------------ health

    def health(self) -> LinkHealth:
        with self._lock:
            rtts = sorted(self._rtts)
            s = self._stats
            errors = dict(self._decoder.errors)
            return LinkHealth(
                connected=self._reader is not None and self._lost is None
                and not self._closed,
                lost=self._lost, protocol=self.protocol,
                device_heartbeat_age_s=self.now() - self._device_seen,
                device_latch=self._device_latch,
                rtt_last_s=self._rtts[-1] if self._rtts else None,
                rtt_median_s=statistics.median(rtts) if rtts else None,
                rtt_p99_s=rtts[min(len(rtts) - 1, int(0.99 * len(rtts)))] if rtts else None,
                sent=s["sent"], acked=s["acked"], retries=s["retries"],
                failures=s["failures"], naks=s["naks"], late_acks=s["late_acks"],
                rx_frames=s["rx_frames"], rx_errors=errors, seq_gaps=s["seq_gaps"],
                telemetry=s["telemetry"], telemetry_dropped=s["telemetry_dropped"],
                reconnects=s["reconnects"], events=tuple(self._events))
