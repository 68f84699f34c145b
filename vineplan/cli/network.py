"""`vineplan network NETWORK [--plot FILE.png] [--json]`: summarise a pipe network and draw it.

NETWORK is a file (.yaml/.yml/.json in the project's format, or EPANET .inp) or the name
of a bundled network (lab3d, maze2d, antigravity, burrow).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from vineplan.network import PipeNetwork
from vineplan.network.io import bundled_networks, load_network


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("network", help="summarise a pipe network (counts, lengths, diameters, extent) "
                       "and draw it")
    p.add_argument("network", metavar="NETWORK",
                   help=f"network file (.yaml, .yml, .json, .inp) or bundled name ({', '.join(bundled_networks())})")
    p.add_argument("--plot", metavar="FILE.png", help="draw the network in 3D to a PNG file")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object (SI units)")
    p.add_argument("--ids", action="store_true", help="label node and pipe ids in the picture")
    p.add_argument("--xy-scale", metavar="S", default=None,
                   help="EPANET only: metres per drawing unit of the coordinates, or 'auto' (default 1)")
    p.set_defaults(func=run)


def format_summary(summary: dict[str, Any]) -> str:
    """Human-readable lines of :meth:`PipeNetwork.summary`."""
    (x0, y0, z0), (x1, y1, z1) = summary["bounds_m"]
    kinds = ", ".join(f"{n} {k}s" for k, n in summary["pipe_kinds"].items()) or "none"
    dmin, dmax = summary["diameter_min_m"], summary["diameter_max_m"]
    diam = "-" if dmin is None else (f"{dmin * 1e3:.4g} mm" if dmin == dmax
                                     else f"{dmin * 1e3:.4g} .. {dmax * 1e3:.4g} mm")
    return "\n".join([
        f"Pipe network {summary['name']!r}:",
        (f"  nodes          : {summary['nodes']} ({summary['junctions']} junctions of degree >= 3, "
         f"{summary['end_points']} end points)"),
        f"  pipes          : {summary['pipes']} ({kinds})",
        (f"  total length   : {summary['total_length_m']:.6g} m real, "
         f"{summary['drawn_length_m']:.6g} m drawn"),
        f"  inner diameter : {diam}",
        (f"  bounding box   : x {x0:.4g} .. {x1:.4g} m, y {y0:.4g} .. {y1:.4g} m, "
         f"z {z0:.4g} .. {z1:.4g} m"),
    ])


def run(args: argparse.Namespace, network: PipeNetwork | None = None) -> int:
    """Run the command; ``network`` may be injected (then NETWORK is not loaded)."""
    if network is None:
        options: dict[str, Any] = {}
        if args.xy_scale is not None:
            options["xy_scale"] = parse_xy_scale(args.xy_scale)
        network = load_network(args.network, **options)
    summary = network.summary()
    picture = None
    if args.plot:
        from vineplan.network.plot import plot_network

        picture = str(plot_network(network, args.plot, show_ids=args.ids))
    if args.json:
        print(json.dumps({**summary, **({"plot": picture} if picture else {})}))
    else:
        print(format_summary(summary))
        if picture:
            print(f"  picture        : {picture}")
    return 0


def parse_xy_scale(text: str) -> float | str:
    """``--xy-scale``: ``"auto"`` or a number of metres per drawing unit (shared by every
    command that reads a network)."""
    from vineplan.errors import InvalidInputError

    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise InvalidInputError("--xy-scale", text, "a number of metres per drawing unit, or 'auto'") from None
