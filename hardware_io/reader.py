"""The reader thread: pyserial's own ``threaded.ReaderThread``, bytes to callbacks.

``reader_thread(serial_instance, on_data, on_lost)`` runs ``serial.threaded.ReaderThread``
over the port with a protocol object that hands ``data_received`` and
``connection_lost`` on. One guard is added: pyserial 3.5 turns read errors into
SerialException but not an OSError from ``in_waiting`` (EIO from the ioctl when a
pseudo-terminal or USB adapter vanished), which would escape the thread unreported and
leave the link believing it is still connected. ``GuardedSerial`` wraps the port so that
error is a SerialException too, and the thread ends through ``connection_lost``.
"""

from __future__ import annotations

from collections.abc import Callable

import serial
import serial.threaded


class GuardedSerial:
    """A serial port whose ``in_waiting`` raises SerialException where pyserial raises
    OSError; everything else is the wrapped port's."""

    def __init__(self, port: serial.SerialBase):
        object.__setattr__(self, "port", port)

    @property
    def in_waiting(self) -> int:
        try:
            return self.port.in_waiting
        except OSError as exc:
            raise serial.SerialException(f"in_waiting failed: {exc}") from exc

    def __getattr__(self, name: str):
        return getattr(self.port, name)

    def __setattr__(self, name: str, value) -> None:
        setattr(self.port, name, value)


class WireProtocol(serial.threaded.Protocol):
    """``data_received`` -> ``on_data(bytes)``; ``connection_lost`` -> ``on_lost(exc)``
    (``exc`` None for a normal stop)."""

    def __init__(self, on_data: Callable[[bytes], None],
                 on_lost: Callable[[BaseException | None], None]):
        self.on_data = on_data
        self.on_lost = on_lost

    def data_received(self, data: bytes) -> None:
        self.on_data(data)

    def connection_lost(self, exc: BaseException | None) -> None:
        self.on_lost(exc)


def reader_thread(port: serial.SerialBase, on_data: Callable[[bytes], None],
                  on_lost: Callable[[BaseException | None], None]
                  ) -> serial.threaded.ReaderThread:
    """A started ReaderThread on ``port`` (connected: its protocol exists on return)."""
    thread = serial.threaded.ReaderThread(GuardedSerial(port),
                                          lambda: WireProtocol(on_data, on_lost))
    thread.start()
    thread.connect()
    return thread
