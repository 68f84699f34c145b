"""The robust line protocol: pure codec, bytes in and messages out, no I/O, no threads.

One message is one ASCII line a person can read in a serial monitor::

    $<seq>,<TYPE>[,<field>...]*<CRC>\\n

``seq`` is the sender's sequence number, decimal 0..65535, wrapping. ``CRC`` is four
upper-case hex digits of CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected,
no final xor; check value 0x29B1 for ``b"123456789"``) over the bytes between ``$``
and ``*``. The whole specification, with examples and test vectors, is
docs/protocol.md (a test checks every vector there).

Port commands (vineplan.port) travel as themselves: ``Frame(seq, MotorPWM(...))``.
The wire-only messages (handshake, acknowledgements, the device's heartbeat and its
telemetry parts) are the dataclasses below. Values are written at a fixed wire
resolution (``RESOLUTION``); a decoded value is the written one.

>>> encode(Frame(7, P.MotorPWM(1, 0.5, 0.25)))
b'$7,MOT,1,0.5,0.25*B420\\n'
>>> Decoder().feed(b'$7,MOT,1,0.5,0.25*B420\\n')
[Frame(seq=7, body=MotorPWM(motor=1, duty=0.5, duration_s=0.25))]
"""

from __future__ import annotations

import binascii
import logging
import re
from collections import Counter, deque
from dataclasses import dataclass

from vineplan import port as P
from vineplan.errors import InvalidInputError, ProtocolError

log = logging.getLogger(__name__)

PROTOCOL_VERSION = 1
#: Longest line (start marker to newline included), bytes. Longer input is discarded up
#: to the next newline and counted as "oversized".
MAX_LINE = 256
SEQ_MODULO = 65536

#: Decimal places written for each kind of value (the wire resolution).
RESOLUTION = {
    "duty": 4, "duration_s": 3, "pa": 1, "rate_m_s": 5, "quat": 5, "rad_s": 4,
    "m_s2": 3, "uT": 2, "length_m": 4, "temperature_c": 1, "humidity": 3, "quality": 2,
    "current_a": 3, "seconds": 3,
}

_TOKEN = re.compile(r"^[A-Za-z0-9_.:|+-]*$")
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,32}$")


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (poly 0x1021, init 0xFFFF); 0x29B1 for b"123456789"."""
    return binascii.crc_hqx(data, 0xFFFF)


# ----------------------------------------------------------------- wire-only messages


@dataclass(frozen=True)
class Hello:
    """Host -> device on connect: the host's protocol version and a name for logs."""

    version: int = PROTOCOL_VERSION
    host: str = "vineplan"


@dataclass(frozen=True)
class Caps:
    """Device -> host, the answer to Hello (it acknowledges the Hello's ``ack`` seq).

    ``board`` names the firmware build; ``capabilities`` says which sensors exist,
    the cap on one MotorPWM's duration and the heartbeat period the device expects.
    """

    ack: int
    version: int
    board: str
    capabilities: P.Capabilities


@dataclass(frozen=True)
class Ack:
    """Device -> host: the command with sequence number ``ack`` was taken (once)."""

    ack: int


#: Negative-acknowledgement codes: what was wrong with a command.
NAK_CODES = ("RANGE", "LATCHED", "UNSUPPORTED", "VERSION", "BUSY")


@dataclass(frozen=True)
class Nak:
    """Device -> host: command ``ack`` refused, not executed. ``code`` in NAK_CODES;
    ``reason`` is free text, written with spaces as ``_`` and other punctuation dropped."""

    ack: int
    code: str
    reason: str = ""


@dataclass(frozen=True)
class DeviceHeartbeat:
    """Device -> host, once a heartbeat period: the device is alive; ``latch`` is
    "ok", "estop" or "hb_lost" (why motors are refused until Rearm)."""

    t_ms: int
    latch: str = "ok"


@dataclass(frozen=True)
class ImuReport:
    """Device -> host: one BNO055 sample at device time ``t_ms`` (ms since boot)."""

    t_ms: int
    imu: P.ImuSample


@dataclass(frozen=True)
class EnvReport:
    """Device -> host: a new DHT22 reading."""

    t_ms: int
    environment: P.Environment


@dataclass(frozen=True)
class LinkReport:
    """Device -> host: quality 0..1 of the wireless link between base and tip boards."""

    t_ms: int
    quality: float


