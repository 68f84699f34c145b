"""`vineplan teleop --port PORT`: the paper's keyboard teleoperation, on the link.

One command a line, as the paper's operator typed ``1,100,10`` (motor 1, duty 100 %,
10 s), plus feed, pressure, brace, stop, e-stop and re-arm (``?`` lists them); the
telemetry is shown live, one status line per ``--status-period``. Input is read on a
thread so the link keeps polling (and so its heartbeat) while the operator thinks.
``teleop(port, lines, out)`` runs on any RobotPort and any line source (tests inject
both); the command builds a ``hardware_io.link.SerialLink``, imported lazily.
"""

from __future__ import annotations

import argparse
import queue
import sys
import threading
from collections.abc import Iterable
from typing import TextIO

from vineplan import port as P
from vineplan.errors import InvalidInputError, LinkLostError, VineplanError

HELP = """commands (one a line):
  M,PWM,DUR   motor M (0 right, 1 left, 2 up) at PWM % duty (-100..100, + winds in)
              for DUR s -- the paper's line, e.g. 1,100,10
  s           stop the spool motors
  f RATE      feed body material at RATE m/s (negative retracts, 0 holds)
  p PA        body pressure set point, Pa (the paper: 5500)
  b | b 0     extend | retract the brace
  e | r       e-stop | re-arm
  w SECONDS   wait (scripts)
  ?           this help
  q           quit (stops the motors)"""

QUIT = "quit"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("teleop", help="keyboard teleoperation over the serial link, as in the paper")
    p.add_argument("--port", required=True, metavar="PORT",
                   help="serial port or URL (/dev/ttyUSB0, socket://host:port, a serve-virtual pty)")
    p.add_argument("--protocol", choices=("robust", "paper"), default="robust",
                   help="wire protocol (default: robust)")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="time scale shared with a virtual device (default: 1)")
    p.add_argument("--status-period", type=float, default=0.5, metavar="S",
                   help="seconds between status lines (default: 0.5)")
    p.set_defaults(func=run)


def parse_command(line: str) -> P.Command | float | str | None:
    """A port command, a wait in seconds (float), QUIT, "help", or None for a blank line.
    Raises InvalidInputError naming the line and what was expected."""
    text = line.strip()
    if not text:
        return None
    head, _, rest = text.partition(" ")
    rest = rest.strip()
    try:
        if "," in text:
            motor, pwm, dur = (v.strip() for v in text.split(","))
            return P.MotorPWM(int(motor), float(pwm) / 100.0, float(dur))
        if head == "q":
            return QUIT
        if head == "?":
            return "help"
        if head == "s":
            return P.StopMotors()
        if head == "e":
            return P.EStop()
        if head == "r":
            return P.Rearm()
        if head == "b":
            return P.Brace(rest != "0")
        if head == "f":
            return P.Feed(float(rest))
        if head == "p":
            return P.SetPressure(float(rest))
        if head == "w":
            return float(rest)
    except ValueError as exc:
        if isinstance(exc, InvalidInputError):
            raise
        raise InvalidInputError("command", line.strip(), "a command of the list ('?')") from None
    raise InvalidInputError("command", line.strip(), "a command of the list ('?')")


def heading(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """The tip heading in the world, R(q) @ (0, 1, 0) (vineplan.port's IMU convention)."""
    w, x, y, z = q
    return (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x))


def format_status(tm: P.Telemetry, env: P.Environment | None = None) -> str:
    motors = " ".join(f"{name[0].upper()}{m.duty:+.2f}" if m.running else f"{name[0].upper()}  off"
                      for name, m in zip(P.MOTOR_NAMES, tm.motors))
    parts = [f"t={tm.t:8.2f}s", f"motors {motors}", f"len={tm.released_length_m:.3f}m",
             f"enc={tm.encoder_count}", f"p={tm.pressure_pa / 1e3:.2f}kPa",
             f"brace={tm.brace.value}"]
    if tm.imu is not None:
        hx, hy, hz = heading(tm.imu.orientation)
        parts.append(f"tip=({hx:+.2f},{hy:+.2f},{hz:+.2f})")
    if env is not None:
        parts.append(f"{env.temperature_c:.1f}C {100 * env.relative_humidity:.1f}%RH")
    if tm.link_quality is not None:
        parts.append(f"tiplink={tm.link_quality:.2f}")
    parts.append("faults=" + (",".join(sorted(f.value for f in tm.faults)) or "-"))
    return "  ".join(parts)


def _read(lines: Iterable[str], q: queue.Queue) -> None:
    for line in lines:
        q.put(line)
    q.put(None)                                      # end of input


def teleop(port: P.RobotPort, lines: Iterable[str], out: TextIO,
           status_period_s: float = 0.5, poll_s: float = 0.02) -> int:
    """Run the teleoperation on ``port`` with commands from ``lines`` until ``q`` or the
    end of input; status lines (port clock) and answers go to ``out``. Returns 0."""
    inbox: queue.Queue = queue.Queue()
    threading.Thread(target=_read, args=(lines, inbox), daemon=True).start()
    print(HELP, file=out)
    next_status = port.now()
    resume_at = port.now()
    env: P.Environment | None = None
    last: P.Telemetry | None = None
    try:
        while True:
            tm = port.poll(poll_s)
            if tm is not None:
                last = tm
                env = tm.environment or env
            if last is not None and port.now() >= next_status:
                print(format_status(last, env), file=out, flush=True)
                next_status = port.now() + status_period_s
            if port.now() < resume_at:
                continue
            try:
                line = inbox.get_nowait()
            except queue.Empty:
                continue
            if line is None:
                return 0
            try:
                cmd = parse_command(line)
                if cmd is None:
                    continue
                if cmd == QUIT:
                    return 0
                if cmd == "help":
                    print(HELP, file=out)
                elif isinstance(cmd, float):
                    resume_at = port.now() + cmd
                else:
                    port.send(cmd)
                    print(f"> {cmd!r}", file=out, flush=True)
            except LinkLostError:
                raise
            except VineplanError as exc:             # a typo, a refused value, a timeout: go on
                print(f"! {exc}", file=out, flush=True)
    finally:
        try:
            port.send(P.StopMotors())
        except VineplanError:
            pass


def run(args: argparse.Namespace, port: P.RobotPort | None = None,
        lines: Iterable[str] | None = None, out: TextIO | None = None) -> int:
    own = port is None
    if own:
        from hardware_io.link import SerialLink
        port = SerialLink(args.port, protocol=args.protocol, speed=args.speed)
    try:
        return teleop(port, sys.stdin if lines is None else lines,
                      sys.stdout if out is None else out, args.status_period)
    finally:
        if own:
            port.close()
