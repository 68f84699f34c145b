"""Plain-float arithmetic for the core's *symbolic-safe* model functions.

``vineplan.kinematics`` and ``vineplan.statics`` write their models once, for numpy
arrays and for CasADi expressions (``xp=casadi``). Handing them :data:`FLOAT` instead
runs the very same formulas on Python floats: the simulator evaluates the project's
one model a few hundred thousand times a run, where numpy's per-call cost on three
numbers would dominate. Vectors come back as :class:`Vec` (a tuple that adds
elementwise), matrices as :class:`Mat` (rows; ``.T`` and ``@`` a vector).
"""

from __future__ import annotations

import math
from typing import Any


class Vec(tuple):
    """A small vector: a tuple of floats with elementwise + and -."""

    __slots__ = ()

    def __add__(self, other: Any) -> Vec:  # type: ignore[override]
        if len(self) != len(other):
            raise ValueError(f"length {len(self)} + length {len(other)}")
        return Vec([a + b for a, b in zip(self, other)])

    __radd__ = __add__

    def __sub__(self, other: Any) -> Vec:
        if len(self) != len(other):
            raise ValueError(f"length {len(self)} - length {len(other)}")
        return Vec([a - b for a, b in zip(self, other)])

    def __neg__(self) -> Vec:
        return Vec(-a for a in self)


class Mat(tuple):
    """A small matrix as a tuple of row tuples; ``m.T`` transposes, ``m @ v`` multiplies."""

    __slots__ = ()

    @property
    def T(self) -> Mat:  # noqa: N802 - numpy's name
        return Mat(list(zip(*self)))

    def __matmul__(self, v: Any) -> Vec:
        out = []
        for row in self:
            if len(row) != len(v):
                raise ValueError(f"({len(self)}, {len(row)}) @ length {len(v)}")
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
