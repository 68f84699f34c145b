"""Plain-float arithmetic for the core's *symbolic-safe* model functions.

``vineplan.kinematics`` and ``vineplan.statics`` write their models once, for numpy
arrays and for CasADi expressions (``xp=casadi``). Handing them :data:`FLOAT` instead
runs the very same formulas on Python floats: the simulator evaluates the project's
one model a few hundred thousand times a run, where numpy's per-call cost on three
numbers would dominate. Vectors come back as :class:`Vec` (a tuple that adds
elementwise), matrices as :class:`Mat` (rows; ``.T`` and ``@`` a vector). Two- and
three-element vectors (all the models use) take a path without generic loops; every
operation is the same float arithmetic in the same order, whichever path
(tests/sims/test_floatmath.py).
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
    broadcasting as in CasADi (``2 h - L``, ``s / r_m``). Two and three elements take
    written-out paths (the same operations, operand order kept)."""

    __slots__ = ()

    def __add__(self, other: Any) -> Vec:  # type: ignore[override]
        n = len(self)
        if isinstance(other, tuple):
            _check(self, other)
            if n == 2:
                return Vec((self[0] + other[0], self[1] + other[1]))
            if n == 3:
                return Vec((self[0] + other[0], self[1] + other[1], self[2] + other[2]))
            return Vec(map(add, self, other))
        if n == 2:
            return Vec((self[0] + other, self[1] + other))
        if n == 3:
            return Vec((self[0] + other, self[1] + other, self[2] + other))
        return Vec([x + other for x in self])

    __radd__ = __add__   # float addition commutes, bit for bit

    def __sub__(self, other: Any) -> Vec:
        n = len(self)
        if isinstance(other, tuple):
            _check(self, other)
            if n == 2:
                return Vec((self[0] - other[0], self[1] - other[1]))
            if n == 3:
                return Vec((self[0] - other[0], self[1] - other[1], self[2] - other[2]))
            return Vec(map(sub, self, other))
        if n == 2:
            return Vec((self[0] - other, self[1] - other))
        if n == 3:
            return Vec((self[0] - other, self[1] - other, self[2] - other))
        return Vec([x - other for x in self])

    def __rsub__(self, other: Any) -> Vec:
        n = len(self)
        if isinstance(other, tuple):
            _check(self, other)
            if n == 2:
                return Vec((other[0] - self[0], other[1] - self[1]))
            if n == 3:
                return Vec((other[0] - self[0], other[1] - self[1], other[2] - self[2]))
            return Vec(map(sub, other, self))
        if n == 2:
            return Vec((other - self[0], other - self[1]))
        if n == 3:
            return Vec((other - self[0], other - self[1], other - self[2]))
        return Vec([other - x for x in self])

    def __mul__(self, other: Any) -> Vec:  # type: ignore[override]
        n = len(self)
        if isinstance(other, tuple):
            _check(self, other)
            if n == 2:
                return Vec((self[0] * other[0], self[1] * other[1]))
            if n == 3:
                return Vec((self[0] * other[0], self[1] * other[1], self[2] * other[2]))
            return Vec(map(mul, self, other))
        if n == 2:
            return Vec((self[0] * other, self[1] * other))
        if n == 3:
            return Vec((self[0] * other, self[1] * other, self[2] * other))
        return Vec([x * other for x in self])

    __rmul__ = __mul__   # float multiplication commutes, bit for bit

    def __truediv__(self, other: Any) -> Vec:
        if isinstance(other, tuple):
            _check(self, other)
            return Vec(map(truediv, self, other))
        if len(self) == 3:
            return Vec((self[0] / other, self[1] / other, self[2] / other))
        return Vec([x / other for x in self])

    def __neg__(self) -> Vec:
        return Vec([-x for x in self])


class Mat(tuple):
    """A small matrix as a tuple of row tuples; ``m.T`` transposes, ``m @ v`` multiplies."""

    __slots__ = ()

    @property
    def T(self) -> Mat:
        if len(self) == 3:
            r0, r1, r2 = self
            if len(r0) == len(r1) == len(r2) == 2:   # the tendons' (3, 2) moment arms
                return Mat(((r0[0], r1[0], r2[0]), (r0[1], r1[1], r2[1])))
        return Mat(zip(*self))

    def __matmul__(self, v: Any) -> Vec:
        n = len(v)
        if n == 3:
            v0, v1, v2 = v
            out = []
            for row in self:
                if len(row) != 3:
                    raise ValueError(f"({len(self)}, {len(row)}) @ length {n}")
                out.append(0.0 + row[0] * v0 + row[1] * v1 + row[2] * v2)
            return Vec(out)
        out = []
        for row in self:
            if len(row) != n:
                raise ValueError(f"({len(self)}, {len(row)}) @ length {n}")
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