@dataclass(frozen=True)
class StateReport:
    """Device -> host: the state part of a report; it closes the report (the IMU, ENV
    and LNK lines with the same ``t_ms`` before it belong to it)."""

    t_ms: int
    encoder_count: int = 0
    released_length_m: float = 0.0
    pressure_pa: float = 0.0
    brace: P.BraceState = P.BraceState.RETRACTED
    brace_grip: bool | None = None
    motors: tuple[P.MotorState, P.MotorState, P.MotorState] = (
        P.MotorState(False), P.MotorState(False), P.MotorState(False),
    )
    faults: frozenset[P.Fault] = frozenset()


Body = (P.Command | Hello | Caps | Ack | Nak | DeviceHeartbeat | ImuReport | EnvReport
        | LinkReport | StateReport)


@dataclass(frozen=True)
class Frame:
    """One line on the wire: the sender's sequence number and the message."""

    seq: int
    body: Body


# ------------------------------------------------------------------- number formats


def fmt(value: float, places: int) -> str:
    """``value`` at ``places`` decimals, trailing zeros dropped: fmt(0.5, 4) == "0.5"."""
    s = f"{value:.{places}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


_DECIMAL = re.compile(r"-?[0-9]+(\.[0-9]+)?").fullmatch
_INTEGER = re.compile(r"-?[0-9]{1,10}").fullmatch
_HEX4 = re.compile(rb"[0-9A-F]{4}").fullmatch


def _num(text: str, what: str) -> float:
    if not _DECIMAL(text):               # also refuses nan, inf and exponents
        raise ProtocolError(f"field: {what}={text!r} is not a plain decimal number")
    return float(text)


def _int(text: str, what: str, lo: int, hi: int) -> int:
    if not _INTEGER(text):
        raise ProtocolError(f"field: {what}={text!r} is not an integer")
    v = int(text)
    if not lo <= v <= hi:
        raise ProtocolError(f"range: {what}={v} outside {lo}..{hi}")
    return v


def _micro(value: float, text: str) -> float:
    """µT on the wire to T, correctly rounded (``float("40.12e-6")``, not 40.12 / 1e6)."""
    return float(text + "e-6")


def _in(v: float, what: str, lo: float, hi: float) -> float:
    if not lo <= v <= hi:
        raise ProtocolError(f"range: {what}={v:g} outside {lo:g}..{hi:g}")
    return v


def _flag(text: str, what: str) -> bool:
    if text not in ("0", "1"):
        raise ProtocolError(f"field: {what}={text!r}: expected 0 or 1")
    return text == "1"


def _opt(text: str, parse):
    return None if text == "-" else parse(text)


_T_MS_MAX = 2**32 - 1   # the ESP32's millis() is a uint32


# ------------------------------------------------------------------------ encoders


def _motor_field(m: P.MotorState) -> str:
    cur = "-" if m.current_a is None else fmt(m.current_a, RESOLUTION["current_a"])
    return f"{int(m.running)}:{fmt(m.duty, RESOLUTION['duty'])}:{int(m.stalled)}:{cur}"


def _faults_field(faults: frozenset[P.Fault]) -> str:
    return "|".join(sorted(f.value for f in faults)) or "-"


def _caps_fields(c: Caps) -> list[str]:
    k = c.capabilities
    flags = "".join(str(int(b)) for b in (
        k.spool_encoders, k.motor_current, k.brace_sensing, k.base_encoder, k.imu,
        k.environment, k.pressure_sensor))
    hb = "-" if k.heartbeat_period_s is None else fmt(k.heartbeat_period_s, 3)
    return [str(c.ack), str(c.version), c.board, k.name, flags,
            fmt(k.max_pwm_duration_s, 3), hb]


