"""`vineplan serve-virtual [NETWORK] [--protocol robust|paper] [--speed X]`.

Runs the simulator (``sims.VineSim``) behind the virtual ESP32 base station
(``hardware_io.virtual.VirtualDevice``) on a pseudo-terminal, prints ``port: PATH`` as
its first line, then serves until interrupted (Ctrl-C). Connect with ``vineplan teleop
--port PATH``, the supervisor, or any serial monitor (docs/protocol.md). Both packages
are imported here, inside the command, so the core never depends on them.
"""

from __future__ import annotations

import argparse
import sys
import threading
from typing import TextIO


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve-virtual", help="serve the simulator on a pty as the ESP32 would")
    p.add_argument("network", nargs="?", default="maze2d", metavar="NETWORK",
                   help="network file or bundled name (default: maze2d)")
    p.add_argument("--protocol", choices=("robust", "paper"), default="robust",
                   help="wire protocol (default: robust)")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="simulated seconds per wall second (default: 1, real time)")
    p.add_argument("--start", metavar="NODE", default=None, help="start node (default: entry)")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (default: 0)")
    p.add_argument("--link", metavar="PATH", default=None,
                   help="also make PATH a symlink to the pty (a stable name)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, stop: threading.Event | None = None,
        out: TextIO | None = None) -> int:
    """Serve until ``stop`` is set (tests) or the user interrupts (Ctrl-C)."""
    from hardware_io.virtual import VirtualDevice
    from sims import VineSim
    from vineplan.errors import InvalidInputError, LinkError
    from vineplan.robot import load_robot

    if not args.speed > 0:
        raise InvalidInputError("--speed", args.speed, "a time scale > 0")
    out = sys.stdout if out is None else out
    sim = VineSim(load_robot(args.robot), args.network, start=args.start, seed=args.seed)
    stop = threading.Event() if stop is None else stop
    with VirtualDevice(sim, speed=args.speed, protocol=args.protocol,
                       link_path=args.link) as dev:
        print(f"port: {dev.path}", file=out, flush=True)
        print(f"serving {args.network} ({args.protocol}, x{args.speed:g}); Ctrl-C stops",
              file=out, flush=True)
        try:
            while not stop.wait(0.5):
                if dev.error is not None:
                    raise LinkError(f"the virtual device stopped: {dev.error}")
        except KeyboardInterrupt:
            pass
    return 0
