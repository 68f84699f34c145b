"""Which branch does the tip take? The one transition rule of planner and simulator.

At a change of heading (a node, or a vertex inside a pipe) the tip leaves the pipe it is
in pointing along some *tip direction* (world frame, unit): the incoming heading if the
device steered nothing and gravity did nothing, the commanded direction after a steer,
or the heading drooped by gravity for an unsteered tip. Which way on it then enters is
decided here, for the planner's passive/steer decision (:mod:`vineplan.feasibility`)
and for the simulator alike (docs/planner.md, "Which branch the tip takes"):

* **Droop** (:func:`passive_droop`, :func:`passive_tip_direction`). An unsteered tip has
  slack tendons; its distal joint bends down (theta > 0 in frame {2}) until gravity's
  generalised torque and the silicone joint's stiffness balance
  (``statics.gravity_torque + statics.stiffness_torque = 0`` on theta, beta = 0: in the
  roll reference of :func:`vineplan.kinematics.device_frame` gravity has no x component),
  at most the joint limit (the rigid sections touch). Inside a pipe the rigid tip
  section cannot tilt more than the pipe allows (:func:`tip_tilt`): a tip that is still
  guided by a wall (an elbow, a bend inside a pipe: one way on) droops at most that far;
  at a junction (two or more ways on) the other openings give it room and it droops
  freely. For the paper's device the free droop of a horizontal tip is about 21 deg.
* **Branch** (:func:`branch_taken`). Of the ways on whose pipe the device fits
  (diameter >= ``outer_diameter``), the tip enters the one whose heading is closest in
  angle to the tip direction, *if it is clearly that one*: every other fitting way on is
  at least ``AMBIGUITY_TOLERANCE`` + the rigid tip section's play (:func:`tip_play`) in
  the narrower of the two pipes further away (the tip's direction is not known better
  than the play of its rigid section), and the angle is within the passive conformance of both soft
  joints (``joint_limit + proximal_joint_limit``: the wall bends the tip that far). A
  steered tip is held on its commanded direction by the tendons: the margin is then
  ``AMBIGUITY_TOLERANCE`` alone (``steered=True``). If
  not, the answer is None: the tip is wedged or it is not determined which way it goes,
  and a plan must steer there (active or braced steer).

Everything is vectorised (:func:`branches_taken`) so the planner applies the rule to every
node of a 100,000-pipe network; the scalar functions call the batched ones, so the rule
exists once.
"""

from __future__ import annotations

import math

import numpy as np

from vineplan.bend_fit import section_tilt
from vineplan.kinematics import as_direction, device_frames
from vineplan.robot import Robot
from vineplan.statics import STANDARD_GRAVITY, gravity_torque, stiffness_torque
from vineplan.tolerances import tol

#: two ways on whose angles from the tip direction differ by less than this plus the
#: tip section's tilt are not clearly one way (convention, docs/planner.md)
AMBIGUITY_TOLERANCE = math.radians(1.0)

#: world gravity (m/s^2), z up
WORLD_GRAVITY = np.array([0.0, 0.0, -STANDARD_GRAVITY])


def passive_limit(robot: Robot) -> float:
    """Largest turn (rad) the compliant tip conforms to passively: both soft joints bent."""
    return robot.joint_limit + robot.proximal_joint_limit


def tip_tilt(robot: Robot, diameter: float | np.ndarray) -> float | np.ndarray:
    """Largest tilt (rad) of the rigid tip section inside a pipe of ``diameter`` (m).

    The tip container is a cylinder of length ``tip_length`` and diameter
    ``outer_diameter``; tilted by ``a`` it spans ``L sin a + D cos a`` across the pipe,
    so ``a = asin(d / sqrt(L^2 + D^2)) - atan(D / L)``; 0 in a pipe no wider than the
    device, pi/2 once the pipe is wider than the section's diagonal. Example: the paper's
    44 mm x 58 mm tip in a 53 mm pipe tilts 9.5 deg. (M,) arrays are accepted.
    """
    return section_tilt(robot.tip_length, robot.outer_diameter, diameter)


