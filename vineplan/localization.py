"""Where the tip is: dead reckoning as in the paper, and map matching on a known network.

Both estimators take one :class:`vineplan.port.Telemetry` per :meth:`update` (bounded work
per sample) and return an :class:`Estimate`; :func:`run` feeds them a recorded stream.

Odometry. The base encoder counts the body material released from the spool; the body
is a tube everting at its tip, so each metre released lengthens it, and advances the tip,
by half a metre (``advance_ratio = 0.5``, paper Sec. V-B; :data:`ADVANCE_RATIO`). The
tip's step is ``dL_k = advance_ratio * (released_k - released_(k-1))`` from
``Telemetry.released_length_m`` (or ``encoder_count * metres_per_count``).

Orientation. The tip heading is the IMU's forward axis in the world, ``R(q) @ (0, 1, 0)``
(vineplan.port's frame convention), from the BNO055's fused quaternion, or, with
``orientation="ahrs"``, from a Madgwick filter (the ``ahrs`` package) fusing the raw
gyroscope, accelerometer (``ImuSample.acceleration``) and magnetometer, started from the
first sample's accelerometer and magnetometer and turned about z onto the fused
quaternion's yaw at that sample. Frames: ``frame="world"`` keeps the world frame
(``anchor_heading`` optionally turns the yaw so the first heading points along a known
direction, e.g. the entry pipe, cancelling the magnetometer's constant heading bias);
``frame="initial"`` is the paper's initial pose frame: origin at the start, z up
(against gravity), y the horizontal direction of the first heading, x = y cross z.

Dead reckoning (paper Fig. 3d): ``P_k = P_(k-1) + dL_k * heading_k``.

Map matching (:class:`MapMatcher`): a particle filter over (directed pipe, arc in it,
odometry scale). Each particle advances by its own scale times dL, chooses a pipe at a
node (the planned route's next pipe with probability ``1 - off_route_probability``), and
is weighted by how well its pipe's direction explains the measured heading (a von
Mises-Fisher likelihood of width ``heading_sigma_deg``). Junctions are where headings
change, so corners pin the arc length and the right branch wins within a few samples.
When no particle explains the heading for ``lost_samples`` samples (a wrong initial pipe,
an encoder slip) the filter re-seeds half its particles on segments whose direction
matches the heading, near the current estimate. See docs/localization.md.

>>> from vineplan.network import load_network
>>> from vineplan.synthetic import SensorNoise, synthetic_stream
>>> net = load_network("lab3d")
>>> s = synthetic_stream(net, noise=SensorNoise.none(), speed_m_s=0.1, tip_chord_m=0.0)
>>> dr = DeadReckoning(frozen_samples=None)
>>> est = [dr.update(tm) for tm in s.telemetry]
>>> np.allclose(est[-1].position, s.truth[-1]["tip_position"], atol=1e-6)
True
>>> mm = MapMatcher(net, seed=1, frozen_samples=None, tip_chord_m=0.0)
>>> e = [mm.update(tm) for tm in s.telemetry][-1]
>>> e.pipe, e.confidence > 0.9
('P6', True)
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vineplan import port as P
from vineplan.errors import InvalidInputError
from vineplan.network.model import PipeNetwork
from vineplan.route_geometry import default_route, route_start
from vineplan.tolerances import tol

#: the tip advances half the released body length (eversion of a doubled tube; paper Sec. V-B)
ADVANCE_RATIO = 0.5
#: length of the tip section carrying the IMU, m, for ``tip_chord_m``: from the distal
#: soft joint to the tip, r_eff = h + L2 + r = 88.3 mm (paper Sec. VI-A); the section
#: spans a corner over that length, so its heading is the chord of the path there
TIP_CHORD_M = 0.0883
METHODS = ("dead-reckoning", "map")


class Flag(str, enum.Enum):
    """What an estimate warns about."""

    IMU_MISSING = "imu_missing"      # no IMU sample, a non-finite one, or Fault.IMU_STALE
    IMU_FROZEN = "imu_frozen"        # every IMU number repeated bit for bit for N samples
    ENCODER_FAULT = "encoder_fault"  # non-finite length, a jump, or Fault.ENCODER_FAULT
    ENCODER_SLIP = "encoder_slip"    # the map's evidence moved the arc away from odometry
    LOST = "lost"                    # map matching: no hypothesis explains the heading
    OFF_ROUTE = "off_route"          # map matching: the tip is in a pipe not on the route


@dataclass(frozen=True)
class Estimate:
    """The tip at time ``t`` (port clock, s).

    ``position`` (3,) m and ``heading`` (3,) unit, in the estimator's frame (world, or
    the initial pose frame); ``heading`` is the IMU's. ``arc_m`` is the tip's arc
    travelled from the start, m. Map matching only (else None): ``pipe`` the most likely
    pipe, ``confidence`` its probability 0..1, ``to_node`` the node the tip moves
    towards, ``remaining_m`` the centreline distance to it, m, ``pipe_arc_m`` the
    distance from the node it entered by, m. ``flags``: see :class:`Flag`.
    """

    t: float
    position: np.ndarray
    heading: np.ndarray
    arc_m: float
    pipe: str | None = None
    confidence: float | None = None
    to_node: str | None = None
    remaining_m: float | None = None
    pipe_arc_m: float | None = None
    flags: frozenset[Flag] = field(default_factory=frozenset)


def quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation of the unit quaternion ``q`` (w, x, y, z) (normalised here)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > tol.length:
        raise InvalidInputError("orientation", tuple(q), "a unit quaternion (w, x, y, z)")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _azimuth(v: np.ndarray) -> float | None:
    """Angle of the horizontal projection of ``v`` from world +x, rad (None if vertical)."""
    if math.hypot(v[0], v[1]) < 1e-6:
        return None
    return math.atan2(v[1], v[0])


class _SensorFront:
    """Turns telemetry into (tip step dL, orientation {imu} -> output frame, flags): the one
    implementation of odometry, orientation, frames and sensor checks both estimators use."""

    def __init__(self, *, frame: str, orientation: str, anchor_heading: Any,
                 advance_ratio: float, metres_per_count: float | None,
                 frozen_samples: int | None, max_step_m: float, ahrs_gain: float,
                 pitch_offset: float = 0.0):
        if frame not in ("world", "initial"):
            raise InvalidInputError("frame", frame, "'world' or 'initial'")
        if orientation not in ("fused", "ahrs"):
            raise InvalidInputError("orientation", orientation, "'fused' or 'ahrs'")
        if not (math.isfinite(advance_ratio) and advance_ratio > 0):
            raise InvalidInputError("advance_ratio", advance_ratio, "a ratio > 0 (0.5: paper)")
        if metres_per_count is not None and not (metres_per_count > 0):
            raise InvalidInputError("metres_per_count", metres_per_count, "metres > 0, or None")
        if frozen_samples is not None and not (isinstance(frozen_samples, int) and frozen_samples > 0):
            raise InvalidInputError("frozen_samples", frozen_samples, "an integer > 0, or None")
        self.frame, self.orientation = frame, orientation
        self.anchor: np.ndarray | None = None
        if anchor_heading is not None:
            a = np.asarray(anchor_heading, dtype=float)
            if a.shape != (3,) or not np.isfinite(a).all() or _azimuth(a) is None:
                raise InvalidInputError("anchor_heading", anchor_heading,
                                        "a (3,) non-vertical direction, world frame")
            self.anchor = a
        self.advance_ratio = float(advance_ratio)
        self.metres_per_count = metres_per_count
        self.frozen_samples = frozen_samples
        self.max_step_m = float(max_step_m)
        self.ahrs_gain = float(ahrs_gain)
        # the body's axis in {imu}: the tip section droops by ``pitch_offset`` below it
        c, s_ = math.cos(pitch_offset), math.sin(pitch_offset)
        self.mount = np.array([[1.0, 0.0, 0.0], [0.0, c, -s_], [0.0, s_, c]])
        self.length: float | None = None
        self.rotation: np.ndarray | None = None    # output-frame rotation of the last good sample
        self.correction = np.eye(3)                # output frame <- IMU's world
        self.last_imu: P.ImuSample | None = None
        self.repeats = 0
        self.t_prev: float | None = None
        self._ahrs: Any = None
        self._q_ahrs: np.ndarray | None = None
        self._ahrs_align = np.eye(3)

    def _length(self, tm: P.Telemetry) -> float:
        if self.metres_per_count is not None:
            return tm.encoder_count * self.metres_per_count
        return tm.released_length_m

    def _imu_rotation(self, imu: P.ImuSample, t: float) -> np.ndarray:
        fused = quaternion_matrix(imu.orientation)
        if self.orientation == "fused":
            return fused
        if imu.acceleration is None:
            raise InvalidInputError("imu.acceleration", None, "the raw accelerometer "
                                    "(gravity included) for orientation='ahrs'; this stream "
                                    "has only the fused quaternion: use orientation='fused'")
        from ahrs.common.orientation import q2R
        from ahrs.filters import Madgwick

        gyr = np.asarray(imu.angular_rate, dtype=float)
        acc = np.asarray(imu.acceleration, dtype=float)
        mag = np.asarray(imu.magnetic_field, dtype=float) * 1e6  # ahrs works in uT
        if self._ahrs is None:
            # start from the accelerometer and magnetometer alone, in the filter's own
            # frame (x magnetic north, z up), and turn that frame about z onto the world
            # of the fused quaternion (its yaw at the first sample)
            self._ahrs = Madgwick(gain=self.ahrs_gain)
            up = acc / np.linalg.norm(acc)
            north = mag - (mag @ up) * up
            north /= np.linalg.norm(north)
            r0 = np.vstack((north, np.cross(up, north), up))
            self._q_ahrs = _q_from_matrix(r0)
            a_fused, a_ahrs = _azimuth(fused[:, 1]), _azimuth(r0[:, 1])
            if a_fused is not None and a_ahrs is not None:
                self._ahrs_align = _rot_z(a_fused - a_ahrs)
        else:
            dt = max(t - (self.t_prev if self.t_prev is not None else t), 1e-4)
            self._q_ahrs = self._ahrs.updateMARG(self._q_ahrs, gyr=gyr, acc=acc, mag=mag, dt=dt)
        return self._ahrs_align @ np.asarray(q2R(self._q_ahrs))

    def step(self, tm: P.Telemetry) -> tuple[float, np.ndarray, set[Flag], bool]:
        """(dL, rotation, flags, heading_fresh) for one sample."""
        if not math.isfinite(tm.t):
            raise InvalidInputError("telemetry.t", tm.t, "a finite time, s")
        flags: set[Flag] = set()
        length = self._length(tm)
        dl = 0.0
        if not math.isfinite(length) or P.Fault.ENCODER_FAULT in tm.faults:
            flags.add(Flag.ENCODER_FAULT)
        elif self.length is None:
            self.length = length
        else:
            dl = self.advance_ratio * (length - self.length)
            if abs(dl) > self.max_step_m:
                flags.add(Flag.ENCODER_FAULT)  # a jump no body grows in one sample
                dl = 0.0
            self.length = length
        imu = tm.imu
        fresh = False
        if imu is None or not _finite_imu(imu) or P.Fault.IMU_STALE in tm.faults:
            flags.add(Flag.IMU_MISSING)
        else:
            if self.last_imu is not None and imu == self.last_imu:
                self.repeats += 1
            else:
                self.repeats = 0
            self.last_imu = imu
            if self.frozen_samples is not None and self.repeats >= self.frozen_samples:
                flags.add(Flag.IMU_FROZEN)
            else:
                raw = self._imu_rotation(imu, tm.t)
                if self.rotation is None:
                    self._set_frame(raw)
                self.rotation = self.correction @ raw @ self.mount
                fresh = True
        self.t_prev = tm.t
        if self.rotation is None:
            flags.add(Flag.IMU_MISSING)
            return dl, np.eye(3), flags, False
        return dl, self.rotation, flags, fresh

    def _set_frame(self, first: np.ndarray) -> None:
        az = _azimuth(first[:, 1])
        if self.frame == "initial":
            target = math.pi / 2
        elif self.anchor is not None:
            target = _azimuth(self.anchor)
        else:
            return
        if az is None:
            raise InvalidInputError("first heading", first[:, 1].tolist(),
                                    "a non-vertical tip at the start to fix the frame's yaw")
        self.correction = _rot_z(target - az)


def _finite_imu(imu: P.ImuSample) -> bool:
    """Every number finite (a sum is NaN or infinite if any term is; faster than a loop)."""
    total = (sum(imu.orientation) + sum(imu.angular_rate) + sum(imu.linear_acceleration)
             + sum(imu.magnetic_field) + (sum(imu.acceleration) if imu.acceleration else 0.0))
    return math.isfinite(total)


def _angle(name: str, degrees: float) -> float:
    """Radians of an edge value in degrees, which must be finite and within +-90."""
    if not (isinstance(degrees, (int, float)) and math.isfinite(degrees) and abs(degrees) < 90):
        raise InvalidInputError(name, degrees, "degrees in (-90, 90)")
    return math.radians(degrees)


def _q_from_matrix(r: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return np.array([w, x, y, z])


class DeadReckoning:
    """The paper's dead reckoning: ``P_k = P_(k-1) + dL_k * heading_k``.

    ``origin`` (3,) m: the start position in the output frame (ignored for
    ``frame="initial"``, whose origin is the start). ``frozen_samples``: flag IMU_FROZEN
    after this many bit-identical IMU samples (a real BNO055 always shows noise in its
    last bits; None for noise-free simulated streams); a frozen or missing IMU holds the
    last heading. ``max_step_m``: a larger tip step in one sample is an encoder fault.
    ``pitch_offset_deg``: the tip section carrying the IMU droops this far below the
    body's axis (a rotation about {imu} x; the simulator's passive tip droops about
    6.6 deg): the heading used is the body's. Other options: module docstring.
    """

    method = "dead-reckoning"

    def __init__(self, *, origin: Sequence[float] = (0.0, 0.0, 0.0), frame: str = "world",
                 orientation: str = "fused", anchor_heading: Sequence[float] | None = None,
                 advance_ratio: float = ADVANCE_RATIO, metres_per_count: float | None = None,
                 frozen_samples: int | None = 10, max_step_m: float = 0.05,
                 ahrs_gain: float = 0.033, pitch_offset_deg: float = 0.0):
        o = np.asarray(origin, dtype=float)
        if o.shape != (3,) or not np.isfinite(o).all():
            raise InvalidInputError("origin", origin, "3 finite numbers, m")
        self.front = _SensorFront(frame=frame, orientation=orientation,
                                  anchor_heading=anchor_heading, advance_ratio=advance_ratio,
                                  metres_per_count=metres_per_count, frozen_samples=frozen_samples,
                                  max_step_m=max_step_m, ahrs_gain=ahrs_gain,
                                  pitch_offset=_angle("pitch_offset_deg", pitch_offset_deg))
        self.position = np.zeros(3) if frame == "initial" else o.copy()
        self.arc = 0.0

    def update(self, tm: P.Telemetry) -> Estimate:
        """Advance by one sample and return the estimate."""
        dl, rot, flags, _ = self.front.step(tm)
        heading = rot[:, 1].copy()
        self.position = self.position + dl * heading
        self.arc += dl
        return Estimate(tm.t, self.position.copy(), heading, self.arc, flags=frozenset(flags))


@dataclass(frozen=True)
class _Table:
    """Directed pipes (state 2i: pipe i start -> end, 2i + 1 reverse) as flat segments.

    Segment j runs from ``seg_a[j]`` along ``seg_dir[j]`` for ``seg_len[j]``; it covers
    arc ``seg_lo[j] .. seg_lo[j] + seg_len[j]`` of its state, whose segments are
    ``first[d] .. last[d]``; ``seg_g`` is ``seg_lo`` plus its state's ``base`` (the states
    laid end to end), nondecreasing, for one vectorised search. ``length[d]`` m; ``node_to[d]`` node index; successors of d
    are ``succ[soff[d]:soff[d+1]]``.
    """

    seg_a: np.ndarray
    seg_dir: np.ndarray
    seg_lo: np.ndarray
    seg_len: np.ndarray
    seg_state: np.ndarray
    seg_g: np.ndarray
    base: np.ndarray
    first: np.ndarray
    last: np.ndarray
    length: np.ndarray
    node_from: np.ndarray
    node_to: np.ndarray
    succ: np.ndarray
    soff: np.ndarray


def _table(network: PipeNetwork) -> _Table:
    arr = network.arrays
    points, off = arr.centrelines()
    seg_a, seg_dir, seg_len, seg_lo, seg_state = [], [], [], [], []
    first, last, length, nfrom, nto = [], [], [], [], []
    for i in range(len(arr.pipe_ids)):
        line = points[off[i]:off[i + 1]]
        for rev in (False, True):
            pts = line[::-1] if rev else line
            d = np.diff(pts, axis=0)
            n = np.linalg.norm(d, axis=1)
            keep = n > tol.length
            first.append(len(seg_len))
            lo = 0.0
            for a, dv, ln in zip(pts[:-1][keep], d[keep], n[keep]):
                seg_a.append(a)
                seg_dir.append(dv / ln)
                seg_len.append(ln)
                seg_lo.append(lo)
                seg_state.append(2 * i + rev)
                lo += ln
            if not keep.any():  # a fitting drawn as a point: one zero-length segment
                seg_a.append(pts[0])
                seg_dir.append(np.zeros(3))
                seg_len.append(0.0)
                seg_lo.append(0.0)
                seg_state.append(2 * i + rev)
            last.append(len(seg_len) - 1)
            length.append(lo)
            a_node, b_node = (arr.end[i], arr.start[i]) if rev else (arr.start[i], arr.end[i])
            nfrom.append(a_node)
            nto.append(b_node)
    nto_a, nfrom_a = np.array(nto), np.array(nfrom)
    succ, soff = [], [0]
    for d in range(len(nto)):
        node = nto_a[d]
        pipes = arr.adjacency[arr.adjacency_offsets[node]:arr.adjacency_offsets[node + 1]]
        nxt = [2 * p + (0 if arr.start[p] == node else 1) for p in pipes if p != d // 2]
        succ.extend(nxt)
        soff.append(len(succ))
    seg_lo_a, state_a, length_a = np.array(seg_lo), np.array(seg_state, dtype=np.intp), np.array(length)
    base = np.concatenate(([0.0], np.cumsum(length_a)[:-1]))
    return _Table(np.array(seg_a).reshape(-1, 3), np.array(seg_dir).reshape(-1, 3),
                  seg_lo_a, np.array(seg_len), state_a, base[state_a] + seg_lo_a, base,
                  np.array(first, dtype=np.intp), np.array(last, dtype=np.intp),
                  np.array(length), nfrom_a, nto_a, np.array(succ, dtype=np.intp),
                  np.array(soff, dtype=np.intp))


def _chord_directions(tb: _Table, chord: float) -> np.ndarray:
    """(S, 3) the expected IMU heading on each segment: the chord of its state's polyline
    over ``chord`` m ending at the segment's middle (the segment's own direction where the
    chord would reach back past the state's start: the corner blend covers that)."""
    out = tb.seg_dir.copy()
    for d in range(len(tb.length)):
        lo, hi = int(tb.first[d]), int(tb.last[d])
        if lo == hi:
            continue
        a, u, ln, s0 = tb.seg_a[lo:hi + 1], tb.seg_dir[lo:hi + 1], tb.seg_len[lo:hi + 1], tb.seg_lo[lo:hi + 1]
        mid = s0 + ln / 2
        for k in np.flatnonzero(mid >= chord):
            back = mid[k] - chord
            j = max(int(np.searchsorted(s0, back, side="right")) - 1, 0)
            v = (a[k] + ln[k] / 2 * u[k]) - (a[j] + (back - s0[j]) * u[j])
            out[lo + k] = v / max(np.linalg.norm(v), 1e-12)
    return out


