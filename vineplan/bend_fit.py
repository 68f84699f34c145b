"""Rigid sections in a curved bend: the closed-form half of the junction fit.

A bend of centreline radius ``R`` (m) in a pipe of inner diameter ``d`` is, in the plane
of the turn, the annulus between the radii ``R - d/2`` and ``R + d/2`` about the bend's
centre (a torus section in 3D). A rigid section of length ``L`` and diameter ``D`` (a
cylinder: in the plane of the turn through its axis, an ``L`` x ``D`` rectangle) is
tightest in the bend as a chord, its inner face touching the inner wall at its middle
and its two outer corners at the outer wall. It fits iff

    (R - d/2 + D)^2 + (L/2)^2 <= (R + d/2)^2   <=>   (2 R + D) (d - D) >= L^2 / 4,

so the least bend radius a section passes is ``R_min = L^2 / (8 (d - D)) - D / 2``
(:func:`section_min_radius`; the classic rigid-pig-in-a-bend test). Out of the plane of
the turn the cylinder narrows faster than the torus does, so the plane is the binding
section (the same planar view as the sampling search of :mod:`vineplan.manoeuvre`).

The device has two rigid sections joined by soft joints (rigid segment 2, ``proximal
_length``, between the joints; the tip container, ``tip_length``, beyond the distal
joint): each must fit, and the joints must take the angles between the sections riding
the bend as chords of the centreline, joint centre to joint centre ``c1 = 2 h +
proximal_length``, distal joint to tip end ``c2 = h + tip_length``: the distal joint
``asin(c1 / 2R) + asin(c2 / 2R)`` (at most the turn itself: a section never turns more
than the pipe), the proximal joint against the body's tangent ``asin(c1 / 2R)``.

Every test here is monotone: a larger radius, a wider pipe or a gentler turn never makes
a fitting bend not fit (tested in tests/planner/test_bend_fit.py). docs/planner.md
"Bends with a radius" states the model with its limits.
"""

from __future__ import annotations

import math

import numpy as np


def section_min_radius(length: float, width: float, diameter: float) -> float:
    """Least centreline radius (m) of a bend of a pipe of inner ``diameter`` (m) that a
    rigid cylinder of ``length`` x ``width`` (m) passes as a chord; ``inf`` if the pipe is
    no wider than the cylinder. Can be negative (any radius passes)."""
    if diameter <= width:
        return math.inf
    return length * length / (8.0 * (diameter - width)) - width / 2.0


def section_tilt(length: float, width: float, diameter: float | np.ndarray) -> float | np.ndarray:
    """Largest tilt (rad) of a rigid cylinder ``length`` x ``width`` (m) in a straight
    pipe of inner ``diameter`` (m, a number or an (M,) array): tilted by ``a`` it spans
    ``L sin a + D cos a`` across the pipe, so ``a = asin(d / sqrt(L^2 + D^2)) - atan(D /
    L)``; 0 in a pipe no wider than the cylinder, pi/2 once the pipe is wider than its
    diagonal."""
    d = np.asarray(diameter, dtype=float)
    rho = math.hypot(length, width)
    a = np.arcsin(np.clip(d / rho, -1.0, 1.0)) - math.atan2(width, length)
    a = np.where(d >= rho, math.pi / 2, np.where(d <= width, 0.0, np.clip(a, 0.0, math.pi / 2)))
    return float(a) if a.ndim == 0 else a


def chord_angle(chord: float, radius: float) -> float:
    """Angle (rad) between a chord of length ``chord`` (m) of a circle of ``radius`` (m)
    and the tangent at its end: ``asin(chord / 2R)``; pi/2 where the chord does not fit."""
    if radius <= 0.0 or chord >= 2.0 * radius:
        return math.pi / 2
    return math.asin(chord / (2.0 * radius))


def curved_bend_fit(geometry: tuple, turn: float, diameter: float, radius: float
                    ) -> tuple[bool, str]:
    """Whether the device's rigid sections pass a curved bend: ``(fits, reason)``.

    ``geometry`` = (h, tip_length, proximal_length, outer_diameter, joint_limit,
    proximal_joint_limit), SI, as :func:`vineplan.manoeuvre.robot_geometry` gives it;
    ``turn`` (rad), ``diameter`` the narrower pipe's inner diameter (m), ``radius`` the
    bend's centreline radius (m). The reason names the binding section or joint.
    """
    h, l_tip, l_prox, width, q_dist, q_prox = geometry
    for name, length in (("rigid segment 2", l_prox), ("tip container", l_tip)):
        need = section_min_radius(length, width, diameter)
        if radius < need - 1e-12:
            return False, (f"{name} ({length * 1e3:.3g} mm x {width * 1e3:.3g} mm) needs a bend "
                           f"radius >= {need * 1e3:.3g} mm in a {diameter * 1e3:.3g} mm pipe")
    c1, c2 = 2.0 * h + l_prox, h + l_tip
    distal = min(turn, chord_angle(c1, radius) + chord_angle(c2, radius))
    proximal = min(turn, chord_angle(c1, radius))
    if distal > q_dist + 1e-12:
        return False, (f"the distal joint would bend {math.degrees(distal):.3g} deg > its limit "
                       f"{math.degrees(q_dist):.3g} deg in the {radius * 1e3:.3g} mm bend")
    if proximal > q_prox + 1e-12:
        return False, (f"the proximal joint would bend {math.degrees(proximal):.3g} deg > its "
                       f"limit {math.degrees(q_prox):.3g} deg in the {radius * 1e3:.3g} mm bend")
    return True, f"rigid sections pass the {radius * 1e3:.3g} mm bend as chords"


def curved_bend_mesh(diameter: float, radius: float, turn: float, leg: float, *,
                     sections: int = 48, step: float = math.radians(1.0)
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Wall of a curved bend, vertices (V, 3) m and faces (F, 3): the incoming pipe of
    inner ``diameter`` (m) along +z to the origin, a torus section of centreline
    ``radius`` (m) about the centre ``(radius, 0, 0)`` turning by ``turn`` (rad) in the
    x-z plane, then the outgoing pipe, ``leg`` (m) on each side. The arc is a polyline
    of ``step`` (rad) with mitred joints (deviation ``R (1 - cos(step / 2))``)."""
    from vineplan.network import Node, Pipe, PipeNetwork

    k = max(1, math.ceil(turn / step))
    psi = np.linspace(0.0, turn, k + 1)
    arc = np.column_stack((radius * (1.0 - np.cos(psi)), np.zeros(k + 1), radius * np.sin(psi)))
    out_dir = np.array([math.sin(turn), 0.0, math.cos(turn)])
    net = PipeNetwork("bend", [Node("a", [0.0, 0.0, -leg]), Node("j", arc[-1].tolist()),
                               Node("b", (arc[-1] + leg * out_dir).tolist())],
                      [Pipe("in", "a", "j", arc[:-1].tolist(), diameter),
                       Pipe("out", "j", "b", (), diameter)])
    mesh = net.to_mesh(sections=sections)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


__all__ = ["chord_angle", "curved_bend_fit", "curved_bend_mesh", "section_min_radius",
           "section_tilt"]