def tip_play(robot: Robot, diameter: float | np.ndarray) -> float | np.ndarray:
    """Uncertainty (rad) of an unsteered tip's direction in a pipe of ``diameter`` (m).

    The tip section's tilt in the pipe (:func:`tip_tilt`), at most its tilt in a tube of
    the body's diameter: the everted body carries the device on its own axis, so in a
    pipe wider than the body the device does not tilt more than the body's wall lets it
    (6.1 deg for the paper's device, in its 53 mm pipes too).
    """
    cap = tip_tilt(robot, robot.body_diameter)
    return np.minimum(tip_tilt(robot, diameter), cap)


def passive_droops(robot: Robot, headings: np.ndarray, gravity: np.ndarray | None = None,
                   limit: np.ndarray | None = None) -> np.ndarray:
    """Batched :func:`passive_droop`: (E, 3) world headings -> (E,) droop angles (rad).

    ``gravity`` (3,) m/s^2 in the world (default z down, 9.80665); ``limit`` (E,) rad, an
    extra bound per heading (the tilt a pipe allows), none if omitted.
    """
    h = np.asarray(headings, dtype=float)
    if not len(h):
        return np.zeros(0)
    hi = np.full(len(h), robot.joint_limit)
    if limit is not None:
        hi = np.minimum(hi, np.asarray(limit, dtype=float))
    hi = np.maximum(hi, 0.0)
    # the droop depends on the heading only through its angle to gravity: solve once per
    # distinct (angle, bound) pair (a network's headings share few of them)
    g = WORLD_GRAVITY if gravity is None else np.asarray(gravity, dtype=float)
    gn = float(np.linalg.norm(g))
    unit = h / np.linalg.norm(h, axis=1)[:, None]
    along = unit @ (g / gn) if gn > 0 else np.zeros(len(h))
    pairs, inverse = np.unique(np.column_stack((along, hi)), axis=0, return_inverse=True)
    # a representative heading per pair in the vertical plane: its frame {2} sees gravity
    # as the real one does (x component 0, the roll reference)
    c = np.clip(pairs[:, 0], -1.0, 1.0)
    rep = np.column_stack((np.sqrt(1.0 - c * c), np.zeros(len(c)), -c))
    rep_g = np.array([0.0, 0.0, -gn])
    return _droops(robot, rep, rep_g, pairs[:, 1])[inverse.ravel()]


