"""Feasibility of the robot's moves through a pipe network: pure functions of arrays.

What the robot can do at each *transition* (incoming pipe -> outgoing pipe at a node)
and along a route, from the robot model's limits alone (docs/planner.md):

* **Entry.** A pipe narrower than the device's ``outer_diameter`` cannot be entered;
  pumps and valves cannot be grown through; a bend inside a pipe sharper than the
  tip's passive conformance (``joint_limit + proximal_joint_limit``) blocks it.
* **Passive or active.** The way on an unsteered tip takes, drooped by gravity
  (:func:`vineplan.transitions.branches_taken`, the simulator's rule too: the way on
  clearly nearest the drooped tip direction, within the passive conformance), is a
  passive pass. Every other way on needs a *steer*, whose commanded tip direction must
  clearly select that way by the same rule: the target tip
  direction ``d`` in frame {2} of the incoming heading must lie in the steerable
  workspace (left/right and up within the joint cone, tilt <= ``joint_limit``; down
  only passively, as far as gravity against the joint stiffness lets the tip droop).
  A sharper turn (T-branch)
  is possible when the tip steered to its workspace edge leaves a residual turn within
  ``proximal_joint_limit`` (the passive proximal joint conforms) and the geometry check
  passes.
* **Geometry.** For a turn sharper than the active joint limit the rigid sections must
  fit through the junction (:mod:`vineplan.manoeuvre`, python-fcl and an OMPL sampling
  planner, cached by key); gentler turns are the paper's demonstrated cases.
* **Brace.** Considered for an active steer up (against gravity) or out of the
  horizontal plane, and needed there only where the body, left unbraced, would roll
  out of tolerance (:func:`vineplan.statics.unbraced_steer_ok`) at the body pressure
  the steer is made at (:func:`steer_pressure`: an up steer vented, as the paper's
  anti-gravity sequence); possible only where the pipe the robot is in is no wider
  than ``brace_diameter``.
* **Route.** Capstan tail tension ``T0 exp(sum mu phi)`` and its growth pressure against
  ``max_pressure``; total length against ``tail_length``.

Everything is vectorised over transitions (numpy) so a 100,000-pipe network is checked
in well under a second; reasons for error messages are formatted only when needed.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from vineplan.errors import NetworkValidationError
from vineplan.growth import growth_pressure, max_total_turn, tail_tension
from vineplan.kinematics import (
    clip_to_joint_cone,
    device_frames,
    in_joint_cone,
    joint_angles_from_directions,
    tip_direction,
)
from vineplan.robot import Robot
from vineplan.statics import STANDARD_GRAVITY, gravity_torque, stiffness_torque, unbraced_steer_ok
from vineplan.tolerances import tol
from vineplan.transitions import (
    AMBIGUITY_TOLERANCE,
    branches_taken,
    passive_limit,
    passive_tip_directions,
    tip_play,
)

#: a steering plane tilted more than this from the horizontal needs the brace
#: (convention, docs/planner.md: the paper braces "in a non-horizontal plane")
HORIZONTAL_TOLERANCE = math.radians(5.0)
#: an up component of the steer (|theta|) below this is "level", not against gravity
LEVEL_TOLERANCE = math.radians(1.0)
#: body pressure (Pa) an up steer is made at: the paper's anti-gravity sequence stops
#: the pressure before it braces and steers up ("the pressure was reduced to 0 kPa",
#: Sec. VII-C); its maze turns were steered at the operating pressure (Sec. VII-B)
UP_STEER_PRESSURE_PA = 0.0

# transition kinds
PASSIVE, ACTIVE, COMPLIANT = 0, 1, 2
KIND_NAMES = ("passive", "active", "compliant")

# reason codes (one per blocking rule); formatted by transition_reason / pipe_reason
OK = 0
R_TURN = 1          # turn beyond passive conformance (passive move)
R_WORKSPACE = 2     # active steer beyond workspace + compliance
R_BRACE = 3         # brace needed but the pipe is wider than the brace reach
R_GEOMETRY = 4      # rigid sections do not fit through the junction
R_SELECT = 5        # the steered tip would not clearly enter the branch
P_NARROW = 1        # pipe narrower than the device
P_FITTING = 2       # pump or valve
P_BEND = 3          # internal bend beyond passive conformance


@dataclass(frozen=True)
class PipeTable:
    """Per-pipe arrays, pipe index order (the network's file order).

    ``length`` (M,) m real length; ``diameter`` (M,) m; ``friction`` (M,) capstan
    coefficient (the robot's ``wall_friction`` where the pipe has none);
    ``internal_turn`` (M,) rad, sum of the bends inside the pipe; ``max_bend`` (M,) rad,
    its sharpest inside bend; ``blocked`` (M,) int reason code (0: passable).
    """

    ids: tuple[str, ...]
    length: np.ndarray
    diameter: np.ndarray
    friction: np.ndarray
    internal_turn: np.ndarray
    max_bend: np.ndarray
    blocked: np.ndarray


@dataclass(frozen=True)
class TransitionTable:
    """Every transition of a network, as arrays of length T (no per-edge objects).

    States are directed pipes: pipe ``i`` travelled start -> end is state ``2 i``, end ->
    start is ``2 i + 1``. Transition ``t`` goes from state ``src[t]`` (entering node
    ``node[t]``) to state ``dst[t]`` (leaving it), sorted by ``src``.

    ``turn`` (T,) rad between the headings; ``kind`` PASSIVE/ACTIVE/COMPLIANT;
    ``direction`` (T, 3) target tip direction in frame {2} of the incoming heading (the
    steer command: clipped to the workspace edge for a compliant move); ``theta``,
    ``beta`` (T,) its joint angles (rad); ``brace`` (T,) bool; ``capstan`` (T,) the
    capstan exponent ``mu phi`` the turn adds; ``geometry_key`` (T,) int index into
    ``keys`` (turn deg, incoming mm, outgoing mm, bend radius mm) of the junction-fit
    check, -1 where the fit is trivial; ``blocked`` (T,) reason code (0: feasible by the closed-form rules,
    the geometry check still to come).
    """

    node: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    turn: np.ndarray
    kind: np.ndarray
    direction: np.ndarray
    theta: np.ndarray
    beta: np.ndarray
    brace: np.ndarray
    capstan: np.ndarray
    geometry_key: np.ndarray
    keys: tuple[tuple[int, int, int, int], ...]
    blocked: np.ndarray

    def __len__(self) -> int:
        return len(self.src)


# --------------------------------------------------------------------------- network data
def network_ends(network: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(positions (N, 3) m, start (M,), end (M,))`` node indices of a PipeNetwork."""
    arrays = network.arrays
    return arrays.positions, arrays.start, arrays.end


def network_arrays(network: Any) -> dict[str, np.ndarray]:
    """The flat arrays of a :class:`~vineplan.network.PipeNetwork` this module works on.

    Keys: ``positions`` (N, 3) m, ``start``/``end`` (M,) node indices, ``points``/``off``
    (flattened centrelines), ``length``, ``diameter``, ``friction`` (NaN: none) (M,),
    ``kind`` (M,) 0 pipe / 1 pump / 2 valve, ``degree`` (N,).
    """
    global _LAST_ARRAYS
    a = network.arrays
    last = _LAST_ARRAYS          # one read: another thread may replace it meanwhile
    if last is not None and last[0]() is a:
        return last[1]           # the pipe and transition tables of one plan ask in turn
    points, off = a.centrelines()
    points.flags.writeable = off.flags.writeable = False
    out = {"positions": a.positions, "start": a.start, "end": a.end, "points": points, "off": off,
            "length": a.length, "diameter": a.diameter, "friction": a.friction,
            "kind": a.pipe_kind, "degree": a.degree}
    _LAST_ARRAYS = (weakref.ref(a), out)
    return out


#: the last :func:`network_arrays` answer, with the NetworkArrays it was made of (weakly)
_LAST_ARRAYS: tuple[Any, dict[str, np.ndarray]] | None = None


def _end_headings(points: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) unit headings leaving each pipe's start node and leaving its end node.

    As :func:`vineplan.network.first_direction`: the first segment of non-zero length
    from that end; a pipe with no drawn extent gets a zero vector.
    """
    from vineplan.network import first_direction

    first, last = off[:-1], off[1:] - 1
    lead = points[first + 1] - points[first]
    tail = points[last - 1] - points[last]
    for vec, forward in ((lead, True), (tail, False)):
        norm = np.linalg.norm(vec, axis=1)
        for i in np.flatnonzero(norm <= tol.length):  # rare: a zero-length first segment
            line = points[off[i]:off[i + 1]]
            try:
                vec[i] = first_direction(line if forward else line[::-1])
            except NetworkValidationError:
                vec[i] = 0.0
        norm = np.linalg.norm(vec, axis=1)
        vec /= np.where(norm > 0, norm, 1.0)[:, None]
    return lead, tail


def _internal_bends(points: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sum and maximum of the bend angles (rad) inside each polyline, (M,) each."""
    m = len(off) - 1
    if np.all(np.diff(off) == 2):            # no interior vertices (e.g. a split network)
        return np.zeros(m), np.zeros(m)
    seg = np.diff(points, axis=0)
    n = np.linalg.norm(seg, axis=1)
    u = seg / np.where(n > tol.length, n, 1.0)[:, None]
    # bend at interior point k between segments k-1 and k, both inside one pipe
    owner = np.repeat(np.arange(m), np.diff(off))
    k = np.arange(1, len(points) - 1)
    inside = (owner[k] == owner[k - 1]) & (owner[k] == owner[k + 1]) if len(k) else k.astype(bool)
    k = k[inside]
    k = k[(n[k - 1] > tol.length) & (n[k] > tol.length)]
    ang = np.arctan2(np.linalg.norm(np.cross(u[k - 1], u[k]), axis=1),
                     np.einsum("ij,ij->i", u[k - 1], u[k]))
    total = np.bincount(owner[k], weights=ang, minlength=m) if len(k) else np.zeros(m)
    peak = np.zeros(m)
    if len(k):
        np.maximum.at(peak, owner[k], ang)
    return total, peak


def pipe_table(network: Any, robot: Robot) -> PipeTable:
    """Per-pipe feasibility and route data (see :class:`PipeTable`)."""
    a = network_arrays(network)
    total, peak = _internal_bends(a["points"], a["off"])
    friction = np.where(np.isnan(a["friction"]), robot.wall_friction, a["friction"])
    blocked = np.zeros(len(a["length"]), dtype=np.int8)
    blocked[peak > passive_limit(robot) + tol.angle] = P_BEND
    blocked[a["diameter"] < robot.outer_diameter - tol.length] = P_NARROW
    blocked[a["kind"] != 0] = P_FITTING
    return PipeTable(tuple(network.pipes), a["length"], a["diameter"], friction, total, peak,
                     blocked)


# --------------------------------------------------------------------------- steering
def droop_ok(robot: Robot, theta: np.ndarray, beta: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """Whether a down steer (theta > 0) is held passively: (T,) bool.

    With no down tendon the up tendon can only hold the tip back; the pose is reachable
    while gravity and the joint's stiffness together still push theta positive
    (net generalised torque >= 0), i.e. up to the passive droop. ``gravity`` (3, T) m/s^2
    in frame {2}.
    """
    q = gravity_torque(robot, theta, beta, gravity) + stiffness_torque(robot, theta, beta)
    return q[0] >= -tol.force


def steer_command(robot: Robot, direction: np.ndarray, gravity: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form workspace test of target directions, vectorised.

    ``direction`` (T, 3) unit, frame {2}; ``gravity`` (T, 3) m/s^2 in frame {2}.
    Returns ``(theta, beta, reached, residual)``: the commanded joint angles (rad) —
    the target's own where it is in the workspace, else clipped to the joint cone's edge
    (:func:`vineplan.kinematics.clip_to_joint_cone`) and to the passive droop —,
    whether the target itself is reached, and the residual angle (rad) between the
    commanded tip direction and the target (what the passive proximal joint must take).
    """
    theta, beta = joint_angles_from_directions(direction)
    g = gravity.T
    # the joint cone bounds every side; down is passive: as far as the droop allows
    in_cone = in_joint_cone(robot, theta, beta, passive=True)
    reached = in_cone & ((theta <= 0) | droop_ok(robot, theta, beta, g))
    tc, bc = clip_to_joint_cone(robot, theta, beta)
    # a down steer beyond the droop: hold the droop itself (found by bisection on theta)
    over = (tc > 0) & ~droop_ok(robot, tc, bc, g)
    if over.any():
        lo, hi = np.zeros(over.sum()), tc[over]
        go = g[:, over]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            ok = droop_ok(robot, mid, bc[over], go)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        tc[over] = lo
    tc = np.where(reached, theta, tc)
    bc = np.where(reached, beta, bc)
    cmd = tip_direction(tc, bc).T
    residual = np.arctan2(np.linalg.norm(np.cross(cmd, direction), axis=1),
                          np.einsum("ij,ij->i", cmd, direction))
    return tc, bc, reached, residual


def steer_vented(theta: Any) -> Any:
    """Whether a steer command of joint angle ``theta`` (rad, float or (T,)) is made with
    the body vented: an up steer (against gravity, ``theta < -LEVEL_TOLERANCE``) follows
    the paper's anti-gravity sequence (stop pressure, brace, steer up, pressurise;
    Sec. VII-C). bool or (T,) bool. The planner's brace rule and the supervisor's cycle
    (``mission.legs_from_plan``: the leg's ``vent``) both take it from here."""
    up = np.asarray(theta, dtype=float) < -LEVEL_TOLERANCE
    return bool(up) if up.ndim == 0 else up


def steer_pressure(robot: Robot, theta: Any) -> Any:
    """Body pressure (Pa, float or (T,)) a steer of joint angle ``theta`` (rad) is made at:
    :data:`UP_STEER_PRESSURE_PA` where :func:`steer_vented`, else the robot's
    ``operating_pressure``."""
    p = np.where(steer_vented(theta), UP_STEER_PRESSURE_PA, robot.operating_pressure)
    return float(p) if p.ndim == 0 else p


def _rolls_unbraced(robot: Robot, theta: np.ndarray, beta: np.ndarray, gravity: np.ndarray,
                    diameter: np.ndarray) -> np.ndarray:
    """(T,) bool: the unbraced body would roll out of tolerance for these steers
    (``not statics.unbraced_steer_ok``) at the pressure they are made at
    (:func:`steer_pressure`), evaluated once per distinct (theta, beta, gravity,
    diameter) row (bit patterns, :func:`_row_classes`): the rule is a function of the pose
    alone, elementwise. ``theta``, ``beta`` (T,) rad; ``gravity`` (T, 3) m/s^2 in frame
    {2}; ``diameter`` (T,) m."""
    rows = np.column_stack((theta, beta, gravity, diameter))
    first, inverse = _row_classes(rows.view(np.int64))
    uniq = rows[first]
    ok = unbraced_steer_ok(robot, uniq[:, 0], uniq[:, 1], uniq[:, 2:5], uniq[:, 5],
                           pressure_pa=steer_pressure(robot, uniq[:, 0]))
    return ~np.asarray(ok, dtype=bool)[inverse]


def _row_classes(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Classes of equal rows of an (R, C) int64 array: ``(first, inverse)``, the first row
    of each class and each row's class (as ``np.unique(rows, axis=0, return_index=True,
    return_inverse=True)``, in another class order). Rows are hashed into one integer, the
    hashes sorted once, and the classes checked row for row (a collision falls back to
    ``np.unique`` on the rows): exact, and much faster than sorting the rows."""
    u = np.ascontiguousarray(rows).view(np.uint64)
    h = np.full(len(u), 0xCBF29CE484222325, dtype=np.uint64)
    for j in range(u.shape[1]):                  # FNV-1a over the columns, wrapping
        h = (h ^ u[:, j]) * np.uint64(0x100000001B3)
    _, first, inverse = np.unique(h, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    if not np.array_equal(u[first][inverse], u):
        _, first, inverse = np.unique(u, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.ravel()
    return first, inverse


def _node_classes(counts: np.ndarray, first: np.ndarray, e_head: np.ndarray,
                  e_dia: np.ndarray) -> np.ndarray:
    """(N,) the representative of each node: the first node of identical geometry.

    Two nodes are alike when their pipe ends, in order, have bit-identical headings and
    diameters (compared as bit patterns, so -0.0 and 0.0 differ): every rule of
    :func:`_steering_rules` then gives the same rows. ``counts`` (N,) ends per node,
    ``first`` (N,) the first end of each (ends sorted by node); ``e_head`` (E, 3),
    ``e_dia`` (E,) m. A rule that comes to depend on anything else of a node or an end
    (a bend radius, a node kind) must add it to these columns, or nodes that differ in
    it would share answers (tests/planner/test_table_sharing.py compares with
    ``by_class=False``).
    """
    n = len(counts)
    bits = np.column_stack((np.ascontiguousarray(e_head).view(np.int64),
                            np.ascontiguousarray(e_dia).view(np.int64)[:, None]))
    rep_node = np.arange(n)
    for deg in np.unique(counts[counts > 1]).tolist():
        at = np.flatnonzero(counts == deg)
        index, inverse = _row_classes(bits[first[at][:, None] + np.arange(deg)].reshape(len(at), -1))
        rep_node[at] = at[index[inverse]]
    return rep_node


def _end_pairs(ends: np.ndarray, e_node: np.ndarray, counts: np.ndarray, first: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every ordered pair (in-end, out-end) at a node, in != out, for the in-ends ``ends``
    (in their order; the out-ends in node order). ``e_node`` (E,) sorted node of each end.

    Returns ``(ia, ib, node, ra, rank)``: the in- and out-end, their node, the in-end's
    place among the node's ends and the out-end's among the other ends (so the pair is
    number ``ra * (degree - 1) + rank`` of its node's, in node order).
    """
    node_e = e_node[ends]
    ra_e = ends - first[node_e]
    d = counts[node_e] - 1
    ia = np.repeat(ends, d)
    node = np.repeat(node_e, d)
    ra = np.repeat(ra_e, d)
    rank = np.arange(len(ia)) - np.repeat(np.cumsum(d) - d, d)
    ib = first[node] + rank + (rank >= ra)
    return ia, ib, node, ra, rank


def _steering_rules(robot: Robot, e_head: np.ndarray, e_dia: np.ndarray, e_count: np.ndarray,
                    ia: np.ndarray, ib: np.ndarray) -> tuple[np.ndarray, ...]:
    """The passive, steer, selection and brace rules of transitions (end ``ia`` -> end ``ib``).

    ``e_head`` (E, 3) unit heading leaving the node along each pipe end (world);
    ``e_dia`` (E,) m its pipe's diameter; ``e_count`` (E,) the number of ends at its node;
    ``ia``, ``ib`` (T,) end indices, grouped by ``ia`` (sorted). Returns ``(turn, kind,
    direction (T, 3), theta, beta, brace, blocked)`` as in :class:`TransitionTable`
    (``blocked``: only ``R_WORKSPACE`` and ``R_SELECT`` here).
    """
    t = len(ia)
    h_in, h_out = -e_head[ia], e_head[ib]
    cosang = np.clip(np.einsum("ij,ij->i", h_in, h_out), -1.0, 1.0)
    turn = np.arctan2(np.linalg.norm(np.cross(h_in, h_out), axis=1), cosang)
    # the way on an unsteered tip takes (vineplan.transitions, the simulator's rule too):
    # passive there, a steer elsewhere. With one way on (an elbow) the wall still guides
    # the tip and bounds its droop; at a junction it droops freely.
    kind = np.full(t, ACTIVE, dtype=np.int8)
    guided = np.where(e_count == 2, tip_play(robot, e_dia), np.inf)
    passive_tip = passive_tip_directions(robot, -e_head, None, guided)
    taken = branches_taken(robot, passive_tip, ia, h_out, e_dia[ib])
    kind[taken[taken >= 0]] = PASSIVE
    # steering, for active transitions: target direction in frame {2} of the incoming heading
    act = np.flatnonzero(kind == ACTIVE)
    direction = np.tile([0.0, 0.0, 1.0], (t, 1))
    gravity2 = np.zeros((t, 3))
    frames = device_frames(h_in[act])
    direction[act] = np.einsum("tji,tj->ti", frames, h_out[act])
    gravity2[act] = np.einsum("tji,j->ti", frames, np.array([0.0, 0.0, -STANDARD_GRAVITY]))
    theta = np.zeros(t)
    beta = np.zeros(t)
    blocked = np.zeros(t, dtype=np.int8)
    brace = np.zeros(t, dtype=bool)
    if len(act):
        tc, bc, reached, residual = steer_command(robot, direction[act], gravity2[act])
        theta[act], beta[act] = tc, bc
        compliant = ~reached & (residual <= robot.proximal_joint_limit + tol.angle)
        kind[act[compliant]] = COMPLIANT
        blocked[act[~reached & ~compliant]] = R_WORKSPACE
        cmd = tip_direction(tc, bc).T
        direction[act] = np.where(reached[:, None], direction[act], cmd)
        # the steered tip must clearly enter the branch it is steered to (the same rule
        # as a passive pass, with the commanded direction): else nothing selects it
        live = np.flatnonzero(blocked[act] == OK)
        if len(live):
            rows = act[live]
            world = np.einsum("tij,tj->ti", frames[live], cmd[live])
            g_start = np.searchsorted(ia, ia[rows], side="left")
            g_count = np.searchsorted(ia, ia[rows], side="right") - g_start
            grp = np.repeat(np.arange(len(rows)), g_count)
            cand = np.repeat(g_start, g_count) + (np.arange(g_count.sum())
                                                  - np.repeat(np.cumsum(g_count) - g_count, g_count))
            got = branches_taken(robot, world, grp, h_out[cand], e_dia[ib][cand],
                                 steered=True)
            hit = np.where(got >= 0, cand[np.maximum(got, 0)], -1)
            blocked[rows[hit != rows]] = R_SELECT
        # brace: steering up (against gravity) or in a plane tilted from the horizontal;
        # a level down steer within the droop is done by gravity and needs none
        normal = np.cross(h_in[act], h_out[act])
        nn = np.linalg.norm(normal, axis=1)
        tilted = (nn > 1e-9) & (np.abs(normal[:, 2]) < np.cos(HORIZONTAL_TOLERANCE) * nn)
        up = steer_vented(tc)
        by_gravity = (tc > LEVEL_TOLERANCE) & (np.abs(bc) <= LEVEL_TOLERANCE)
        # ... but only where the body, left unbraced, would roll out of tolerance
        # (statics.unbraced_steer_ok: roll equilibrium against the pipe's clearance) at
        # the pressure of the steer (an up steer vented: steer_pressure)
        # (asked only for the steers that would be braced, once per distinct pose: the
        # roll scan is a (256, T) grid, far the costliest rule on a big network)
        consider = np.flatnonzero(up | (tilted & ~by_gravity))
        if len(consider):
            brace[act[consider]] = _rolls_unbraced(robot, tc[consider], bc[consider],
                                                   gravity2[act[consider]],
                                                   e_dia[ia[act[consider]]])
    return turn, kind, direction, theta, beta, brace, blocked


def transition_table(network: Any, robot: Robot, pipes: PipeTable | None = None,
                     *, trivial_fit: float | None = None, by_class: bool = True) -> TransitionTable:
    """All transitions of ``network`` with the closed-form feasibility rules applied.

    ``trivial_fit`` (m): pipes at least this wide on both sides pass the geometry check
    without running it (default :func:`vineplan.manoeuvre.trivial_fit_diameter`).
    ``by_class``: solve the steering rules once per class of nodes of identical geometry
    (:func:`_node_classes`) and copy the answers, the same table bit for bit; False solves
    every node on its own (the reference the sharing is tested against).
    """
    from vineplan.manoeuvre import trivial_fit_diameter
    from vineplan.network.bend_radius import node_bend_radii

    pipes = pipe_table(network, robot) if pipes is None else pipes
    a = network_arrays(network)
    start, end, degree = a["start"], a["end"], a["degree"]
    m = len(start)
    lead, tail = _end_headings(a["points"], a["off"])
    # pipe ends: node, pipe, state leaving the node, state entering it, heading leaving
    e_node = np.concatenate((start, end))
    e_pipe = np.concatenate((np.arange(m), np.arange(m)))
    e_leave = np.concatenate((2 * np.arange(m), 2 * np.arange(m) + 1))
    e_enter = np.concatenate((2 * np.arange(m) + 1, 2 * np.arange(m)))
    e_head = np.concatenate((lead, tail))
    # a pipe drawn with no extent (EPANET pumps, valves) has no heading: it is blocked
    # anyway (pipe_table), give it a placeholder so the frames stay defined
    flat = np.linalg.norm(e_head, axis=1) < 0.5
    e_head[flat] = (0.0, 0.0, 1.0)
    order = np.argsort(e_node, kind="stable")
    e_node, e_pipe, e_leave, e_enter, e_head = (x[order] for x in (e_node, e_pipe, e_leave, e_enter, e_head))
    counts = np.bincount(e_node, minlength=len(degree))
    first = np.concatenate(([0], np.cumsum(counts)))[:-1]
    e_dia = pipes.diameter[e_pipe]
    # the rules depend on a node's geometry alone (its pipe ends' headings and
    # diameters): solved for one node of each class of identical nodes (a grid has a
    # handful), each transition then copies its counterpart's answer
    rep_node = _node_classes(counts, first, e_head, e_dia) if by_class else np.arange(len(counts))
    is_rep = rep_node == np.arange(len(counts))
    sub = np.flatnonzero(is_rep[e_node])          # ends of the representatives, node order
    emap = np.full(len(e_node), -1)
    emap[sub] = np.arange(len(sub))
    s_ia, s_ib = _end_pairs(sub, e_node, counts, first)[:2]
    rules = _steering_rules(robot, e_head[sub], e_dia[sub], counts[e_node[sub]], emap[s_ia],
                            emap[s_ib])
    pairs = np.where(is_rep, counts * (counts - 1), 0)   # the representatives' transitions
    rep_first = np.concatenate(([0], np.cumsum(pairs)))[:-1]
    # all transitions, in-end by in-end in the order of the state entering the node (the
    # table's order: sorted by src), out-ends in node order
    by_src = np.empty(len(e_enter), dtype=np.int64)
    by_src[e_enter] = np.arange(len(e_enter))
    ia, ib, node, ra, rank = _end_pairs(by_src, e_node, counts, first)
    src, dst = e_enter[ia], e_leave[ib]
    p_in, p_out = e_pipe[ia], e_pipe[ib]
    rep = rep_first[rep_node[node]] + ra * (counts[node] - 1) + rank
    turn, kind, direction, theta, beta, brace, blocked = (np.take(x, rep, axis=0) for x in rules)
    braced = np.flatnonzero(brace)          # where a brace is needed, it must be possible
    blocked[braced[(blocked[braced] == OK)
                   & (pipes.diameter[p_in[braced]] > robot.brace_diameter + tol.length)]] = R_BRACE
    if flat.any():
        no_heading = flat[ia] | flat[ib]
        blocked[(blocked == OK) & no_heading & ((pipes.blocked[p_in] == 0) & (pipes.blocked[p_out] == 0))] = R_GEOMETRY
    # capstan exponent of the bend at the node: the larger friction of the two pipes
    capstan = np.maximum(pipes.friction[p_in], pipes.friction[p_out]) * turn
    # geometry keys (turn deg, incoming mm, outgoing mm, bend radius mm, rounded down:
    # a smaller radius never fits better); every turn is checked, at nodes and at
    # vertices alike, except in junctions wide enough for every turn
    wide = trivial_fit_diameter(robot) if trivial_fit is None else trivial_fit
    needs = (np.minimum(pipes.diameter[p_in], pipes.diameter[p_out]) < wide) & (blocked == OK) \
        & (np.rint(np.degrees(turn)) > 0)
    geometry_key = np.full(len(ia), -1, dtype=np.int64)
    keys: tuple[tuple[int, int, int, int], ...] = ()
    if needs.any():
        d_in_mm = np.rint(pipes.diameter[p_in[needs]] * 1e3).astype(np.int64)
        d_out_mm = np.rint(pipes.diameter[p_out[needs]] * 1e3).astype(np.int64)
        turn_deg = np.rint(np.degrees(turn[needs])).astype(np.int64)
        radius_mm = np.floor(node_bend_radii(network)[node[needs]] * 1e3 + 1e-6).astype(np.int64)
        triple = np.column_stack((turn_deg, d_in_mm, d_out_mm, radius_mm))
        uniq, inverse = np.unique(triple, axis=0, return_inverse=True)
        geometry_key[needs] = inverse.ravel()
        keys = tuple(tuple(int(v) for v in row) for row in uniq)
    return TransitionTable(node, src, dst, turn, kind, direction, theta, beta, brace, capstan,
                           geometry_key, keys, blocked)


# --------------------------------------------------------------------------- along a route
def route_limits(robot: Robot) -> tuple[float, float]:
    """``(tail_length m, max capstan exponent sum(mu phi))`` the robot can grow through."""
    return robot.tail_length, max_total_turn(robot, friction=1.0)


def within_limits(limits: tuple[float, float], length: float, capstan_exponent: float) -> bool:
    """The route-limit test, written once: ``length`` (m) and ``sum(mu phi)`` within
    ``limits`` = :func:`route_limits` (tail length, capstan exponent), with the shared
    tolerances. Used by the searches, their pruning and the reasons alike."""
    return length <= limits[0] + tol.length and capstan_exponent <= limits[1] + 1e-12


def route_tension(robot: Robot, capstan_exponent: float) -> tuple[float, float]:
    """Tail tension (N) and growth pressure (Pa) after bends of ``sum(mu phi)`` = exponent."""
    tension = tail_tension(robot, capstan_exponent, friction=1.0)
    return tension, growth_pressure(robot, tension)


def route_reasons(robot: Robot, length: float, capstan_exponent: float) -> list[str]:
    """Why a route of this length (m) and capstan exponent is out of the robot's reach."""
    out = []
    limits = route_limits(robot)
    if not within_limits(limits, length, 0.0):
        out.append(f"route length {length:.3g} m > tail length {robot.tail_length:.3g} m")
    _, pressure = route_tension(robot, capstan_exponent)
    if not within_limits(limits, 0.0, capstan_exponent):
        out.append(f"growth pressure {pressure / 1e3:.3g} kPa > max pressure "
                   f"{robot.max_pressure / 1e3:.3g} kPa (capstan exponent {capstan_exponent:.3g})")
    return out


# --------------------------------------------------------------------------- reasons
def pipe_reason(robot: Robot, pipes: PipeTable, i: int) -> str | None:
    """Why pipe ``i`` cannot be entered, e.g. ``"40 mm < device 44 mm"``; None if it can."""
    code = int(pipes.blocked[i])
    if code == OK:
        return None
    if code == P_NARROW:
        return f"{pipes.diameter[i] * 1e3:.3g} mm < device {robot.outer_diameter * 1e3:.3g} mm"
    if code == P_FITTING:
        return "pump or valve, not a pipe the robot can grow through"
    return (f"{math.degrees(pipes.max_bend[i]):.3g} deg bend inside the pipe exceeds passive "
            f"conformance {math.degrees(passive_limit(robot)):.3g} deg")


def transition_reason(robot: Robot, table: TransitionTable, pipes: PipeTable, t: int,
                      geometry_detail: str = "", code: int | None = None) -> str | None:
    """Why transition ``t`` is infeasible, e.g. ``"90 deg turn F->PT exceeds 52.5 deg +
    compliance 52.5 deg"``; None if it is feasible by the closed-form rules. ``code``
    overrides the table's reason code (``R_GEOMETRY`` once the junction-fit search failed)."""
    code = int(table.blocked[t]) if code is None else int(code)
    turn = math.degrees(table.turn[t])
    q, qp = math.degrees(robot.joint_limit), math.degrees(robot.proximal_joint_limit)
    p_in, p_out = pipes.ids[table.src[t] // 2], pipes.ids[table.dst[t] // 2]
    if code == OK:
        return None
    if code == R_TURN:
        return f"{turn:.3g} deg turn {p_in}->{p_out} exceeds passive conformance {q + qp:.3g} deg"
    if code == R_WORKSPACE:
        return f"{turn:.3g} deg turn {p_in}->{p_out} exceeds {q:.3g} deg + compliance {qp:.3g} deg"
    if code == R_SELECT:
        return (f"the tip steered toward {p_out} ({turn:.3g} deg turn from {p_in}) would not "
                f"clearly enter it (another way on is as close, or nothing steers that way)")
    if code == R_BRACE:
        d = pipes.diameter[table.src[t] // 2] * 1e3
        return (f"brace needed to steer {p_in}->{p_out} but {p_in} is {d:.3g} mm > brace reach "
                f"{robot.brace_diameter * 1e3:.3g} mm")
    return f"rigid sections do not fit through the {turn:.3g} deg turn {p_in}->{p_out}" + \
        (f" ({geometry_detail})" if geometry_detail else "")


__all__ = [
    "ACTIVE",
    "AMBIGUITY_TOLERANCE",
    "COMPLIANT",
    "HORIZONTAL_TOLERANCE",
    "KIND_NAMES",
    "LEVEL_TOLERANCE",
    "PASSIVE",
    "R_SELECT",
    "UP_STEER_PRESSURE_PA",
    "PipeTable",
    "TransitionTable",
    "droop_ok",
    "network_arrays",
    "network_ends",
    "passive_limit",
    "pipe_reason",
    "pipe_table",
    "route_limits",
    "route_reasons",
    "route_tension",
    "steer_command",
    "steer_pressure",
    "steer_vented",
    "transition_reason",
    "transition_table",
    "within_limits",
]