def _fields(body: Body) -> tuple[str, list[str]]:
    r = RESOLUTION
    if isinstance(body, P.MotorPWM):
        return "MOT", [str(body.motor), fmt(body.duty, r["duty"]),
                       fmt(body.duration_s, r["duration_s"])]
    if isinstance(body, P.StopMotors):
        return "STOP", []
    if isinstance(body, P.EStop):
        return "ESTOP", []
    if isinstance(body, P.Rearm):
        return "REARM", []
    if isinstance(body, P.Heartbeat):
        return "HB", []
    if isinstance(body, P.SetPressure):
        return "PRES", [fmt(body.pa, r["pa"])]
    if isinstance(body, P.Feed):
        return "FEED", [fmt(body.rate_m_s, r["rate_m_s"])]
    if isinstance(body, P.Brace):
        return "BRACE", [str(int(body.extend))]
    if isinstance(body, Hello):
        return "HELLO", [str(body.version), body.host]
    if isinstance(body, Caps):
        return "CAPS", _caps_fields(body)
    if isinstance(body, Ack):
        return "ACK", [str(body.ack)]
    if isinstance(body, Nak):
        reason = re.sub(r"[^A-Za-z0-9.:|+ -]", "", body.reason)[:80].replace(" ", "_")
        return "NAK", [str(body.ack), body.code, reason]
    if isinstance(body, DeviceHeartbeat):
        return "DHB", [str(body.t_ms), body.latch]
    if isinstance(body, ImuReport):
        s = body.imu
        return "IMU", ([str(body.t_ms)] + [fmt(v, r["quat"]) for v in s.orientation]
                       + [fmt(v, r["rad_s"]) for v in s.angular_rate]
                       + [fmt(v, r["m_s2"]) for v in s.linear_acceleration]
                       + [fmt(v * 1e6, r["uT"]) for v in s.magnetic_field]
                       + ["".join(str(c) for c in s.calibration)])
    if isinstance(body, EnvReport):
        e = body.environment
        return "ENV", [str(body.t_ms), fmt(e.temperature_c, r["temperature_c"]),
                       fmt(e.relative_humidity, r["humidity"])]
    if isinstance(body, LinkReport):
        return "LNK", [str(body.t_ms), fmt(body.quality, r["quality"])]
    if isinstance(body, StateReport):
        grip = "-" if body.brace_grip is None else str(int(body.brace_grip))
        return "STA", ([str(body.t_ms), str(body.encoder_count),
                        fmt(body.released_length_m, r["length_m"]),
                        fmt(body.pressure_pa, r["pa"]), body.brace.value, grip]
                       + [_motor_field(m) for m in body.motors]
                       + [_faults_field(body.faults)])
    raise InvalidInputError("body", body, "a port command or a hardware_io.codec message")


def encode(frame: Frame) -> bytes:
    """The line for ``frame``, newline included. Raises InvalidInputError for a body the
    protocol has no type for or a field that cannot be written (a comma in a name)."""
    if not isinstance(frame, Frame) or not 0 <= frame.seq < SEQ_MODULO:
        raise InvalidInputError("frame", frame, "a Frame with seq in 0..65535")
    kind, fields = _fields(frame.body)
    for f in fields:
        if not _TOKEN.match(f):
            raise InvalidInputError("field", f, "letters, digits and _.:|+- only")
    payload = ",".join([str(frame.seq), kind, *fields]).encode("ascii")
    line = b"$" + payload + b"*%04X\n" % crc16(payload)
    if len(line) > MAX_LINE:
        raise InvalidInputError("frame", frame, f"a line of at most {MAX_LINE} bytes")
    return line


# ------------------------------------------------------------------------ decoders


def _n(fields: list[str], n: int, kind: str) -> None:
    if len(fields) != n:
        raise ProtocolError(f"field: {kind} takes {n} fields, got {len(fields)}")


def _port(make, kind: str):
    """Build a port command; its own validation becomes a range error of the wire."""
    try:
        return make()
    except InvalidInputError as exc:
        raise ProtocolError(f"range: {kind}: {exc}") from None


def _motor_state(text: str) -> P.MotorState:
    parts = text.split(":")
    if len(parts) != 4:
        raise ProtocolError(f"field: motor state {text!r}: expected running:duty:stalled:current")
    duty = _in(_num(parts[1], "duty"), "duty", -1.0, 1.0)
    cur = _opt(parts[3], lambda s: _in(_num(s, "current_a"), "current_a", -100.0, 100.0))
    return P.MotorState(_flag(parts[0], "running"), duty, _flag(parts[2], "stalled"), cur)


def _faults(text: str) -> frozenset[P.Fault]:
    if text == "-":
        return frozenset()
    try:
        return frozenset(P.Fault(name) for name in text.split("|"))
    except ValueError:
        raise ProtocolError(f"field: faults {text!r}: unknown fault name") from None


def _caps(f: list[str]) -> Caps:
    _n(f, 7, "CAPS")
    if not _NAME.match(f[2]) or not _NAME.match(f[3]):
        raise ProtocolError(f"field: CAPS board/name {f[2]!r}/{f[3]!r}")
    if not re.fullmatch(r"[01]{7}", f[4]):
        raise ProtocolError(f"field: CAPS flags {f[4]!r}: expected 7 digits 0/1")
    b = [c == "1" for c in f[4]]
    caps = P.Capabilities(
        name=f[3], spool_encoders=b[0], motor_current=b[1], brace_sensing=b[2],
        base_encoder=b[3], imu=b[4], environment=b[5], pressure_sensor=b[6],
        max_pwm_duration_s=_in(_num(f[5], "max_pwm_s"), "max_pwm_s", 0.001,
                               P.MAX_PWM_DURATION_S),
        heartbeat_period_s=_opt(f[6], lambda s: _in(_num(s, "hb_s"), "hb_s", 0.001, 60.0)),
    )
    return Caps(_int(f[0], "ack", 0, SEQ_MODULO - 1), _int(f[1], "version", 0, 9999), f[2],
                caps)


