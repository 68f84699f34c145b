"""The known network as the map matcher sees it: directed pipes as flat segments, and the
heading the IMU's tip section expects on each.

:class:`SegmentTable` lays every pipe out twice (one state per direction) as straight
segments with their arcs, so a particle's (state, arc) finds its segment by one
vectorised search; :func:`segment_table` builds it, splitting each polyline where the
tip section's joint, ``chord`` m behind the tip, passes a vertex. :func:`chord_directions`
is the measurement model's expected heading on each segment (the rigid tip section
within its play of the lumen's chord, :func:`vineplan.tip_sensors.section_heading`);
:func:`pitched` and :func:`pitched_rows` raise directions in their vertical planes (the
droop). The filter itself: :mod:`vineplan.map_matching`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vineplan.network.model import PipeNetwork
from vineplan.tip_sensors import section_heading
from vineplan.tolerances import tol


@dataclass(frozen=True)
class SegmentTable:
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


def split_at_chord(pts: np.ndarray, chord: float) -> np.ndarray:
    """(k, 3) polyline ``pts`` with a vertex added where the tip is ``chord`` m past each
    vertex but the last (where the tip section's joint passes one: the expected heading
    is then the same over each piece)."""
    if chord <= 0 or len(pts) < 3:
        return pts
    n = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate(([0.0], np.cumsum(n)))
    extra = cum[:-1] + chord
    extra = extra[(extra > tol.length) & (extra < cum[-1] - tol.length)]
    if not len(extra):
        return pts
    arcs = np.union1d(cum, extra)
    return np.column_stack([np.interp(arcs, cum, pts[:, i]) for i in range(3)])


def segment_table(network: PipeNetwork, chord: float = 0.0) -> SegmentTable:
    """The directed pipes as segments; polylines split where the joint ``chord`` m behind
    the tip passes a vertex (:func:`split_at_chord`)."""
    arr = network.arrays
    points, off = arr.centrelines()
    seg_a, seg_dir, seg_len, seg_lo, seg_state = [], [], [], [], []
    first, last, length, nfrom, nto = [], [], [], [], []
    for i in range(len(arr.pipe_ids)):
        line = points[off[i]:off[i + 1]]
        for rev in (False, True):
            pts = split_at_chord(line[::-1] if rev else line, chord)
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
    return SegmentTable(np.array(seg_a).reshape(-1, 3), np.array(seg_dir).reshape(-1, 3),
                  seg_lo_a, np.array(seg_len), state_a, base[state_a] + seg_lo_a, base,
                  np.array(first, dtype=np.intp), np.array(last, dtype=np.intp),
                  np.array(length), nfrom_a, nto_a, np.array(succ, dtype=np.intp),
                  np.array(soff, dtype=np.intp))


def chord_directions(tb: SegmentTable, chord: float, play: np.ndarray) -> np.ndarray:
    """(S, 3) the expected heading of the body's tip section on each segment: held within
    its state's ``play`` (rad, per state) of the chord of its state's polyline over
    ``chord`` m ending at the segment's middle, as near as it can to the direction at the
    chord's start (:func:`section_heading`). Where the chord reaches back past the
    state's start, the path behind it is taken straight along its first segment (the
    body came in straight; after a corner the map matcher's likelihood models the
    previous pipe)."""
    out = tb.seg_dir.copy()
    for d in range(len(tb.length)):
        lo, hi = int(tb.first[d]), int(tb.last[d])
        if lo == hi:
            continue
        a, u, ln, s0 = tb.seg_a[lo:hi + 1], tb.seg_dir[lo:hi + 1], tb.seg_len[lo:hi + 1], tb.seg_lo[lo:hi + 1]
        mid = s0 + ln / 2
        for k in range(len(mid)):
            back = mid[k] - chord   # < 0: behind the start, where the body came in straight
            j = max(int(np.searchsorted(s0, back, side="right")) - 1, 0)
            v = (a[k] + ln[k] / 2 * u[k]) - (a[j] + (back - s0[j]) * u[j])
            v = v / max(np.linalg.norm(v), 1e-12)
            out[lo + k] = section_heading(v[None], u[j][None], np.cos(play[d:d + 1]),
                                          np.sin(play[d:d + 1]))[0]
    return out


def pitched(v: np.ndarray, angle: float) -> np.ndarray:
    """(3,) unit ``v`` raised by ``angle`` rad in its vertical plane (v itself if vertical)."""
    h = math.hypot(float(v[0]), float(v[1]))
    if h < 1e-9:
        return v.copy()
    el = math.atan2(float(v[2]), h) + angle
    c = math.cos(el) / h
    return np.array([v[0] * c, v[1] * c, math.sin(el)])


def pitched_rows(v: np.ndarray, angle: float) -> np.ndarray:
    """(m, 3) unit rows of ``v`` (m, 3) raised by ``angle`` rad in their vertical planes
    (vertical rows unchanged)."""
    h = np.hypot(v[:, 0], v[:, 1])
    el = np.arctan2(v[:, 2], h) + angle
    c = np.where(h > 1e-9, np.cos(el) / np.maximum(h, 1e-9), 1.0)
    return np.column_stack((v[:, 0] * c, v[:, 1] * c, np.where(h > 1e-9, np.sin(el), v[:, 2])))


__all__ = ["SegmentTable", "chord_directions", "pitched", "pitched_rows", "segment_table",
           "split_at_chord"]
