"""The virtual ESP32 pair: any RobotPort behind a pseudo-terminal, speaking the wire.

``VirtualDevice(port)`` opens a pty (``os.openpty``), runs hardware_io.firmware.Firmware
around ``port`` on a thread paced to real time times ``speed``, and answers whatever
opens ``device.path`` (the link, miniterm, a serial monitor) exactly as the firmware
would. It never imports the simulator: the CLI hands it one (``vineplan
serve-virtual``), tests hand it a test double.

``clock`` (a hardware_io.clock.ScaledClock, shared with the link) makes the device's
time the dry run's shared clock: the device holds it to what its world has computed,
and a stall of the process does not count (a stalled host is not a lost link).

``link_path`` gives the device a stable name (a symlink to the current pty), so
``unplug()`` (the pty disappears: the host's reads fail as a pulled USB cable makes
them) and ``replug()`` (a new pty behind the same name) can be tested.

    with VirtualDevice(sim, speed=10.0) as dev:     # any RobotPort
        link = SerialLink(dev.path, speed=10.0)     # hardware_io.link
"""

from __future__ import annotations

import errno
import logging
import os
import select
import threading
import time
import tty
from collections import Counter
from pathlib import Path
from typing import Self

from hardware_io.clock import ScaledClock
from hardware_io.firmware import Firmware
from vineplan import port as P
from vineplan.errors import InvalidInputError, LinkError

log = logging.getLogger(__name__)

MAX_PENDING = 1 << 20     # bytes queued for a host that does not read, then dropped


class VirtualDevice:
    """A virtual base station around ``port``. ``speed`` is device seconds per wall
    second (1: real time; 10: ten times faster, all timing in proportion). Keyword
    arguments go to Firmware (protocol, heartbeat_period_s, report_period_s, limits...);
    a ready Firmware may be given instead of the port. ``clock``: the shared
    :class:`~hardware_io.clock.ScaledClock` of a dry run (its speed replaces ``speed``);
    the device reports its world's progress to it after each step.
    """

    def __init__(self, port: P.RobotPort | Firmware, *, speed: float = 1.0,
                 link_path: str | os.PathLike | None = None, tick_s: float = 0.002,
                 clock: ScaledClock | None = None, **firmware_kwargs):
        if not speed > 0:
            raise InvalidInputError("speed", speed, "a time scale > 0")
        self.firmware = port if isinstance(port, Firmware) else Firmware(port, **firmware_kwargs)
        self.speed = float(clock.speed if clock is not None else speed)
        self.shared_clock = clock
        self.tick_s = tick_s
        self.link_path = None if link_path is None else Path(link_path)
        self.lock = threading.RLock()
        self.stats: Counter[str] = Counter()
        self._master: int | None = None
        self._slave: int | None = None
        self._pending = bytearray()
        self._stop = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        self._thread: threading.Thread | None = None
        self._t0 = time.monotonic()
        self.pty_name = ""
        #: what stopped the device's thread, if it died (the wrapped port raised...)
        self.error: BaseException | None = None
        self._plug()

    # ------------------------------------------------------------------ pty

    def _plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)            # no echo, no line discipline: bytes as the UART sends
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self.pty_name = os.ttyname(slave)
        if self.link_path is not None:
            tmp = self.link_path.with_name(self.link_path.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(self.pty_name)
            tmp.replace(self.link_path)

    @property
    def path(self) -> str:
        """What a host opens: ``link_path`` if given, else the pty's own name."""
        return str(self.link_path) if self.link_path is not None else self.pty_name

    def unplug(self) -> None:
        """Pull the cable: the pty goes away, the host's reads fail (EIO)."""
        with self.lock:
            if self.link_path is not None:
                self.link_path.unlink(missing_ok=True)
            for fd in (self._master, self._slave):
                if fd is not None:
                    os.close(fd)
            self._master = self._slave = None
            self._pending.clear()
            self.stats["unplugs"] += 1
        os.write(self._wake_w, b"x")

    def replug(self) -> None:
        """Plug back in: a new pty behind the same ``link_path``. The firmware keeps
        running (its state and latches survive, as the board's would on a USB replug)."""
        with self.lock:
            if self._master is None:
                self._plug()
                self.stats["replugs"] += 1
        os.write(self._wake_w, b"x")

    def inject(self, data: bytes) -> None:
        """Put raw bytes on the wire towards the host (line noise, a boot banner)."""
        with self.lock:
            if self._master is not None:
                self._queue(data)
        os.write(self._wake_w, b"x")

    # ------------------------------------------------------------------ pacing

    def clock(self) -> float:
        """Device time, s: the shared clock's, else wall time since construction times
        ``speed``."""
        if self.shared_clock is not None:
            return self.shared_clock.now()
        return (time.monotonic() - self._t0) * self.speed

    def start(self) -> VirtualDevice:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="vineplan-virtual-device",
                                            daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # a dead device thread must say why
            self.error = exc
            log.exception("virtual device stopped")

    def _loop(self) -> None:
        fw = self.firmware
        while not self._stop.is_set():
            with self.lock:
                master = self._master
                out = fw.step(self.clock())
                if self.shared_clock is not None:  # the world is computed up to here
                    self.shared_clock.held_to(fw.now)
                if master is not None:
                    self._queue(out)
            fds = [self._wake_r] + ([master] if master is not None else [])
            wfds = [master] if master is not None and self._pending else []
            wait = max(0.0, min(self.tick_s, (fw.next_due - fw.now) / self.speed))
            try:
                readable, _, _ = select.select(fds, wfds, [], wait)
            except (OSError, ValueError):      # fd closed under us by unplug()
                continue
            if self._wake_r in readable:
                os.read(self._wake_r, 64)
            with self.lock:
                if master is None or master != self._master:
                    continue
                if master in readable:
                    try:
                        data = os.read(master, 4096)
                    except OSError as exc:
                        if exc.errno not in (errno.EAGAIN, errno.EIO):
                            raise
                        data = b""
                    if data:
                        self.stats["rx_bytes"] += len(data)
                        self._queue(fw.receive(data, self.clock()))
                self._flush()

    def _queue(self, data: bytes) -> None:
        if data:
            self._pending += data
            if len(self._pending) > MAX_PENDING:          # nobody reads: drop the oldest
                drop = len(self._pending) - MAX_PENDING
                del self._pending[:drop]
                self.stats["tx_dropped_bytes"] += drop
            self._flush()

    def _flush(self) -> None:
        while self._pending and self._master is not None:
            try:
                n = os.write(self._master, self._pending)
            except BlockingIOError:
                return
            except OSError as exc:
                raise LinkError(f"virtual device pty write failed: {exc}") from exc
            self.stats["tx_bytes"] += n
            del self._pending[:n]

    def stop(self) -> None:
        self._stop.set()
        os.write(self._wake_w, b"x")
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
        if self.shared_clock is not None:
            self.shared_clock.release()

    def close(self) -> None:
        """Stop the thread, remove the pty (and the link) and close the wrapped port."""
        self.stop()
        if self._master is not None:
            self.unplug()
        for fd in (self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass
        self.firmware.port.close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()
