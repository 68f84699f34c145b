"""Sensor streams in, tip estimates and their errors out: the offline side of localization.

:func:`read_stream` reads a recording (JSON lines, :mod:`vineplan.recording`: the
simulator's, a mission log) or a CSV of sensor streams (columns in
docs/localization.md and :data:`CSV_COLUMNS`); :func:`localize` runs an estimator of
:mod:`vineplan.localization` over it and :func:`evaluate` scores the result:

- ``tracking_error``: the paper's metric (Sec. VII-A), the distance from each estimated
  tip to the closest point of the reference centreline (the route's, or every pipe's);
- ``error``: the distance to the ground-truth tip position, where the stream has it;
- ``right_pipe_fraction``: how often the map matcher names the pipe the truth is in.

>>> from vineplan.network import load_network
>>> from vineplan.synthetic import synthetic_stream
>>> net = load_network("lab3d")
>>> s = synthetic_stream(net, speed_m_s=0.05, seed=3)
>>> r = localize(Stream(s.telemetry, s.truth), "map", net, seed=0)
>>> r.evaluation.mean_error_m < 0.01, r.evaluation.right_pipe_fraction > 0.99
(True, True)
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vineplan import port as P
from vineplan.errors import InvalidInputError, ModelFileError
from vineplan.localization import Estimate, make_estimator, run
from vineplan.network.model import PipeNetwork
from vineplan.recording import read_recording, telemetry_from_dict
from vineplan.route_geometry import closest_distances, route_path
from vineplan.tip_sensors import quaternion_matrix

#: CSV columns: name -> meaning (SI units). Required: t, qw, qx, qy, qz, released_length_m.
CSV_COLUMNS = {
    "t": "time, s",
    "qw": "fused quaternion w ({imu} -> world)", "qx": "quaternion x", "qy": "quaternion y",
    "qz": "quaternion z",
    "gx": "angular rate x, rad/s, {imu}", "gy": "angular rate y", "gz": "angular rate z",
    "ax": "linear acceleration x (gravity removed), m/s^2, {imu}", "ay": "... y", "az": "... z",
    "mx": "magnetic field x, T, {imu}", "my": "... y", "mz": "... z",
    "rax": "raw accelerometer x (gravity included), m/s^2, {imu}", "ray": "... y", "raz": "... z",
    "released_length_m": "body material released from the base spool since the start, m",
    "encoder_count": "base encoder count",
    "temperature_c": "DHT22 temperature, degC (empty: no new reading)",
    "relative_humidity": "DHT22 relative humidity, 0..1 (empty: no new reading)",
    "x": "ground truth tip x, m, world (optional)", "y": "truth y", "z": "truth z",
    "pipe": "ground truth pipe id (optional)",
    "arc_m": "ground truth arc along the route, m (optional)",
}
CSV_REQUIRED = ("t", "qw", "qx", "qy", "qz", "released_length_m")


@dataclass
class Stream:
    """Telemetry samples in time order and, per sample, the latest truth record at or
    before it (None where there is none); ``meta`` the recording's meta record."""

    telemetry: list[P.Telemetry]
    truth: list[dict[str, Any] | None] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def has_truth(self) -> bool:
        return self.truth is not None and any(r is not None for r in self.truth)


def _align(telemetry: list[P.Telemetry], truths: list[dict[str, Any]]) -> list[dict[str, Any] | None]:
    out: list[dict[str, Any] | None] = []
    j, last = 0, None
    for tm in telemetry:
        while j < len(truths) and float(truths[j]["t"]) <= tm.t + 1e-9:
            last = truths[j]
            j += 1
        out.append(last)
    return out