class MapMatcher:
    """Map-aided tip estimate on a known network (particle filter; module docstring).

    ``route``: the planned pipe ids (None: the network's single chain if it is one,
    else no preference at junctions); ``start``: the node the tip starts at (default
    the route's start); ``initial_pipe``: the pipe the tip is believed in at the start
    (default the route's first pipe; wrong beliefs are recovered from);
    ``n_particles`` fixed, so each update costs the same; ``seed`` fixes the random
    stream. ``heading_sigma_deg``: spread of the measured heading about the pipe's
    direction (IMU error and the tip's play in the pipe); ``scale_sigma``: prior spread
    of the odometry scale (relative); ``walk_m_per_sqrt_m``: arc random walk per square
    root of metre travelled; ``slip_tolerance_m``: flag ENCODER_SLIP (for ``slip_hold_m``
    of travel) when the map's arc moves away from the odometry's by more than this plus
    3 ``scale_sigma`` of the travel since the last check (checked while the particles'
    arcs agree within the tolerance, after the first ``slip_window_m`` of travel, where
    the initial belief settles). ``dead_end_sigma_m``: a particle whose odometry pushes
    it this far past a dead end has lost most of its weight (a real tip there stops and
    the body buckles; the estimate stays at the end). ``tip_chord_m``: within this
    length after a node the expected heading is the chord across the corner (the rigid
    tip section carrying the IMU spans it; 0: the pipe's direction at once);
    ``outlier_probability``: the chance a heading sample is unrelated to the pipe
    (heavier tails for a tip that wobbles or a sensor that glitches). Sensor
    options as :class:`DeadReckoning` (always in the world frame).
    """

    method = "map"

    def __init__(self, network: PipeNetwork, route: Sequence[str] | None = None, *,
                 seed: int = 0, start: str | None = None, initial_pipe: str | None = None,
                 n_particles: int = 256, heading_sigma_deg: float = 6.0,
                 scale_sigma: float = 0.03, walk_m_per_sqrt_m: float = 0.005,
                 off_route_probability: float = 0.05, lost_samples: int = 3,
                 slip_tolerance_m: float = 0.02, slip_window_m: float = 0.1,
                 slip_hold_m: float = 0.01,
                 orientation: str = "fused", anchor_heading: Sequence[float] | None = None,
                 advance_ratio: float = ADVANCE_RATIO, metres_per_count: float | None = None,
                 frozen_samples: int | None = 10, max_step_m: float = 0.05,
                 ahrs_gain: float = 0.033, dead_end_sigma_m: float = 0.01,
                 tip_chord_m: float = 0.0, outlier_probability: float = 0.0,
                 pitch_offset_deg: float = 0.0):
        if not (isinstance(n_particles, int) and n_particles >= 8):
            raise InvalidInputError("n_particles", n_particles, "an integer >= 8")
        if not (0 < heading_sigma_deg < 90):
            raise InvalidInputError("heading_sigma_deg", heading_sigma_deg, "degrees in (0, 90)")
        if not (0 <= off_route_probability < 1):
            raise InvalidInputError("off_route_probability", off_route_probability, "in [0, 1)")
        self.network = network
        self.front = _SensorFront(frame="world", orientation=orientation,
                                  anchor_heading=anchor_heading, advance_ratio=advance_ratio,
                                  metres_per_count=metres_per_count, frozen_samples=frozen_samples,
                                  max_step_m=max_step_m, ahrs_gain=ahrs_gain,
                                  pitch_offset=_angle("pitch_offset_deg", pitch_offset_deg))
        self.rng = np.random.default_rng(seed)
        self.table = _table(network)
        self.n = n_particles
        sigma = math.radians(heading_sigma_deg)
        self.kappa = 1.0 / sigma ** 2
        self.lost_lik = math.exp(-self.kappa * (1.0 - math.cos(3.0 * sigma)))
        self.scale_sigma, self.walk = float(scale_sigma), float(walk_m_per_sqrt_m)
        self.dead_end_sigma = float(dead_end_sigma_m)
        if not (0.0 <= tip_chord_m < 1.0):
            raise InvalidInputError("tip_chord_m", tip_chord_m, "a length in [0, 1) m")
        if not (0.0 <= outlier_probability < 1.0):
            raise InvalidInputError("outlier_probability", outlier_probability, "in [0, 1)")
        self.chord, self.outlier = float(tip_chord_m), float(outlier_probability)
        self._dir = self.table.seg_dir if self.chord == 0 else _chord_directions(self.table,
                                                                                self.chord)
        self.lost_samples, self.slip_tol = int(lost_samples), float(slip_tolerance_m)
        self.slip_window, self.slip_hold = float(slip_window_m), float(slip_hold_m)
        arr = network.arrays
        try:
            route = tuple(route) if route is not None else default_route(network, start)
        except InvalidInputError:
            route = ()
        self.route = route
        for pid in route:
            network.pipe_index(pid)
        self.on_route = np.zeros(len(arr.pipe_ids), dtype=bool)
        self.on_route[[network.pipe_index(p) for p in route]] = True
        start = start if start is not None else (route_start(network, route) if route else None)
        if start is None:
            raise InvalidInputError("start", None, "a start node (the network has no single route)")
        s_node = network.node_index(start)
        # transition probabilities at nodes, route-aware
        self._choices = self._transition_choices(route, s_node, off_route_probability)
        if initial_pipe is None:
            initial_pipe = route[0] if route else network.pipes_at(start)[0]
        i = network.pipe_index(initial_pipe)
        d0 = 2 * i + (0 if arr.start[i] == s_node or arr.end[i] != s_node else 1)
        self.state = np.full(self.n, d0, dtype=np.intp)
        self.prev = np.full(self.n, -1, dtype=np.intp)   # the state before (-1: none)
        self.s = np.abs(self.rng.normal(0.0, 0.002, self.n))
        self.scale = 1.0 + self.rng.normal(0.0, self.scale_sigma, self.n)
        self.travel = self.s + np.nan_to_num(self.route_base[d0])
        self.w = np.full(self.n, 1.0 / self.n)
        self.w = np.full(self.n, 1.0 / self.n)
        self.odometry_arc = 0.0
        self.bad = 0
        self._lost_at = 0.0
        self._gap_ref: float | None = None
        self._ref_arc = 0.0
        self._slip_until = -1.0
        self.estimate: Estimate | None = None
        self._pipe_ids, self._node_ids = arr.pipe_ids, arr.node_ids
        self._partner = np.arange(len(self.table.length)) ^ 1
        self._open = np.diff(self.table.soff) > 0     # states with a way on at their end
        self._dead_ends = not self._open.all()
        self._straight = bool(np.array_equal(self.table.first, self.table.last))
        self._block = np.zeros((0, self.n))
        self._block_i = 0

    def _transition_choices(self, route: tuple[str, ...], s_node: int,
                            p_off: float) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        tb, net = self.table, self.network
        arr = net.arrays
        route_next: dict[int, int] = {}
        node = s_node
        directed = []
        for pid in route:
            i = net.pipe_index(pid)
            d = 2 * i + (0 if arr.start[i] == node else 1)
            directed.append(d)
            node = int(tb.node_to[d])
        # arc along the route at the start of each of its directed pipes (NaN: off route)
        self.route_base = np.full(len(tb.length), np.nan)
        self.route_base[directed] = np.concatenate(([0.0], np.cumsum(tb.length[directed])[:-1])) \
            if directed else []
        for a, b in itertools.pairwise(directed):
            route_next[a] = b
        choices = {}
        for d in range(len(tb.length)):
            nxt = tb.succ[tb.soff[d]:tb.soff[d + 1]]
            if not len(nxt):
                continue
            if d in route_next and route_next[d] in nxt and len(nxt) > 1:
                p = np.full(len(nxt), p_off / (len(nxt) - 1))
                p[nxt == route_next[d]] = 1.0 - p_off
            else:
                p = np.full(len(nxt), 1.0 / len(nxt))
            choices[d] = (nxt, np.cumsum(p))
        return choices

    # --- the filter -----------------------------------------------------------------
    def _advance(self, dl: float) -> None:
        if dl == 0.0:
            return
        step = self.scale * dl
        if self.walk > 0:
            step += (self.walk * math.sqrt(abs(dl))) * self._normal()
        self.s += step
        self.travel += step
        tb = self.table
        for _ in range(8):  # pipes shorter than one step are crossed in turn
            over = self.s > tb.length[self.state]
            if not over.any():
                break
            over &= self._open[self.state]
            if not over.any():
                break
            for d in np.unique(self.state[over]):
                idx = np.flatnonzero(over & (self.state == d))
                choice = self._choices.get(int(d))
                nxt, cum = choice
                pick = np.searchsorted(cum, self.rng.random(len(idx)) * cum[-1], side="right")
                self.s[idx] -= tb.length[d]
                self.prev[idx] = d
                self.state[idx] = nxt[np.minimum(pick, len(nxt) - 1)]
        np.maximum(self.s, 0.0, out=self.s)

    def _likelihood(self, seg: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """(n,) likelihood of ``heading`` for each particle: von Mises-Fisher about the
        expected direction, mixed with ``outlier_probability`` of anything.

        The expected direction is the particle's segment's, except within ``tip_chord_m``
        after a node, where the IMU's rigid tip section still spans the corner: the chord
        from the point ``tip_chord_m`` back along the particle's path to the tip. Per
        segment and gathered when the network has fewer segments than 4n.
        """
        tb = self.table
        if len(tb.seg_len) <= 4 * self.n:
            cos = (self._dir @ heading)[seg]
        else:
            cos = self._dir[seg] @ heading
        chord = self.chord
        if chord > 0:
            inside = np.flatnonzero((self.s < chord) & (self.prev >= 0))
            if len(inside):
                sc = np.maximum(self.s[inside], 0.0)
                back = tb.seg_dir[tb.last[self.prev[inside]]]
                u = tb.seg_dir[seg[inside]] * sc[:, None] + back * (chord - sc)[:, None]
                u /= np.maximum(np.linalg.norm(u, axis=1), 1e-12)[:, None]
                cos[inside] = u @ heading
        vmf = np.exp(np.maximum(self.kappa * (cos - 1.0), -50.0))
        return vmf if self.outlier == 0 else (1.0 - self.outlier) * vmf + self.outlier

    def _normal(self) -> np.ndarray:
        """(n,) standard normal draws, from blocks drawn ahead (one draw per 64 samples)."""
        if self._block_i >= len(self._block):
            self._block = self.rng.standard_normal((64, self.n))
            self._block_i = 0
        self._block_i += 1
        return self._block[self._block_i - 1]

    def _segments(self) -> np.ndarray:
        """Segment index of each particle (its state's segment holding its arc)."""
        tb = self.table
        if self._straight:
            return tb.first[self.state]
        j = np.searchsorted(tb.seg_g, tb.base[self.state] + self.s, side="right") - 1
        return np.clip(j, tb.first[self.state], tb.last[self.state])

    def _reseed(self, heading: np.ndarray, centre: np.ndarray, radius: float) -> None:
        """Half the particles onto segments whose direction explains ``heading``."""
        tb = self.table
        cosang = tb.seg_dir @ heading
        like = np.exp(self.kappa * (cosang - 1.0))
        a, d, ln = tb.seg_a, tb.seg_dir, np.maximum(tb.seg_len, tol.length)
        f = np.clip(np.einsum("ij,ij->i", centre - a, d) / ln, 0.0, 1.0)
        near = a + f[:, None] * d * ln[:, None]
        dist2 = np.einsum("ij,ij->i", near - centre, near - centre)
        # segments whose direction explains the heading (within about 3 sigma), the near
        # ones preferred, the far ones kept possible (a wrong belief may be far off)
        prior = np.where(like >= self.lost_lik, like, 0.0) * (
            np.exp(-dist2 / (2.0 * radius ** 2)) + 1e-3)
        if not prior.sum() > 0:
            return
        m = self.n // 2
        k = self.rng.choice(self.n, m, replace=False)
        seg = self.rng.choice(len(prior), m, p=prior / prior.sum())
        # half near the closest point to the estimate, half just past the segment's start
        # (a lost filter has most often missed a corner: the tip has just turned)
        u = np.where(self.rng.random(m) < 0.5, f[seg] + self.rng.normal(0.0, radius, m) / ln[seg],
                     np.abs(self.rng.normal(0.0, radius, m)) / ln[seg])
        u = np.clip(u, 0.0, 1.0)
        self.state[k] = tb.seg_state[seg]
        self.prev[k] = -1
        self.s[k] = tb.seg_lo[seg] + u * tb.seg_len[seg]
        # arc from the start: along the route where the new place is on it, else the old
        # arc plus the signed distance from the old estimate to the new place
        old = self.estimate.arc_m if self.estimate is not None else 0.0
        gap = tb.seg_a[seg] + (self.s[k] - tb.seg_lo[seg])[:, None] * tb.seg_dir[seg] - centre
        sign = np.where(gap @ heading < 0.0, -1.0, 1.0)
        on = self.route_base[self.state[k]]
        self.travel[k] = np.where(np.isfinite(on), on + self.s[k],
                                  old + sign * np.linalg.norm(gap, axis=1))

    def update(self, tm: P.Telemetry) -> Estimate:
        """Advance by one sample and return the estimate (bounded work: n_particles)."""
        dl, rot, flags, fresh = self.front.step(tm)
        heading = rot[:, 1].copy()
        self.odometry_arc += dl
        self._advance(dl)
        tb = self.table
        seg = self._segments()
        if fresh:
            lik = self._likelihood(seg, heading)
            predictive = float(self.w @ lik)  # p(heading | past), the weights normalised
            # a particle pushed past a dead end claims the tip grows into the wall
            if self._dead_ends:
                push = self.s - tb.length[self.state]
                if (push > 0).any():
                    np.maximum(push, 0.0, out=push)
                    lik = lik * np.exp(-0.5 * (push / self.dead_end_sigma) ** 2)
            explained = (predictive - self.outlier) / (1.0 - self.outlier)  # the vMF part
            self.bad = self.bad + 1 if explained < self.lost_lik else 0
            if self.bad >= self.lost_samples:
                flags.add(Flag.LOST)
                centre = self.estimate.position if self.estimate is not None else tb.seg_a[0]
                moved = max(self.odometry_arc - self._lost_at, 0.0)
                self._reseed(heading, centre, 0.02 + moved)
                seg = self._segments()
                self.w = self._likelihood(seg, heading)
                self.bad = 0
            else:
                if self.bad == 0:
                    self._lost_at = self.odometry_arc
                self.w = self.w * lik
            self.w /= self.w.sum()
        w = self.w
        est = self._estimate(tm.t, w, seg, heading, flags, dl)
        if 1.0 / (w @ w) < self.n / 2:
            self._resample(w)
        self.estimate = est
        return est

    def _resample(self, w: np.ndarray) -> None:
        """Systematic resampling, with a little jitter on the odometry scale."""
        pos = (self.rng.random() + np.arange(self.n)) / self.n
        idx = np.minimum(np.searchsorted(np.cumsum(w), pos), self.n - 1)
        self.state, self.s, self.travel = self.state[idx], self.s[idx], self.travel[idx]
        self.prev = self.prev[idx]
        self.scale = self.scale[idx] + self.rng.normal(0.0, 0.1 * self.scale_sigma, self.n)
        self.w = np.full(self.n, 1.0 / self.n)

    def _estimate(self, t: float, w: np.ndarray, seg: np.ndarray, heading: np.ndarray,
                  flags: set[Flag], dl: float) -> Estimate:
        tb = self.table
        n_states = len(tb.length)
        if n_states <= 8 * self.n:
            states, inv = None, self.state
            mass_state = np.bincount(self.state, weights=w, minlength=n_states)
        else:  # a big network: count only the states particles are in (bounded by n)
            states, inv = np.unique(self.state, return_inverse=True)
            mass_state = np.bincount(inv, weights=w)
        pair = mass_state + mass_state[self._partner] if states is None else None
        if pair is not None:
            k = int(np.argmax(pair))              # a state of the most likely pipe
            k = k if mass_state[k] >= mass_state[k ^ 1] else k ^ 1
            d, mass = k, float(pair[k])
            sel = None
        else:
            pipe_of = states >> 1
            pm = np.bincount(np.searchsorted(np.unique(pipe_of), pipe_of), weights=mass_state)
            best = np.unique(pipe_of)[int(np.argmax(pm))]
            cand = np.flatnonzero(pipe_of == best)
            k = int(cand[np.argmax(mass_state[cand])])
            d, mass = int(states[k]), float(pm.max())
            sel = (self.state >> 1) == best
        single = mass_state[d] >= 1.0 - 1e-9 if states is None else False
        if single:  # (almost) all the weight in one state: no selection needed
            ws, sg, st, ss, travel = w, seg, self.state, self.s, self.travel
        else:
            if sel is None:
                sel = (self.state >> 1) == (d >> 1)
            ws = w[sel]
            ws = ws / ws.sum()
            sg, st, ss, travel = seg[sel], self.state[sel], self.s[sel], self.travel[sel]
        if self._dead_ends:
            ss = np.minimum(ss, tb.length[st])
        if single:  # one state: the point at the mean arc (the particles' mean point but
            # for the curvature times the arc variance, micrometres)
            s_mean = min(float(ws @ ss), float(tb.length[d]))
            lo, hi = int(tb.first[d]), int(tb.last[d])
            j = lo if lo == hi else lo + max(
                int(np.searchsorted(tb.seg_lo[lo:hi + 1], s_mean, side="right")) - 1, 0)
            position = tb.seg_a[j] + (s_mean - tb.seg_lo[j]) * tb.seg_dir[j]
        else:
            position = ws @ (tb.seg_a[sg] + (ss - tb.seg_lo[sg])[:, None] * tb.seg_dir[sg])
            in_d = st == d
            s_mean = float(np.dot(ws[in_d], ss[in_d]) / ws[in_d].sum())
        arc = float(ws @ travel)
        spread = math.sqrt(max(float(ws @ (travel - arc) ** 2), 0.0))
        # odometry check: when the cloud is tight, the gap between the map's arc and the
        # odometry's may drift by the scale error, more is a slip (after the first
        # slip_window of travel: before, the initial belief settles)
        gap = arc - self.odometry_arc
        if spread < self.slip_tol and self.odometry_arc > self.slip_window:
            if self._gap_ref is not None:
                allowed = self.slip_tol + 3.0 * self.scale_sigma * (self.odometry_arc - self._ref_arc)
                if abs(gap - self._gap_ref) > allowed:
                    self._slip_until = self.odometry_arc + self.slip_hold
            self._gap_ref, self._ref_arc = gap, self.odometry_arc
        if self.odometry_arc <= self._slip_until:
            flags.add(Flag.ENCODER_SLIP)
        pid = d >> 1
        if len(self.route) and not self.on_route[pid] and mass > 0.5:
            flags.add(Flag.OFF_ROUTE)
        return Estimate(t, position, heading, arc, pipe=self._pipe_ids[pid],
                        confidence=min(mass, 1.0), to_node=self._node_ids[int(tb.node_to[d])],
                        remaining_m=max(float(tb.length[d]) - s_mean, 0.0), pipe_arc_m=s_mean,
                        flags=frozenset(flags))


def make_estimator(method: str, network: PipeNetwork | None = None,
                   route: Sequence[str] | None = None, **options: Any) -> DeadReckoning | MapMatcher:
    """``"dead-reckoning"`` or ``"map"`` (which needs ``network``). With a network, the
    world frame is anchored at the route's start: the dead reckoning's ``origin`` is the
    start node, and both estimators' ``anchor_heading`` the first pipe's direction
    (options given explicitly win)."""
    if method not in METHODS:
        raise InvalidInputError("method", method, f"one of {', '.join(METHODS)}")
    if method == "map" and network is None:
        raise InvalidInputError("network", None, "a pipe network for method 'map'")
    if network is not None and options.get("frame", "world") == "world":
        from vineplan.route_geometry import route_path

        try:
            path = route_path(network, route, options.get("start"))
        except InvalidInputError:
            path = None  # no single route: no anchor
        if path is not None:
            if method == "dead-reckoning":
                options.setdefault("origin", path.points[0])
            options.setdefault("anchor_heading", path.heading_at(0.0))
    if method == "map":
        return MapMatcher(network, route, **options)
    options.pop("seed", None)
    options.pop("start", None)
    return DeadReckoning(**options)


def run(estimator: DeadReckoning | MapMatcher, telemetry: Iterable[P.Telemetry]) -> list[Estimate]:
    """Offline: one update per sample of a recorded stream, in order."""
    return [estimator.update(tm) for tm in telemetry]


__all__ = [
    "ADVANCE_RATIO",
    "METHODS",
    "TIP_CHORD_M",
    "DeadReckoning",
    "Estimate",
    "Flag",
    "MapMatcher",
    "make_estimator",
    "quaternion_matrix",
    "run",
]
