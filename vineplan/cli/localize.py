"""`vineplan localize LOG [--network NETWORK] [--method dead-reckoning|map] [--json] [--plot FILE.png]`.

Runs a tip estimator over a recorded stream (a JSON-lines recording, e.g. a simulator
run or a mission log, or a CSV of sensor streams: columns in docs/localization.md) and
prints its errors: the paper's tracking error (distance to the reference centreline)
with a network, the true position error when the stream carries ground truth, and the
map matcher's right-pipe fraction. ``--channel PREFIX`` also maps the channel from the
dead-reckoned path: PREFIX.csv, PREFIX.yaml (network), PREFIX.stl (mesh), PREFIX.png.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from vineplan.errors import InvalidInputError
from vineplan.localization import ESTIMATE, METHODS, TIP_CHORD_M, Flag
from vineplan.localization_eval import localize, plot_localization, read_stream
from vineplan.network.io import bundled_networks, load_network


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("localize", help="estimate the tip path of a recorded run and score it")
    p.add_argument("log", metavar="LOG", help="recording (.jsonl, JSON lines) or CSV of sensor streams")
    p.add_argument("--network", metavar="NETWORK", default=None,
                   help=f"known network: file or bundled name ({', '.join(bundled_networks())})")
    p.add_argument("--route", metavar="P1,P2,...", default=None,
                   help="planned route, comma-separated pipe ids (default: the network's "
                        "single chain)")
    p.add_argument("--method", choices=METHODS, default=None,
                   help="estimator (default: map with a network, else dead-reckoning)")
    p.add_argument("--seed", type=int, default=0, help="map matcher's random seed (default 0)")
    p.add_argument("--tip-chord", type=float, default=None, metavar="M",
                   help="map matcher and --channel: length of the tip section carrying the IMU, m; its "
                        "heading follows the chord across corners within the section's "
                        "play (default: the robot's r_eff, the paper's device "
                        f"{TIP_CHORD_M}; 0: the pipe's direction)")
    p.add_argument("--pitch-offset", type=float, default=None, metavar="DEG",
                   help="the tip section droops this far below the body's axis, deg "
                        "(both methods; default 0; the map matcher also estimates the "
                        "droop online; with --channel it replaces the droop model)")
    p.add_argument("--no-droop-estimation", dest="droop_estimation", action="store_false",
                   help="map matcher: do not estimate the tip's droop online")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object (SI)")
    p.add_argument("--plot", metavar="FILE", help="draw estimated vs reference path in 3D "
                   "(.png, .svg or .pdf)")
    p.add_argument("--channel", metavar="PREFIX", default=None,
                   help="map the channel (dead reckoning in the initial pose frame): write "
                        "PREFIX.csv, PREFIX.yaml, PREFIX.stl and PREFIX.png; with the robot's "
                        "tip section (--tip-chord) and its passive droop in the channel")
    p.add_argument("--channel-diameter", default="estimate", metavar="M|estimate",
                   help="--channel: the channel's diameter, m, for the tip's droop (bounded "
                        "by its play there) and the mesh; default 'estimate': the droop in "
                        "a channel as wide as the body, its steps found in the IMU's pitch "
                        "(where the channel narrows below the body), the mesh the body's "
                        "diameter")
    p.set_defaults(func=run)


def _channel(stream: Any, prefix: str, robot: Any, tip_chord_m: float | None,
             diameter_m: float | str, pitch_offset_deg: float | None = None) -> dict[str, Any]:
    from vineplan.localization import make_estimator
    from vineplan.localization import run as run_estimator
    from vineplan.mapping import plot_channel, reconstruct_channel
    from vineplan.network.io import save_network

    if diameter_m == ESTIMATE:
        mesh_m = robot.body_diameter
    else:
        try:
            diameter_m = mesh_m = float(diameter_m)
        except ValueError:
            diameter_m = mesh_m = math.nan
        if not (diameter_m > 0):
            raise InvalidInputError("--channel-diameter", diameter_m,
                                    f"a diameter > 0 m or '{ESTIMATE}'")
    chord = robot.r_eff if tip_chord_m is None else tip_chord_m
    # the droop: given by hand, else the passive droop in a channel of diameter_m (or
    # in one as wide as the body, its steps estimated: DroopSteps)
    droop: dict[str, Any] = {"channel_diameter_m": diameter_m} if pitch_offset_deg is None \
        else {"pitch_offset_deg": pitch_offset_deg}
    estimator = make_estimator("dead-reckoning", frame="initial", tip_chord_m=chord,
                               robot=robot, **droop)
    estimates = run_estimator(estimator, stream.telemetry)
    channel = reconstruct_channel(estimates, stream.telemetry)
    base = Path(prefix)
    base.parent.mkdir(parents=True, exist_ok=True)
    files = {
        "csv": str(channel.to_csv(base.with_suffix(".csv"))),
        "network": str(save_network(channel.to_network(base.name or "channel",
                                                       diameter_m=mesh_m),
                                    base.with_suffix(".yaml"))),
        "picture": str(plot_channel(channel, base.with_suffix(".png"))),
    }
    mesh_path = base.with_suffix(".stl")
    channel.to_mesh(diameter_m=mesh_m).export(mesh_path)
    files["mesh"] = str(mesh_path)
    return {"extents": channel.extents().to_dict(), "files": files}


def run(args: argparse.Namespace, network: Any = None) -> int:
    """Run the command; ``network`` may be injected."""
    if network is None and args.network:
        network = load_network(args.network)
    method = args.method or ("map" if network is not None else "dead-reckoning")
    route = [p.strip() for p in args.route.split(",") if p.strip()] if args.route else None
    stream = read_stream(args.log)
    options: dict[str, Any] = {"pitch_offset_deg": args.pitch_offset or 0.0}
    if method == "map":
        from vineplan.robot import load_robot

        options.update(seed=args.seed, tip_chord_m=args.tip_chord,
                       robot=load_robot(getattr(args, "robot", None)),
                       droop_estimation=args.droop_estimation)
    result = localize(stream, method, network, route, **options)
    ev = result.evaluation
    picture = str(plot_localization(result, args.plot, network=network)) if args.plot else None
    channel = None
    if args.channel:
        from vineplan.robot import load_robot

        channel = _channel(stream, args.channel, load_robot(getattr(args, "robot", None)),
                           args.tip_chord, args.channel_diameter, args.pitch_offset)
    flags = {f.value: sum(f in e.flags for e in result.estimates) for f in Flag}
    final = result.estimates[-1]
    out = {
        "method": method, "samples": ev.samples,
        "mean_error_m": ev.mean_error_m, "std_error_m": ev.std_error_m,
        "max_error_m": ev.max_error_m, "final_error_m": ev.final_error_m,
        "mean_tracking_error_m": ev.mean_tracking_error_m,
        "std_tracking_error_m": ev.std_tracking_error_m,
        "right_pipe_fraction": ev.right_pipe_fraction,
        "final_position_m": final.position.tolist(), "final_pipe": final.pipe,
        "flagged_samples": {k: v for k, v in flags.items() if v},
    }
    if picture:
        out["plot"] = picture
    if channel:
        out["channel"] = channel
    if args.json:
        print(json.dumps(out))
        return 0
    mm = lambda v: "n/a" if v is None else f"{v * 1e3:.2f} mm"
    print(f"Localization of {args.log} ({method}, {ev.samples} samples):")
    if ev.mean_error_m is not None:
        print(f"  position error : mean {mm(ev.mean_error_m)}, std {mm(ev.std_error_m)}, "
              f"max {mm(ev.max_error_m)}, final {mm(ev.final_error_m)}")
    else:
        print("  position error : n/a (no ground truth in the stream)")
    print(f"  tracking error : mean {mm(ev.mean_tracking_error_m)}, std "
          f"{mm(ev.std_tracking_error_m)} (distance to the reference centreline)")
    if ev.right_pipe_fraction is not None:
        print(f"  right pipe     : {ev.right_pipe_fraction * 100:.2f} % of samples")
    x, y, z = final.position
    print(f"  final tip      : ({x:.4f}, {y:.4f}, {z:.4f}) m"
          + (f" in pipe {final.pipe} ({final.confidence:.2f})" if final.pipe else ""))
    if out["flagged_samples"]:
        print("  flags          : " + ", ".join(f"{k} x{v}" for k, v in out["flagged_samples"].items()))
    if channel:
        e = channel["extents"]
        print(f"  channel (initial pose frame): dx {e['dx_m']:.3f} m, dy {e['dy_m']:.3f} m, dz {e['dz_m']:.3f} m, "
              f"bend {e['bend_deg']:.1f} deg, length {e['length_m']:.3f} m")
        print("  channel files  : " + ", ".join(channel["files"].values()))
    if picture:
        print(f"  picture        : {picture}")
    return 0
