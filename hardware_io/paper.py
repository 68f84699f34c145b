"""The paper-compatible line protocol: pure codec, no I/O, no threads.

Host -> device, the paper's teleoperation line ``motor,pwm,duration`` (Sec. "electronic
architecture": "the command 1,100,10 informs motor 1 to actuate at 100 duty cycle for
10 seconds"). Decisions (docs/protocol.md): ``pwm`` is a signed integer percentage of
full duty, -100..100 by default (``full_scale`` sets 255 for an 8-bit firmware), negative
unwinds; ``duration`` is decimal seconds (``10``, ``0.5``), 0 stops the motor.

Device -> host, one unframed CSV report line (our decision; the paper's base station
relays the tip's IMU and reads the body-spool encoder)::

    t_ms,qw,qx,qy,qz,gx,gy,gz,ax,ay,az,mx_uT,my_uT,mz_uT,encoder_count

What this mode cannot guarantee, and what the host does (hardware_io.link): no
acknowledgement (the host cannot know a command arrived: it estimates motor states from
what it sent, and sends stops three times), no integrity check (a flipped digit runs a
wrong motor; the host can only range-check what it reads), no telemetry framing (a line
merged with debug output is dropped as noise), no heartbeat (the device cannot notice a
dead host: the host keeps every duration short) and no pressure, feed or brace command.

>>> encode_command(PaperCommand(1, 100, 10.0))
b'1,100,10\\n'
>>> PaperDecoder("command").feed(b"1,100,10\\r\\n")
[PaperCommand(motor=1, pwm=100, duration_s=10.0)]
"""

from __future__ import annotations

import logging
import re
from collections import Counter, deque
from dataclasses import dataclass

from hardware_io.codec import MAX_LINE, RESOLUTION, LineSplitter, fmt
from vineplan import port as P
from vineplan.errors import InvalidInputError, ProtocolError

log = logging.getLogger(__name__)

PAPER_FULL_SCALE = 100


@dataclass(frozen=True)
class PaperCommand:
    """One teleoperation line: ``motor`` 0..2, signed integer ``pwm``, ``duration_s``."""

    motor: int
    pwm: int
    duration_s: float


@dataclass(frozen=True)
class PaperReport:
    """One device report line: device time, the tip IMU sample, the base encoder."""

    t_ms: int
    imu: P.ImuSample
    encoder_count: int


def command_from_pwm(cmd: P.MotorPWM | P.StopMotors, full_scale: int = PAPER_FULL_SCALE
                     ) -> list[PaperCommand]:
    """The paper lines for a port command: a MotorPWM is one line (duty rounded to the
    integer scale), StopMotors three (duty 0 for 0 s on each motor)."""
    if isinstance(cmd, P.StopMotors):
        return [PaperCommand(m, 0, 0.0) for m in range(3)]
    if isinstance(cmd, P.MotorPWM):
        return [PaperCommand(cmd.motor, round(cmd.duty * full_scale), cmd.duration_s)]
    raise InvalidInputError("command", cmd, "MotorPWM or StopMotors (the paper's protocol "
                            "has no other command)")


def encode_command(cmd: PaperCommand) -> bytes:
    return f"{cmd.motor},{cmd.pwm},{fmt(cmd.duration_s, RESOLUTION['duration_s'])}\n".encode()


def encode_report(rep: PaperReport) -> bytes:
    r, s = RESOLUTION, rep.imu
    vals = ([str(rep.t_ms)] + [fmt(v, r["quat"]) for v in s.orientation]
            + [fmt(v, r["rad_s"]) for v in s.angular_rate]
            + [fmt(v, r["m_s2"]) for v in s.linear_acceleration]
            + [fmt(v * 1e6, r["uT"]) for v in s.magnetic_field] + [str(rep.encoder_count)])
    return (",".join(vals) + "\n").encode()