def read_stream(path: str | Path) -> Stream:
    """A recording (``.jsonl``/``.json``/``.log``, JSON lines) or a CSV (``.csv``)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        return read_csv_stream(path)
    telemetry: list[P.Telemetry] = []
    truths: list[dict[str, Any]] = []
    meta: dict[str, Any] = {}
    for number, record in enumerate(read_recording(path), 1):
        kind = record["type"]
        if kind == "telemetry":
            try:
                telemetry.append(telemetry_from_dict(record))
            except (KeyError, TypeError, ValueError) as exc:
                raise ModelFileError(path, f"record {number}", f"a telemetry record ({exc})") from None
        elif kind == "truth":
            if "tip_position" not in record:
                raise ModelFileError(path, f"record {number}", 'a truth record with "tip_position"')
            truths.append(record)
        elif kind == "meta" and not meta:
            meta = record
    if not telemetry:
        raise ModelFileError(path, None, "telemetry records (none found)")
    return Stream(telemetry, _align(telemetry, truths) if truths else None, meta)


def read_csv_stream(path: str | Path) -> Stream:
    """A CSV of sensor streams, one row a sample, columns :data:`CSV_COLUMNS`."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ModelFileError(path, None, f"a readable CSV of sensor streams ({exc})") from None
    if not rows:
        raise ModelFileError(path, None, "a header and at least one row")
    missing = [c for c in CSV_REQUIRED if c not in rows[0]]
    if missing:
        raise ModelFileError(path, "header", f"columns {', '.join(CSV_REQUIRED)} "
                             f"(missing: {', '.join(missing)})")
    telemetry, truths = [], []
    for number, row in enumerate(rows, 2):
        def num(name: str, default: float | None = 0.0, row: dict = row, number: int = number) -> Any:
            text = (row.get(name) or "").strip()
            if not text:
                return default
            try:
                return float(text)
            except ValueError:
                raise ModelFileError(path, f"line {number}, column {name}",
                                     f"a number ({CSV_COLUMNS.get(name, '')}), got {text!r}") from None

        vec = lambda a, b, c: (num(a), num(b), num(c))
        raw = None if not (row.get("rax") or "").strip() else vec("rax", "ray", "raz")
        imu = P.ImuSample((num("qw"), num("qx"), num("qy"), num("qz")), vec("gx", "gy", "gz"),
                          vec("ax", "ay", "az"), vec("mx", "my", "mz"), acceleration=raw)
        temp, rh = num("temperature_c", None), num("relative_humidity", None)
        env = None if temp is None or rh is None else P.Environment(temp, rh)
        t = num("t")
        telemetry.append(P.Telemetry(t=t, imu=imu, encoder_count=int(num("encoder_count")),
                                     released_length_m=num("released_length_m"), environment=env))
        if (row.get("x") or "").strip():
            truth: dict[str, Any] = {"t": t, "tip_position": list(vec("x", "y", "z"))}
            if (row.get("pipe") or "").strip():
                truth["pipe"] = row["pipe"].strip()
            if (row.get("arc_m") or "").strip():
                truth["arc_m"] = num("arc_m")
            truths.append(truth)
    return Stream(telemetry, _align(telemetry, truths) if truths else None, {"source": str(path)})


def write_csv_stream(stream: Stream, path: str | Path) -> Path:
    """Write ``stream`` as a CSV of :data:`CSV_COLUMNS` (the inverse of read_csv_stream)."""
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(list(CSV_COLUMNS))
        truth = stream.truth or [None] * len(stream.telemetry)
        for tm, tr in zip(stream.telemetry, truth):
            imu = tm.imu
            q = imu.orientation if imu else ("",) * 4
            g = imu.angular_rate if imu else ("",) * 3
            a = imu.linear_acceleration if imu else ("",) * 3
            m = imu.magnetic_field if imu else ("",) * 3
            ra = imu.acceleration if imu and imu.acceleration else ("",) * 3
            env = ((tm.environment.temperature_c, tm.environment.relative_humidity)
                   if tm.environment else ("", ""))
            xyz = tr["tip_position"] if tr else ("",) * 3
            w.writerow([repr(tm.t), *map(repr, q), *map(repr, g), *map(repr, a), *map(repr, m),
                        *map(str, ra), repr(tm.released_length_m), tm.encoder_count, *env, *xyz,
                        tr.get("pipe", "") if tr else "", tr.get("arc_m", "") if tr else ""])
    return path


def heading_error(stream: Stream) -> tuple[np.ndarray, np.ndarray]:
    """The IMU's heading error along a recorded run with ground truth: ``(arc, error)``,
    per telemetry sample with a new IMU sample and a truth line, the true arc (m) and
    the azimuth of the IMU's forward axis (the fused quaternion's) minus the true tip
    heading's (rad, unwrapped; undefined where the heading is vertical). A yaw error of
    the IMU turns the dead-reckoned path about z: docs/localization.md (the burrow's
    extents over seeds)."""
    if stream.truth is None:
        raise InvalidInputError("stream.truth", None, "a stream with ground truth")
    arc, err = [], []
    for tm, tr in zip(stream.telemetry, stream.truth):
        if tm.imu is None or tr is None or "tip_heading" not in tr:
            continue
        h = quaternion_matrix(tm.imu.orientation)[:, 1]
        t = tr["tip_heading"]
        arc.append(float(tr["arc_m"]))
        err.append(math.atan2(h[1], h[0]) - math.atan2(t[1], t[0]))
    if not arc:
        raise InvalidInputError("stream", None, "IMU samples with truth lines (tip_heading, arc_m)")
    return np.array(arc), np.unwrap(np.array(err))


@dataclass(frozen=True)
class Evaluation:
    """Errors of a run, m (None where the stream or the method cannot give them)."""

    method: str
    samples: int
    mean_error_m: float | None
    std_error_m: float | None
    max_error_m: float | None
    mean_tracking_error_m: float | None
    std_tracking_error_m: float | None
    right_pipe_fraction: float | None
    final_error_m: float | None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class LocalizationResult:
    """Estimates of a run, with the reference centreline (n, 3) m if a network was given."""

    method: str
    estimates: list[Estimate]
    stream: Stream
    evaluation: Evaluation
    reference: np.ndarray | None = None

    @property
    def positions(self) -> np.ndarray:
        """(k, 3) m, the estimated tip positions."""
        return np.array([e.position for e in self.estimates]).reshape(-1, 3)