def _imu(f: list[str]) -> ImuReport:
    _n(f, 15, "IMU")
    q = tuple(_in(_num(v, "quat"), "quat", -1.0, 1.0) for v in f[1:5])
    w = tuple(_in(_num(v, "rad_s"), "rad_s", -100.0, 100.0) for v in f[5:8])
    a = tuple(_in(_num(v, "m_s2"), "m_s2", -1000.0, 1000.0) for v in f[8:11])
    m = tuple(_micro(_in(_num(v, "uT"), "uT", -5000.0, 5000.0), v) for v in f[11:14])
    if not re.fullmatch(r"[0-3]{4}", f[14]):
        raise ProtocolError(f"field: IMU calibration {f[14]!r}: expected 4 digits 0..3")
    cal = tuple(int(c) for c in f[14])
    return ImuReport(_int(f[0], "t_ms", 0, _T_MS_MAX), P.ImuSample(q, w, a, m, cal))


def _state(f: list[str]) -> StateReport:
    _n(f, 10, "STA")
    try:
        brace = P.BraceState(f[4])
    except ValueError:
        raise ProtocolError(f"field: STA brace {f[4]!r}: unknown brace state") from None
    return StateReport(
        t_ms=_int(f[0], "t_ms", 0, _T_MS_MAX),
        encoder_count=_int(f[1], "encoder", -(2**31), 2**31 - 1),
        released_length_m=_in(_num(f[2], "released_m"), "released_m", -1e4, 1e4),
        pressure_pa=_in(_num(f[3], "pressure_pa"), "pressure_pa", -1e6, 1e6),
        brace=brace, brace_grip=_opt(f[5], lambda s: _flag(s, "grip")),
        motors=tuple(_motor_state(x) for x in f[6:9]),  # type: ignore[arg-type]
        faults=_faults(f[9]),
    )


def _body(kind: str, f: list[str]) -> Body:
    if kind == "MOT":
        _n(f, 3, kind)
        motor = _int(f[0], "motor", 0, 2)
        duty, dur = _num(f[1], "duty"), _num(f[2], "duration_s")
        return _port(lambda: P.MotorPWM(motor, duty, dur), kind)
    simple = {"STOP": P.StopMotors, "ESTOP": P.EStop, "REARM": P.Rearm, "HB": P.Heartbeat}
    if kind in simple:
        _n(f, 0, kind)
        return simple[kind]()
    if kind == "PRES":
        _n(f, 1, kind)
        pa = _num(f[0], "pa")
        return _port(lambda: P.SetPressure(pa), kind)
    if kind == "FEED":
        _n(f, 1, kind)
        return P.Feed(_in(_num(f[0], "rate_m_s"), "rate_m_s", -10.0, 10.0))
    if kind == "BRACE":
        _n(f, 1, kind)
        return P.Brace(_flag(f[0], "extend"))
    if kind == "HELLO":
        _n(f, 2, kind)
        if not _NAME.match(f[1]):
            raise ProtocolError(f"field: HELLO host {f[1]!r}")
        return Hello(_int(f[0], "version", 0, 9999), f[1])
    if kind == "CAPS":
        return _caps(f)
    if kind == "ACK":
        _n(f, 1, kind)
        return Ack(_int(f[0], "ack", 0, SEQ_MODULO - 1))
    if kind == "NAK":
        _n(f, 3, kind)
        if f[1] not in NAK_CODES:
            raise ProtocolError(f"field: NAK code {f[1]!r}: expected one of {NAK_CODES}")
        return Nak(_int(f[0], "ack", 0, SEQ_MODULO - 1), f[1], f[2].replace("_", " "))
    if kind == "DHB":
        _n(f, 2, kind)
        if f[1] not in ("ok", "estop", "hb_lost"):
            raise ProtocolError(f"field: DHB latch {f[1]!r}")
        return DeviceHeartbeat(_int(f[0], "t_ms", 0, _T_MS_MAX), f[1])
    if kind == "IMU":
        return _imu(f)
    if kind == "ENV":
        _n(f, 3, kind)
        return EnvReport(_int(f[0], "t_ms", 0, _T_MS_MAX), P.Environment(
            _in(_num(f[1], "temperature_c"), "temperature_c", -60.0, 150.0),
            _in(_num(f[2], "humidity"), "humidity", 0.0, 1.0)))
    if kind == "LNK":
        _n(f, 2, kind)
        return LinkReport(_int(f[0], "t_ms", 0, _T_MS_MAX),
                          _in(_num(f[1], "quality"), "quality", 0.0, 1.0))
    if kind == "STA":
        return _state(f)
    raise ProtocolError(f"type: unknown message type {kind!r}")


