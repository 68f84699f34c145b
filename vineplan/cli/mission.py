"""`vineplan mission NETWORK [--goal ID] [--start ID] (--sim | --virtual | --port PORT)
[--inject KIND@SECONDS] [--out DIR] [--json]`.

Plans the route, then runs the supervisor over a port built here, the only place that
builds one from the argument (``sims`` and ``hardware_io`` are imported inside the
command): ``--sim`` the simulator in-process, ``--virtual`` the simulator behind the
virtual serial device and the real link code (both on a clock scaled by ``--speed``),
``--port`` the hardware. Writes ``plan.json``, ``log.jsonl`` and the pictures to DIR.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from vineplan.errors import InfeasibleRouteError, InvalidInputError
from vineplan.fault_injection import FAULT_KINDS, LINK_FAULTS, parse_inject

#: heartbeat period (s, device clock) of the virtual device's firmware
VIRTUAL_HEARTBEAT_S = 0.5
#: the virtual firmware's dead man trips after this many periods without the host (the
#: hardware default is 2.5). Both ends run on one hardware_io.clock.ScaledClock, which
#: neither a stall of the process nor a simulator falling behind advances, so what the
#: margin covers is the host's own computing (an IK correction, the log), which the x10
#: clock magnifies tenfold: 2.5 s of device time leave it 250 ms of wall time
VIRTUAL_DEAD_MAN_PERIODS = 5.0
#: the link declares the virtual device lost after this many silent heartbeat periods
VIRTUAL_DEVICE_TIMEOUT_PERIODS = 10.0
#: the supervisor's link silence limit through the virtual device (s, port clock): the
#: device's reports may come up to the shared clock's lead (0.5 s) late, and the host's
#: own scheduling jitter is multiplied by the time scale
VIRTUAL_LINK_TIMEOUT_S = 2.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mission", help="plan and run an autonomous mission (simulated, virtual or real)")
    p.add_argument("network", metavar="NETWORK", help="network file or bundled name")
    p.add_argument("--start", metavar="ID", help="start node (default: the entry, else an "
                   "EPANET reservoir or tank, else the first end point)")
    p.add_argument("--goal", metavar="ID", help="goal node (default: the farthest feasible end point)")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--sim", action="store_true", help="the simulator, in-process")
    mode.add_argument("--virtual", action="store_true",
                      help="the simulator behind the virtual serial device and the link")
    mode.add_argument("--port", metavar="PORT", help="the robot on a serial port (hardware)")
    p.add_argument("--inject", action="append", default=[], metavar="KIND@SECONDS",
                   help=f"inject a fault at a port time; KIND one of {', '.join(FAULT_KINDS)}")
    p.add_argument("--out", metavar="DIR", default="out/mission", help="output folder (default: out/mission)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (default: 0)")
    p.add_argument("--speed", type=float, default=10.0, metavar="X",
                   help="--virtual: simulated seconds per wall second (default: 10)")
    p.add_argument("--replan", action="store_true",
                   help="after a wrong branch, re-plan from where the robot is and go on "
                   "to the goal (stop with the planner's reason when no route exists)")
    p.add_argument("--no-brace-grip", action="store_true",
                   help="simulate a robot whose brace cannot grip (bracing disabled)")
    p.set_defaults(func=run)


# ----------------------------------------------------------------------------- defaults
def default_start(network: Any) -> str:
    """The entry node, else an EPANET reservoir or tank, else the first end point."""
    for kinds in (("entry",), ("reservoir", "tank")):
        for nid in network.nodes:
            if network.nodes[nid].kind in kinds:
                return nid
    ends = [nid for nid in network.nodes if network.degree(nid) == 1]
    return ends[0] if ends else next(iter(network.nodes))


def default_goal(network: Any, robot: Any, start: str) -> Any:
    """The plan to the farthest feasible end point: end points tried from the farthest
    (straight-line distance from the start) on, the first feasible one wins. Raises the
    last InfeasibleRouteError when none is."""
    from vineplan.planner import plan_route

    p0 = network.nodes[start].position
    ends = [n for n in network.nodes if network.degree(n) == 1 and n != start]
    ends.sort(key=lambda n: (-float(((network.nodes[n].position - p0) ** 2).sum()), n))
    last: InfeasibleRouteError | None = None
    for goal in ends:
        try:
            return plan_route(network, robot, start, goal)
        except InfeasibleRouteError as exc:
            last = exc
    if last is not None:
        raise last
    raise InvalidInputError("network", network.name, "a network with an end point to go to")


# ----------------------------------------------------------------------------- ports
@contextlib.contextmanager
def build_port(args: argparse.Namespace, robot: Any, network: Any, start: str):
    """Yield (port, truth callable or None, SupervisorConfig) for the mode in ``args``."""
    from vineplan.fault_injection import LinkFaults
    from vineplan.supervisor import SupervisorConfig

    injected = dict(parse_inject(s) for s in args.inject)
    link = {k: t for k, t in injected.items() if k in LINK_FAULTS}
    world = {k: t for k, t in injected.items() if k not in LINK_FAULTS}
    if args.port:
        from hardware_io.link import SerialLink

        if world:
            raise InvalidInputError("--inject", ", ".join(world), "only link faults on hardware")
        port = SerialLink(args.port, auto_heartbeat=False)
        try:
            yield LinkFaults(port, link, seed=args.seed), None, SupervisorConfig()
        finally:
            port.close()
        return
    import sims
    from sims.device import installed_spool_angles

    faults: list[Any] = []
    for kind, t in world.items():
        if kind == "motor-stall":
            faults += [sims.MotorStall(at_t=t, motor=m) for m in range(3)]
        elif kind == "tendon-snap":  # the turning tendons of the paper's set-ups
            faults += [sims.TendonSnap(at_t=t, motor=0), sims.TendonSnap(at_t=t, motor=2)]
        elif kind == "pressure-leak":
            faults.append(sims.PressureLeak(at_t=t))
        elif kind == "imu-freeze":
            faults.append(sims.ImuFrozen(at_t=t))
    if args.no_brace_grip:
        faults.append(sims.BraceNoGrip())
    sim = sims.VineSim(robot, network, start=_sim_start(network, start), seed=args.seed,
                       faults=faults)
    config = SupervisorConfig(spool_start=installed_spool_angles(robot))
    if args.sim:
        try:
            yield LinkFaults(sim, link, seed=args.seed), (lambda: sim.truth().to_record()), config
        finally:
            sim.close()
        return
    from hardware_io.clock import ScaledClock
    from hardware_io.link import SerialLink
    from hardware_io.virtual import VirtualDevice

    if not (math.isfinite(args.speed) and args.speed > 0):
        raise InvalidInputError("--speed", args.speed, "a time scale > 0")
    config = dataclasses.replace(config, link_timeout_s=VIRTUAL_LINK_TIMEOUT_S)
    # both ends on one clock that a stall of this process or a simulator falling behind
    # does not advance (hardware_io.clock); the firmware's dead man at 0.5 s periods
    # (VIRTUAL_DEAD_MAN_PERIODS, 2.5 s to trip)
    clock = ScaledClock(args.speed)
    with VirtualDevice(sim, clock=clock, heartbeat_period_s=VIRTUAL_HEARTBEAT_S,
                       heartbeat_timeout_periods=VIRTUAL_DEAD_MAN_PERIODS) as dev:
        port = SerialLink(dev.path, clock=clock, auto_heartbeat=False,
                          device_timeout_periods=VIRTUAL_DEVICE_TIMEOUT_PERIODS)

        def truth() -> dict:
            with dev.lock:
                return sim.truth().to_record()
        try:
            yield LinkFaults(port, link, seed=args.seed), truth, config
        finally:
            port.close()


def _sim_start(network: Any, start: str) -> Any:
    pipes = network.pipes_at(start)
    return start if len(pipes) == 1 else (start, pipes[0])


# ----------------------------------------------------------------------------- live view
class Progress:
    """The live view: one rewritten status line on a terminal, plain lines otherwise
    (on each change of state)."""

    def __init__(self, stream: TextIO):
        from vineplan.mission import heading_changes

        self.stream, self.heading_changes = stream, heading_changes
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.last_state = None
        self.last_wall = 0.0

    def __call__(self, sup: Any) -> None:
        tm = sup.tm
        link = "lost" if sup.state.value == "safe" else (
            "ok" if tm is not None and sup.port.now() - tm.t < sup.cfg.link_timeout_s else "silent")
        pressure = f"{tm.pressure_pa / 1e3:5.2f} kPa" if tm is not None and \
            math.isfinite(tm.pressure_pa) else "  ?  kPa"
        k, n = self.heading_changes(sup.legs, sup.k)
        line = (f"t={sup.port.now():7.2f} s  {sup.state.value:<12} change of heading "
                f"{k}/{n}  grown {sup.arc_m:6.3f} m  {pressure}  link {link}")
        if self.tty:
            now = time.monotonic()
            if now - self.last_wall >= 0.1 or sup.state is not self.last_state:
                self.last_wall = now
                print("\r" + line, end="", file=self.stream, flush=True)
        elif sup.state is not self.last_state:
            print(line, file=self.stream, flush=True)
        self.last_state = sup.state

    def close(self) -> None:
        if self.tty:
            print(file=self.stream)


# ----------------------------------------------------------------------------- commands
def format_summary(summary: dict[str, Any]) -> str:
    reached = " (goal reached)" if summary["goal_reached"] else ""
    lines = [(f"mission {summary['start']} -> {summary['goal']}: "
              f"{summary['final_state']}{reached}, reason {summary['reason']}"),
             (f"  changes of heading : {summary.get('changes_of_heading', '?')} of "
              f"{summary.get('changes_of_heading_planned', '?')} (junctions passed: "
              f"{summary['junctions']} of {summary['legs']})"),
             f"  pipes taken        : {' '.join(summary['pipes_taken'])}",
             f"  planned            : {' '.join(summary['planned_pipes'])}",
             f"  simulated time     : {summary['sim_time_s']:.2f} s",
             f"  faults             : {', '.join(summary['faults']) or 'none'}"]
    if summary.get("wall_time_s"):
        lines.append(f"  wall time          : {summary['wall_time_s']:.2f} s")
    return "\n".join(lines)


def run(args: argparse.Namespace, network: Any = None, robot: Any = None,
        out: TextIO | None = None) -> int:
    """Run the command; ``network`` and ``robot`` may be injected."""
    from vineplan.mission import run_mission
    from vineplan.mission_plot import plot_mission
    from vineplan.network.io import load_network
    from vineplan.planner import plan_route
    from vineplan.recording import read_recording
    from vineplan.robot import load_robot

    out = sys.stdout if out is None else out
    for spec in args.inject:
        parse_inject(spec)  # bad input fails before anything moves
    robot = load_robot(getattr(args, "robot", None)) if robot is None else robot
    network = load_network(args.network) if network is None else network
    start = args.start or default_start(network)
    network.node_index(start)
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        plan = plan_route(network, robot, start, args.goal) if args.goal else \
            default_goal(network, robot, start)
    except InfeasibleRouteError as exc:  # stop before moving, with the planner's reason
        if args.json:
            print(json.dumps({"success": False, "final_state": "aborted", "goal_reached": False,
                              "junctions": 0, "pipes_taken": [], "sim_time_s": 0.0,
                              "faults": [], "reason": f"infeasible: {exc}"}), file=out)
        raise
    plan.save(folder / "plan.json")
    view = Progress(sys.stderr if args.json else out)
    with build_port(args, robot, network, start) as (port, truth, config):
        summary = run_mission(plan, robot, network, port, folder / "log.jsonl", config=config,
                              truth=truth, on_tick=view, replan=args.replan,
                              meta={"network_source": str(args.network),
                                    "mode": "sim" if args.sim else "virtual" if args.virtual
                                    else "port", "seed": args.seed, "inject": args.inject})
    view.close()
    pictures = plot_mission(list(read_recording(folder / "log.jsonl")), network, folder)
    data = {**summary.to_json(), "out": str(folder), "pictures": [str(p) for p in pictures]}
    if args.json:
        print(json.dumps(data), file=out)
    else:
        print(format_summary(data), file=out)
        print(f"  output             : {folder} (plan.json, log.jsonl, "
              f"{', '.join(p.name for p in pictures)})", file=out)
    return 0 if summary.success else 1
