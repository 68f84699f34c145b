"""Plain-float arithmetic for the core's *symbolic-safe* model functions.

``vineplan.kinematics`` and ``vineplan.statics`` write their models once, for numpy
arrays and for CasADi expressions (``xp=casadi``). Handing them :data:`FLOAT` instead
runs the very same formulas on Python floats: the simulator evaluates the project's
one model a few hundred thousand times a run, where numpy's per-call cost on three
numbers would dominate. Vectors come back as :class:`Vec` (a tuple that adds
elementwise), matrices as :class:`Mat` (rows; ``.T`` and ``@`` a vector). Two- and
three-element vectors (all the models use) take a path without generic loops; every
operation is the same float arithmetic in the same order, whichever path.
"""

from __future__ import annotations

import math
from operator import add, mul, sub, truediv
from typing import Any


def _check(a: tuple, b: tuple) -> None:
    if len(a) != len(b):
        raise ValueError(f"length {len(a)} against length {len(b)}")


class Vec(tuple):
    """A small vector: a tuple of floats with elementwise arithmetic, a scalar
    broadcasting as in CasADi (``2 h - L``, ``s / r_m``)."""

    __slots__ = ()

    def __add__(self, other: Any) -> Vec:  # type: ignore[override]
        if isinstance(other, tuple):
            _check(self, other)
            return Vec(map(add, self, other))
        return Vec([x + other for x in self])

    __radd__ = __add__

    def __sub__(self, other: Any) -> Vec:
        if isinstance(other, tuple):
            _check(self, other)
            return Vec(map(sub, self, other))
        return Vec([x - other for x in self])

    def __rsub__(self, other: Any) -> Vec:
        if isinstance(other, tuple):
            _check(self, other)
            return Vec(map(sub, other, self))
        return Vec([other - x for x in self])

    def __mul__(self, other: Any) -> Vec:  # type: ignore[override]
        if isinstance(other, tuple):
            _check(self, other)
            return Vec(map(mul, self, other))
        return Vec([x * other for x in self])

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Vec:
        if isinstance(other, tuple):
            _check(self, other)
            return Vec(map(truediv, self, other))
        return Vec([x / other for x in self])

    def __neg__(self) -> Vec:
        return Vec([-x for x in self])


class Mat(tuple):
    """A small matrix as a tuple of row tuples; ``m.T`` transposes, ``m @ v`` multiplies."""

    __slots__ = ()

    @property
    def T(self) -> Mat:
        return Mat(zip(*self))

    def __matmul__(self, v: Any) -> Vec:
        out = []
        n = len(v)
        for row in self:
            if len(row) != n:
                raise ValueError(f"({len(self)}, {len(row)}) @ length {n}")
            if n == 3:
                out.append(0.0 + row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
                continue
            acc = 0.0
            for a, b in zip(row, v):
                acc += a * b
            out.append(acc)
        return Vec(out)


class _FloatMath:
    """The ``xp`` namespace the symbolic-safe functions use, on floats."""

    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    sqrt = staticmethod(math.sqrt)
    arctan2 = staticmethod(math.atan2)

    @staticmethod
    def horzcat(*items: float) -> Vec:
        return Vec(items)

    @staticmethod
    def vertcat(*items: Any) -> Vec | Mat:
        if items and isinstance(items[0], tuple):
            return Mat(items)
        return Vec(items)


FLOAT = _FloatMath()