_NUM = re.compile(rb"-?[0-9]+(\.[0-9]+)?")
_INT = re.compile(rb"-?[0-9]{1,10}")


def decode_command_line(line: bytes, full_scale: int = PAPER_FULL_SCALE) -> PaperCommand:
    """Device side. Raises ProtocolError ("syntax:" / "range:") for a bad line."""
    parts = line.strip().split(b",")
    if len(parts) != 3 or not _INT.fullmatch(parts[0]) or not _INT.fullmatch(parts[1]) \
            or not _NUM.fullmatch(parts[2]):
        raise ProtocolError("syntax: expected motor,pwm,duration", line[:64])
    motor, pwm, dur = int(parts[0]), int(parts[1]), float(parts[2])
    if not 0 <= motor <= 2:
        raise ProtocolError(f"range: motor={motor} outside 0..2", line[:64])
    if abs(pwm) > full_scale:
        raise ProtocolError(f"range: pwm={pwm} outside -{full_scale}..{full_scale}", line[:64])
    if not 0.0 <= dur <= P.MAX_PWM_DURATION_S:
        raise ProtocolError(f"range: duration={dur:g} outside 0..{P.MAX_PWM_DURATION_S:g}",
                            line[:64])
    return PaperCommand(motor, pwm, dur)


def decode_report_line(line: bytes) -> PaperReport:
    """Host side. Raises ProtocolError ("noise:" for a line that is not 15 numbers,
    "range:" for a value no sensor gives)."""
    parts = line.strip().split(b",")
    if len(parts) != 15 or not all(_NUM.fullmatch(p) for p in parts):
        raise ProtocolError("noise: not a report line (15 numbers)", line[:64])
    if not _INT.fullmatch(parts[0]) or not _INT.fullmatch(parts[14]):
        raise ProtocolError("syntax: t_ms and encoder_count are integers", line[:64])
    v = [float(p) for p in parts]
    limits = [(0, 2**32 - 1)] + [(-1, 1)] * 4 + [(-100, 100)] * 3 + [(-1000, 1000)] * 3 \
        + [(-5000, 5000)] * 3 + [(-(2**31), 2**31 - 1)]
    for x, (lo, hi) in zip(v, limits):
        if not lo <= x <= hi:
            raise ProtocolError(f"range: {x:g} outside {lo}..{hi}", line[:64])
    imu = P.ImuSample(tuple(v[1:5]), tuple(v[5:8]), tuple(v[8:11]),  # type: ignore[arg-type]
                      tuple(float(p + b"e-6") for p in parts[11:14]))  # type: ignore[arg-type]
    return PaperReport(int(v[0]), imu, int(v[14]))


class PaperDecoder:
    """Bytes to PaperCommand ("command", device side) or PaperReport ("report", host
    side) lines; bad lines are counted in ``errors`` by kind and dropped."""

    def __init__(self, kind: str, full_scale: int = PAPER_FULL_SCALE,
                 max_line: int = MAX_LINE):
        if kind not in ("command", "report"):
            raise InvalidInputError("kind", kind, "'command' or 'report'")
        self.kind = kind
        self.full_scale = full_scale
        self._lines = LineSplitter(max_line)
        self.errors: Counter[str] = Counter()
        self.recent: deque[ProtocolError] = deque(maxlen=16)

    def feed(self, data: bytes) -> list:
        out = []
        before = self._lines.oversized
        for line in self._lines.feed(data):
            if not line.strip():
                continue
            try:
                out.append(decode_command_line(line, self.full_scale) if self.kind == "command"
                           else decode_report_line(line))
            except ProtocolError as exc:
                kind = str(exc).split(":", 1)[0]
                self.errors[kind] += 1
                self.recent.append(exc)
                if self.errors[kind] <= 10:
                    log.warning("wire (paper): %s", exc)
        self.errors["oversized"] += self._lines.oversized - before
        if not self.errors["oversized"]:
            del self.errors["oversized"]
        return out
