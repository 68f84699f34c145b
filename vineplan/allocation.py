"""Tendon allocation at fixed joint angles: the least-effort tensions that hold a pose.

At given joint angles (theta, beta) the torque balance ``J^T F = tau`` fixes two of the
three tensions; the third degree of freedom is co-contraction along the null direction
``n`` of ``J^T``. Every tendon keeps the robot's holding tension ``f_min`` (position-
controlled spools need them taut) and stays under the motors' holding limit ``f_max``,
and the right/left pair obeys the antagonist rule ``(F0 - f_min)(F1 - f_min) <= (P - f_min)^2``
(both may hold ``P`` at once, either alone any tension). This module finds every
feasible end of the resulting intervals and the least-effort point, in closed form and
branch-free, so the very same code runs on floats (here) and on CasADi expressions
(compiled into the IK solvers, :mod:`vineplan.ik`).

>>> import numpy as np
>>> jac = np.array([[0.0, 0.02], [0.0, -0.02], [-0.02, 0.0]])   # straight tip, r = 20 mm
>>> least_effort_tensions(jac, [-0.0115, 0.0], f_max=5.92, pretension=0.1, f_min=0.05)
array([0.05 , 0.05 , 0.575])
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vineplan.tolerances import tol


def least_effort_tensions(jacobian: np.ndarray, torque: np.ndarray, f_max: float,
                          pretension: float, f_min: float = 0.0) -> np.ndarray | None:
    """Least-effort tendon tensions (3,) N that exert ``torque`` at fixed joint angles.

    ``jacobian`` : (3, 2) tendon moment arms (m/rad), ``torque`` : (2,) N*m/rad wanted
    from the tendons (``J^T F = torque``), ``f_max`` : tension limit (N), ``pretension``
    : the antagonist rule ``(F0 - f_min)(F1 - f_min) <= (pretension - f_min)^2``, ``f_min``
    : the holding tension
    every tendon keeps (N). Returns None when no tensions in ``[f_min, f_max]`` satisfy it. Closed form: ``F(t) = F_p + t n`` with ``F_p`` the
    minimum-norm solution and ``n`` the unit null direction of ``J^T``; ``|F|^2`` is
    ``|F_p|^2 + t^2``, so the answer is the feasible ``t`` nearest 0, which is 0 or an
    end of one of the feasible intervals (see :func:`tension_candidates`). The same code
    is compiled into the IK solvers' evaluate function (``ops`` = :class:`CasadiOps`).
    """
    jac = np.asarray(jacobian, dtype=float).tolist()
    ok, f = least_of(tension_ends(jac, np.asarray(torque, float).tolist(), f_max, pretension,
                                    FLOAT_OPS, f_min), FLOAT_OPS)
    return np.array(f) if ok else None


def tension_candidates(jacobian: np.ndarray, torque: np.ndarray, f_max: float,
                       pretension: float, f_min: float = 0.0) -> list[tuple[float, np.ndarray]]:
    """Feasible ``(t, F)`` at 0 and at the ends of the feasible intervals of ``F_p + t n``.

    The set of tensions that hold a pose is a segment cut by ``[f_min, f_max]^3`` and by
    the antagonist rule; the product can split it in two intervals, so it has at most a
    few ends, and each interval has one here.
    """
    jac = np.asarray(jacobian, dtype=float).tolist()
    ends = tension_ends(jac, np.asarray(torque, float).tolist(), f_max, pretension, FLOAT_OPS, f_min)
    return [(t, np.array(f)) for valid, t, f in ends if valid]


class FloatOps:
    """Branch-free helpers on floats; :class:`CasadiOps` has the same on SX."""

    where = staticmethod(lambda c, a, b: a if c else b)
    fmin, fmax, fabs = staticmethod(min), staticmethod(max), staticmethod(abs)
    sqrt = staticmethod(math.sqrt)
    and_ = staticmethod(lambda *c: all(c))
    or_ = staticmethod(lambda a, b: a or b)


class CasadiOps:
    def __init__(self, ca: Any):
        self.where, self.fmin, self.fmax, self.fabs, self.sqrt = (
            ca.if_else, ca.fmin, ca.fmax, ca.fabs, ca.sqrt)
        self._and, self.or_ = ca.logic_and, ca.logic_or

    def and_(self, *c: Any) -> Any:
        out = c[0]
        for v in c[1:]:
            out = self._and(out, v)
        return out


FLOAT_OPS = FloatOps()
BIG = 1e30


def tension_ends(jac: Any, torque: Any, f_max: float, pretension: float,
                  o: Any, f_min: float = 0.0) -> list[tuple[Any, Any, tuple]]:
    """``(valid, t, F)`` at the candidate ends of the feasible tension intervals.

    Branch-free (every denominator guarded), so the same code runs on floats and on
    CasADi expressions. ``jac`` : 3 rows of 2 moment arms, ``torque`` : 2 values,
    tensions within ``[f_min, f_max]`` (N).
    """
    (a0, b0), (a1, b1), (a2, b2) = jac
    t0, t1 = torque
    gaa, gab, gbb = a0 * a0 + a1 * a1 + a2 * a2, a0 * b0 + a1 * b1 + a2 * b2, b0 * b0 + b1 * b1 + b2 * b2
    det = gaa * gbb - gab * gab
    ok = det > 1e-18 * gaa * gbb + 1e-300
    det = o.where(ok, det, 1.0)
    ca_, cb_ = (gbb * t0 - gab * t1) / det, (gaa * t1 - gab * t0) / det
    fp = (a0 * ca_ + b0 * cb_, a1 * ca_ + b1 * cb_, a2 * ca_ + b2 * cb_)
    n = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
    norm = o.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    norm = o.where(norm > 0, norm, 1.0)
    n = (n[0] / norm, n[1] / norm, n[2] / norm)
    slack = tol.force + 1e-12 * f_max
    lo, hi = -BIG, BIG
    for fi, ni in zip(fp, n, strict=True):
        flat = o.fabs(ni) < 1e-14  # this tension does not change along n: check it once
        ns = o.where(flat, 1.0, ni)
        e1, e2 = (f_min - fi) / ns, (f_max - fi) / ns
        lo = o.where(flat, lo, o.fmax(lo, o.fmin(e1, e2)))
        hi = o.where(flat, hi, o.fmin(hi, o.fmax(e1, e2)))
        ok = o.and_(ok, o.where(flat, o.and_(fi >= f_min - slack, fi <= f_max + slack), 1))
    ok = o.and_(ok, lo <= hi + 1e-12)
    # (fp0 - m + t n0)(fp1 - m + t n1) - (P - m)^2 = qa t^2 + qb t + qc, m = f_min:
    # ends of its sublevel set
    e0, e1, cap = fp[0] - f_min, fp[1] - f_min, (pretension - f_min) ** 2
    qa, qb = n[0] * n[1], e0 * n[1] + e1 * n[0]
    qc = e0 * e1 - cap
    quad = o.fabs(qa) > 1e-14
    disc = qb * qb - 4 * qa * qc
    real = o.and_(quad, disc >= 0)
    r = o.sqrt(o.fmax(disc, 0.0))
    qa2 = 2 * o.where(quad, qa, 1.0)
    linear = o.and_(o.fabs(qa) <= 1e-14, o.fabs(qb) > 1e-14)
    qbs = o.where(linear, qb, 1.0)
    ends = [(1, o.fmin(o.fmax(0.0, lo), hi)), (1, lo), (1, hi), (real, (-qb - r) / qa2),
            (real, (-qb + r) / qa2), (linear, -qc / qbs)]
    limit = cap + 1e-9 * max(cap, tol.force)
    out = []
    for flag, t in ends:
        f = tuple(o.fmin(o.fmax(f_min, fi + t * ni), f_max) for fi, ni in zip(fp, n, strict=True))
        valid = o.and_(ok, flag, t >= lo - 1e-12, t <= hi + 1e-12, o.fabs(t) < BIG / 2,
                       (f[0] - f_min) * (f[1] - f_min) <= limit)
        out.append((valid, t, f))
    return out


def least_of(ends: list, o: Any) -> tuple[Any, tuple]:
    """The valid end nearest t = 0: ``(feasible, F)``."""
    ok, best, f = 0, BIG, (0.0, 0.0, 0.0)
    for valid, t, fk in ends:
        better = o.and_(valid, o.fabs(t) < best)
        best = o.where(better, o.fabs(t), best)
        f = tuple(o.where(better, a, b) for a, b in zip(fk, f, strict=True))
        ok = o.or_(ok, valid)
    return ok, f


__all__ = [
    "FLOAT_OPS",
    "CasadiOps",
    "FloatOps",
    "least_effort_tensions",
    "least_of",
    "tension_candidates",
    "tension_ends",
]
