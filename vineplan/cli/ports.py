"""`vineplan ports`: the serial ports of this machine (pyserial's ``list_ports``)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ports", help="list the serial ports (where the base-station ESP32 is)")
    p.set_defaults(func=run)


def format_ports(ports: Iterable) -> str:
    """One line per port: device, description, hardware id (USB VID:PID, serial number)."""
    lines = [f"{p.device}\t{p.description}\t{p.hwid}" for p in ports]
    return "\n".join(lines) if lines else "no serial ports found"


def run(args: argparse.Namespace, comports: Callable[[], Iterable] | None = None) -> int:
    if comports is None:
        from serial.tools.list_ports import comports
    print(format_ports(sorted(comports(), key=lambda p: p.device)))
    return 0