def decode_line(line: bytes) -> Frame:
    """Decode one line (with or without its newline). Raises ProtocolError, whose message
    starts with the error kind ("noise:", "crc:", "syntax:", "type:", "field:",
    "range:"), for anything that is not a valid message."""
    line = line.rstrip(b"\r\n")
    if not line.startswith(b"$"):
        raise ProtocolError("noise: line does not start with '$'", line[:64])
    star = line.rfind(b"*")
    if star < 0 or len(line) - star != 5:
        raise ProtocolError("syntax: no '*XXXX' checksum at the end", line[:64])
    payload, crc_text = line[1:star], line[star + 1:]
    if not _HEX4(crc_text):
        raise ProtocolError("syntax: checksum is not 4 upper-case hex digits", line[:64])
    if crc16(payload) != int(crc_text, 16):
        raise ProtocolError("crc: checksum mismatch", line[:64])
    try:
        text = payload.decode("ascii")
    except UnicodeDecodeError:
        raise ProtocolError("syntax: non-ASCII bytes", line[:64]) from None
    parts = text.split(",")
    if len(parts) < 2:
        raise ProtocolError("syntax: expected seq,TYPE", line[:64])
    seq = _int(parts[0], "seq", 0, SEQ_MODULO - 1)
    try:
        return Frame(seq, _body(parts[1], parts[2:]))
    except ProtocolError as exc:
        raise ProtocolError(str(exc), line[:64]) from None


def error_kind(exc: ProtocolError) -> str:
    """The kind of a decode error: the word before the first colon of its message."""
    return str(exc).split(":", 1)[0]


class LineSplitter:
    """Bytes to lines with a bounded buffer: a line longer than ``max_line`` is dropped
    up to the next newline (counted in ``oversized``). Memory: at most ``max_line`` bytes."""

    def __init__(self, max_line: int = MAX_LINE):
        self.max_line = max_line
        self._buf = bytearray()
        self._discarding = False
        self.oversized = 0

    @property
    def buffered(self) -> int:
        """Bytes held of an unfinished line (never more than ``max_line``)."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[bytes]:
        lines: list[bytes] = []
        start = 0
        while True:
            nl = data.find(b"\n", start)
            if nl < 0:
                break
            if not self._discarding and len(self._buf) + nl - start + 1 <= self.max_line:
                self._buf += data[start:nl]
                lines.append(bytes(self._buf))
            elif not self._discarding:
                self.oversized += 1
            self._buf.clear()
            self._discarding = False
            start = nl + 1
        rest = len(data) - start
        if not self._discarding:
            if len(self._buf) + rest > self.max_line:
                self.oversized += 1
                self._buf.clear()
                self._discarding = True
            else:
                self._buf += data[start:]
        return lines


class Decoder:
    """Bytes from the wire to frames; bad lines are counted in ``errors`` (by kind),
    the last few kept in ``recent``, logged (rate-limited) and dropped: the decoder
    resynchronises on the next newline. Never raises for what comes off the wire.

    Kinds: noise, syntax, crc, type, field, range, oversized. Empty lines are ignored.
    """

    def __init__(self, max_line: int = MAX_LINE, recent: int = 16):
        self._lines = LineSplitter(max_line)
        self.errors: Counter[str] = Counter()
        self.recent: deque[ProtocolError] = deque(maxlen=recent)
        self.lines = 0

    def feed(self, data: bytes) -> list[Frame]:
        out: list[Frame] = []
        before = self._lines.oversized
        for line in self._lines.feed(data):
            if not line.strip(b"\r"):
                continue
            self.lines += 1
            try:
                out.append(decode_line(line))
            except ProtocolError as exc:
                self._count(error_kind(exc), exc)
        if self._lines.oversized > before:
            self._count("oversized", ProtocolError("oversized: line longer than "
                                                   f"{self._lines.max_line} bytes"),
                        self._lines.oversized - before)
        return out

    def _count(self, kind: str, exc: ProtocolError, n: int = 1) -> None:
        self.errors[kind] += n
        self.recent.append(exc)
        total = self.errors[kind]
        if total <= 10 or total % 1000 == 0:
            log.warning("wire: %s (%d so far)", exc, total)

    @property
    def buffered(self) -> int:
        return self._lines.buffered

    @property
    def error_count(self) -> int:
        return sum(self.errors.values())