def _droops(robot: Robot, h: np.ndarray, g: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Bisection for the droop of (E, 3) headings under world gravity ``g``, bounded by hi."""
    e = len(h)
    frames = device_frames(h)
    g2 = np.einsum("eji,j->ei", frames, g).T                  # (3, E) in frame {2}
    zero = np.zeros(e)

    def torque(theta: np.ndarray) -> np.ndarray:
        return (gravity_torque(robot, theta, zero, g2) + stiffness_torque(robot, theta, zero))[0]

    # the torque on theta is positive (down) at theta = 0 unless gravity is along the axis;
    # the droop is where it first vanishes, or the bound if it never does
    lo = np.zeros(e)
    top = hi.copy()
    pushing = torque(lo) > tol.force
    free = pushing & (torque(top) > 0.0)
    for _ in range(48):
        mid = 0.5 * (lo + top)
        down = torque(mid) > 0.0
        lo, top = np.where(down, mid, lo), np.where(down, top, mid)
    return np.where(free, hi, np.where(pushing, lo, 0.0))


def passive_droop(robot: Robot, heading: np.ndarray, gravity: np.ndarray | None = None, *,
                  diameter: float | None = None) -> float:
    """Droop (rad, theta > 0 is down in frame {2}) of the unsteered tip at ``heading``.

    ``heading`` (3,) world, any length > 0; ``gravity`` (3,) m/s^2 world (default z
    down); ``diameter`` (m): the pipe that still guides the tip, bounding the droop by
    :func:`tip_play` (the pipe's wall or the body's, the simulator's bound too; None:
    free, as in a junction's opening). At most ``joint_limit``.
    A tip pointing straight up balanced on its stiffness stays straight (0); if gravity
    beat the stiffness there the direction it falls would be undetermined and 0 is
    returned too (not the case for the paper's device: ``m g c`` 0.0115 < ``k`` 0.012 N*m/rad).
    """
    h = as_direction(heading, "heading")
    limit = None if diameter is None else np.array([float(tip_play(robot, float(diameter)))])
    return float(passive_droops(robot, h[None, :], gravity, limit)[0])


def passive_tip_directions(robot: Robot, headings: np.ndarray, gravity: np.ndarray | None = None,
                           limit: np.ndarray | None = None) -> np.ndarray:
    """Batched :func:`passive_tip_direction`: (E, 3) world headings -> (E, 3) unit, world."""
    h = np.asarray(headings, dtype=float)
    if not len(h):
        return np.zeros((0, 3))
    theta = passive_droops(robot, h, gravity, limit)
    frames = device_frames(h)
    # tip direction in {2} for (theta, 0): (0, -sin theta, cos theta); world = A @ it
    return frames[:, :, 2] * np.cos(theta)[:, None] - frames[:, :, 1] * np.sin(theta)[:, None]


def passive_tip_direction(robot: Robot, heading: np.ndarray, gravity: np.ndarray | None = None, *,
                          diameter: float | None = None) -> np.ndarray:
    """(3,) unit world direction of an unsteered tip at ``heading`` (3,) under ``gravity``.

    The heading tilted down by :func:`passive_droop` in the vertical plane through it
    (for a vertical heading: the droop is 0 and this is the heading). ``diameter`` as
    for :func:`passive_droop`.
    """
    h = as_direction(heading, "heading")
    limit = None if diameter is None else np.array([float(tip_play(robot, float(diameter)))])
    return passive_tip_directions(robot, h[None, :], gravity, limit)[0]


def branches_taken(robot: Robot, tip_directions: np.ndarray, group: np.ndarray,
                   headings: np.ndarray, diameters: np.ndarray, *, steered: bool = False
                   ) -> np.ndarray:
    """Batched :func:`branch_taken` over E tips with their candidate ways on.

    ``tip_directions`` (E, 3) unit, world; ``group`` (T,) int, the tip each candidate
    belongs to; ``headings`` (T, 3) unit world headings of the candidates leaving the
    node; ``diameters`` (T,) m; ``steered`` as for :func:`branch_taken`. Returns (E,)
    int: the candidate row (index into T) the tip enters, or -1.
    """
    d = np.asarray(tip_directions, dtype=float)
    grp = np.asarray(group, dtype=np.int64)
    hv = np.asarray(headings, dtype=float)
    dia = np.asarray(diameters, dtype=float)
    e, t = len(d), len(grp)
    out = np.full(e, -1, dtype=np.int64)
    if not t:
        return out
    tip = d[grp]
    # angle between unit vectors, accurate at 0 and pi, without a cross product
    ang = 2.0 * np.arctan2(np.linalg.norm(tip - hv, axis=1), np.linalg.norm(tip + hv, axis=1))
    fits = dia >= robot.outer_diameter - tol.length
    key = np.where(fits, ang, np.inf)
    if np.any(grp[1:] < grp[:-1]):                       # contiguous groups for reduceat
        order = np.argsort(grp, kind="stable")
        inv = np.empty_like(order)
        inv[order] = np.arange(t)
        got = branches_taken(robot, d, grp[order], hv[order], dia[order], steered=steered)
        return np.where(got >= 0, order[np.maximum(got, 0)], -1)
    starts = np.flatnonzero(np.r_[True, grp[1:] != grp[:-1]])
    best_group = grp[starts]
    low = np.minimum.reduceat(key, starts)
    hit = np.flatnonzero(key == low[np.searchsorted(best_group, grp)])
    first = np.r_[True, grp[hit][1:] != grp[hit][:-1]]
    best = hit[first]                                    # first candidate at each group's minimum
    ok = np.isfinite(key[best]) & (ang[best] <= passive_limit(robot) + tol.angle)
    # every other fitting candidate must be clearly further away than the best
    dia_best = np.full(e, np.inf)
    ang_best = np.full(e, np.inf)
    ang_best[best_group] = ang[best]
    dia_best[best_group] = dia[best]
    margin = AMBIGUITY_TOLERANCE
    if not steered:
        margin = margin + tip_play(robot, np.minimum(dia, dia_best[grp]))
    is_best = np.zeros(t, dtype=bool)
    is_best[best] = True
    close = fits & ~is_best & (ang - ang_best[grp] < margin - tol.angle)
    clash = np.zeros(e, dtype=bool)
    clash[grp[close]] = True
    chosen = ok & ~clash[best_group]
    out[best_group[chosen]] = best[chosen]
    return out


def branch_taken(robot: Robot, tip_direction: np.ndarray, branch_headings: np.ndarray,
                 branch_diameters: np.ndarray, *, steered: bool = False) -> int | None:
    """Index of the way on a tip pointing along ``tip_direction`` enters, or None.

    ``tip_direction`` (3,) world, any length > 0 (after steering and droop: for an
    unsteered tip :func:`passive_tip_direction`); ``branch_headings`` (k, 3) world
    headings of the ways on, leaving the node (any length > 0); ``branch_diameters``
    (k,) m. None: no way on fits the device, the nearest is beyond the passive
    conformance (wedged), or two ways on are too close to tell (the rule in the module
    docstring). ``steered``: the tendons hold the tip on its commanded direction (after
    a steer, braced where the plan braces), so its direction is known and the margin is
    ``AMBIGUITY_TOLERANCE`` alone; an unsteered tip (False) is known only to the tilt of
    its rigid section in the pipes. Example: the paper's device pointing along +x at a
    53 mm T enters the straight-on pipe, not the side branch.
    """
    tip = as_direction(tip_direction, "tip_direction")
    hv = np.asarray(branch_headings, dtype=float).reshape(-1, 3)
    dia = np.asarray(branch_diameters, dtype=float).reshape(-1)
    if len(dia) != len(hv):
        from vineplan.errors import InvalidInputError

        raise InvalidInputError("branch_diameters", branch_diameters,
                                f"one diameter per branch heading ({len(hv)})")
    if not len(hv):
        return None
    hv = hv / np.linalg.norm(hv, axis=1)[:, None]
    k = int(branches_taken(robot, tip[None, :], np.zeros(len(hv), dtype=np.int64), hv, dia,
                           steered=steered)[0])
    return None if k < 0 else k


def passive_branch(robot: Robot, heading_in: np.ndarray, branch_headings: np.ndarray,
                   branch_diameters: np.ndarray, gravity: np.ndarray | None = None, *,
                   diameter_in: float | None = None) -> int | None:
    """The way on an *unsteered* tip takes (the planner's passive pass), or None.

    ``heading_in`` (3,) world heading arriving; the ways on as for :func:`branch_taken`.
    With one way on the tip is still guided by the wall, so its droop is bounded by the
    tilt the incoming pipe (``diameter_in``, m) allows; with two or more it droops freely.
    """
    hv = np.asarray(branch_headings, dtype=float).reshape(-1, 3)
    guided = diameter_in if len(hv) == 1 else None
    tip = passive_tip_direction(robot, heading_in, gravity, diameter=guided)
    return branch_taken(robot, tip, hv, branch_diameters)


__all__ = [
    "AMBIGUITY_TOLERANCE",
    "WORLD_GRAVITY",
    "branch_taken",
    "branches_taken",
    "passive_branch",
    "passive_droop",
    "passive_droops",
    "passive_limit",
    "passive_tip_direction",
    "passive_tip_directions",
    "tip_play",
    "tip_tilt",
]