def evaluate(method: str, estimates: Sequence[Estimate], truth: Sequence[dict | None] | None = None,
             reference: np.ndarray | None = None) -> Evaluation:
    """Score estimates against truth records and the reference polyline (n, 3) m."""
    pos = np.array([e.position for e in estimates]).reshape(-1, 3)
    err = right = final = None
    if truth is not None:
        pairs = [(k, r) for k, r in enumerate(truth) if r is not None]
        if pairs:
            idx = np.array([k for k, _ in pairs])
            true = np.array([r["tip_position"] for _, r in pairs], dtype=float)
            err = np.linalg.norm(pos[idx] - true, axis=1)
            final = float(err[-1])
            named = [(estimates[k].pipe, r.get("pipe")) for k, r in pairs
                     if estimates[k].pipe is not None and r.get("pipe") is not None]
            if named:
                right = float(np.mean([a == b for a, b in named]))
    track = closest_distances(pos, reference) if reference is not None and len(pos) else None
    f = lambda a, op: None if a is None or not len(a) else float(op(a))
    return Evaluation(method, len(estimates), f(err, np.mean), f(err, np.std), f(err, np.max),
                      f(track, np.mean), f(track, np.std), right, final)


def localize(stream: Stream, method: str = "map", network: PipeNetwork | None = None,
             route: Sequence[str] | None = None, **options: Any) -> LocalizationResult:
    """Run ``method`` (``"dead-reckoning"`` or ``"map"``) over ``stream`` and score it.

    With a network, the reference for the tracking error is the route's centreline
    (``route`` or the network's single chain), or every pipe's when there is no single
    route; ``options`` go to :func:`vineplan.localization.make_estimator`.
    """
    if not stream.telemetry:
        raise InvalidInputError("stream", "no telemetry", "at least one telemetry sample")
    estimator = make_estimator(method, network, route, **options)
    estimates = run(estimator, stream.telemetry)
    reference = None
    if network is not None:
        try:
            reference = route_path(network, route, options.get("start")).points
        except InvalidInputError:
            points, off = network.arrays.centrelines()
            reference = _all_segments(points, off)
    return LocalizationResult(method, estimates, stream,
                              evaluate(method, estimates, stream.truth, reference), reference)


def _all_segments(points: np.ndarray, off: np.ndarray) -> np.ndarray:
    """Every pipe's centreline as one polyline with NaN-free joins (each pipe drawn out and
    back, so no false segment joins two pipes: the closest point is always on a pipe)."""
    parts = [np.vstack((points[a:b], points[a:b][::-1][1:])) for a, b in itertools.pairwise(off)]
    return np.vstack(parts)


def plot_localization(result: LocalizationResult, path: str | Path, *,
                      network: PipeNetwork | None = None, dpi: int = 150) -> Path:
    """Picture (PNG, SVG or PDF, :mod:`vineplan.pictures`): the estimated tip path against
    the reference centreline (and the truth)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from vineplan.pictures import picture_path, save_figure

    path = picture_path(path)   # checked before drawing
    fig = Figure(figsize=(7.0, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    est = result.positions
    if network is not None:
        points, off = network.arrays.centrelines()
        for a, b in itertools.pairwise(off):
            ax.plot(*points[a:b].T, color="0.75", lw=3, alpha=0.6)
    ax.plot(*est.T, color="tab:blue", lw=1.6, label=f"estimate ({result.method})")
    if result.stream.has_truth:
        tru = np.array([r["tip_position"] for r in result.stream.truth if r is not None])
        ax.plot(*tru.T, color="tab:green", lw=1, alpha=0.8, label="ground truth")
    if result.reference is not None:
        ax.plot(*result.reference.T, "k--", lw=1.2, label="reference centreline")
    ev = result.evaluation
    title = f"{result.method}: tracking error {_mm(ev.mean_tracking_error_m)}"
    if ev.mean_error_m is not None:
        title += f", position error {_mm(ev.mean_error_m)} mean"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    _equal_axes(ax, np.vstack([est] + ([result.reference] if result.reference is not None else [])))
    ax.legend(fontsize=8, loc="upper left")
    return save_figure(fig, path, dpi=dpi)


def _mm(v: float | None) -> str:
    return "n/a" if v is None else f"{v * 1e3:.1f} mm"


def _equal_axes(ax: Any, pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)


__all__ = [
    "CSV_COLUMNS",
    "CSV_REQUIRED",
    "Evaluation",
    "LocalizationResult",
    "Stream",
    "evaluate",
    "localize",
    "plot_localization",
    "read_csv_stream",
    "read_stream",
    "write_csv_stream",
]

