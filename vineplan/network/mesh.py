"""Wall meshes of pipe networks: open tubes around the centrelines, mitred at bends.

Pure array code behind :meth:`vineplan.network.PipeNetwork.to_mesh` (which wraps the
result in a ``trimesh.Trimesh``).
"""

from __future__ import annotations

import numpy as np

from vineplan.tolerances import tol


def tube_mesh(points: np.ndarray, off: np.ndarray, radius: np.ndarray, start: np.ndarray,
              end: np.ndarray, degree: np.ndarray, sections: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of open tubes around flattened polylines.

    ``points``/``off`` as from :func:`polyline_points`; ``radius`` (M,) m per pipe;
    ``start``/``end`` node indices and ``degree`` per node (for mitring at degree-2 nodes).
    """
    m = len(off) - 1
    owner = np.repeat(np.arange(m), np.diff(off) - 1)  # segment -> pipe
    seg_first = np.delete(np.arange(len(points) - 1), off[1:-1] - 1) if m else np.zeros(0, np.intp)
    a, b = points[seg_first], points[seg_first + 1]
    d = b - a
    length = np.linalg.norm(d, axis=1)
    keep = length > tol.length
    a, b, d, length, owner = a[keep], b[keep], d[keep], length[keep], owner[keep]
    s = len(a)
    if s == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    t = d / length[:, None]
    # mitre-plane normals at each segment's start and end: perpendicular by default
    n0, n1 = t.copy(), t.copy()
    same = owner[1:] == owner[:-1]  # consecutive kept segments of one pipe share a vertex
    bis = t[:-1] + t[1:]
    n1[:-1][same] = bis[same]
    n0[1:][same] = bis[same]
    # pipes meeting at a degree-2 node: mitre across the node
    pipes = np.arange(m)
    first_seg = np.searchsorted(owner, pipes, side="left")  # owner is sorted
    last_seg = np.searchsorted(owner, pipes, side="right") - 1
    has = last_seg >= first_seg
    ends_node = np.concatenate((start[has], end[has]))
    ends_seg = np.concatenate((first_seg[has], last_seg[has]))
    ends_away = np.concatenate((t[first_seg[has]], -t[last_seg[has]]))  # direction away from node
    ends_is_start = np.concatenate((np.ones(has.sum(), bool), np.zeros(has.sum(), bool)))
    two = degree[ends_node] == 2
    order = np.argsort(ends_node[two], kind="stable")
    en = ends_node[two][order]
    if len(en) >= 2:
        pair = np.flatnonzero(en[:-1] == en[1:])
        for_ = np.flatnonzero(two)[order]
        i1, i2 = for_[pair], for_[pair + 1]
        normal = ends_away[i2] - ends_away[i1]  # bisector plane of the through-travel
        for i in (i1, i2):
            tgt0 = ends_is_start[i]
            n0[ends_seg[i][tgt0]] = normal[tgt0]
            n1[ends_seg[i][~tgt0]] = normal[~tgt0]
    # fall back to a square cut where the bend is too sharp to mitre (near reversal)
    for n in (n0, n1):
        nn = np.linalg.norm(n, axis=1)
        bad = nn < 1e-12
        n[bad] = t[bad]
        n /= np.linalg.norm(n, axis=1)[:, None]
        sharp = np.abs(np.einsum("ij,ij->i", n, t)) < 0.3
        n[sharp] = t[sharp]
    helper = np.where(np.abs(t[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(t, helper)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(t, e1)
    u = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    r = radius[owner][:, None, None]
    ring = r * (np.cos(u)[None, :, None] * e1[:, None, :] + np.sin(u)[None, :, None] * e2[:, None, :])
    tn0 = np.einsum("ij,ij->i", t, n0)[:, None]
    tn1 = np.einsum("ij,ij->i", t, n1)[:, None]
    # slide each ring point along t onto its mitre plane
    ring0 = ring - t[:, None, :] * (np.einsum("skj,sj->sk", ring, n0) / tn0)[:, :, None]
    ring1 = ring - t[:, None, :] * (np.einsum("skj,sj->sk", ring, n1) / tn1)[:, :, None]
    verts = np.concatenate((a[:, None, :] + ring0, b[:, None, :] + ring1), axis=1)  # (s, 2k, 3)
    j = np.arange(sections)
    jn = (j + 1) % sections
    base = (np.arange(s) * 2 * sections)[:, None]
    v0, v1 = base + j, base + jn
    v2, v3 = base + sections + j, base + sections + jn
    faces = np.stack((np.stack((v0, v1, v3), -1), np.stack((v0, v3, v2), -1)), axis=2)
    return verts.reshape(-1, 3), faces.reshape(-1, 3).astype(np.int64)


__all__ = ["tube_mesh"]
