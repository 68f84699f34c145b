"""One shared tolerances object (as trimesh's ``tol``) instead of scattered epsilons."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    #: angles closer than this (rad) are equal; the IK's "reached" threshold
    angle: float = 1e-6
    #: lengths closer than this (m) are equal (1 micrometre)
    length: float = 1e-6
    #: forces closer than this (N) are equal
    force: float = 1e-9
    #: relative tolerance for comparing physical figures with the paper's
    relative: float = 1e-3
    #: slack allowed on inequality constraints after a numerical solve
    constraint: float = 1e-7


tol = Tolerances()
