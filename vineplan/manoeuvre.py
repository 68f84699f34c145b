"""Does the tip fit through a junction? A small motion-planning problem, solved with OMPL.

Configuration ``q = (s, e, a1, a2)``: ``s`` (m) the advance of the proximal (passive)
soft joint along the route's centreline (incoming pipe, then outgoing pipe), ``e`` (m)
its offset across the pipe in the plane of the turn (the everted body behind it is
soft and lets it move off the centreline), ``a1`` the
proximal joint's bend relative to the centreline's tangent there and ``a2`` the distal
(active) joint's bend relative to the proximal rigid segment (rad), both in the plane
of the turn. The device's rigid sections are cylinders of the robot's
``outer_diameter``: rigid segment 2 (``proximal_length``) between the joints and the
tip container (``tip_length``) beyond the distal joint, each starting ``h`` from its
joint's centre; the everted body behind the proximal joint follows the centreline.

A configuration is valid while ``|a1| <= proximal_joint_limit``,
``|a2| <= joint_limit`` and neither cylinder collides (python-fcl) with the wall mesh
of the junction. The wall mesh is the mitred elbow of the two pipes
(:meth:`PipeNetwork.to_mesh` of a two-pipe network): other branches at a real junction
only open the wall, so this is conservative. OMPL's RRTConnect searches from the
straight device wholly in the incoming pipe to the straight device past the node in the
outgoing pipe. Results are cached by ``(turn deg, incoming mm, outgoing mm)`` and the
robot's geometry, so a network pays once per distinct junction shape; pipes at least
:func:`trivial_fit_diameter` wide on both sides fit without a search.

A sampling planner is probabilistically complete, not complete: a junction reported as
not fitting was not solved within the time budget (``detail`` says so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from vineplan.robot import Robot

#: planning time budget per junction shape (s), and collision-checking resolution
#: (fraction of the space's extent)
TIME_BUDGET = 0.5
RESOLUTION = 0.01


@dataclass(frozen=True)
class FitResult:
    """Outcome of one junction-fit search: ``fits``, the planner, and a ``detail`` text."""

    fits: bool
    turn_deg: int
    d_in_mm: int
    d_out_mm: int
    planner: str
    detail: str
    path: tuple[tuple[float, float, float, float], ...] = ()


def trivial_fit_diameter(robot: Robot) -> float:
    """Pipe diameter (m) from which every turn fits without a search.

    A rigid cylinder of length L and diameter d turns freely inside a ball of diameter
    sqrt(L^2 + d^2); the mitred junction of two pipes at least that wide contains such a
    ball at the node, and the soft body behind the proximal joint bends freely.
    """
    longest = max(robot.proximal_length, robot.tip_length)
    return math.hypot(longest, robot.outer_diameter)


def _rot_to(u: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking +z to the unit vector ``u`` (u in the x-z plane)."""
    ang = math.atan2(u[0], u[2])
    c, s = math.cos(ang), math.sin(ang)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def junction_fits(robot: Robot, turn_deg: int, d_in_mm: int, d_out_mm: int, *,
                  time_budget: float = TIME_BUDGET, seed: int = 1) -> FitResult:
    """Whether the rigid sections fit through a ``turn_deg`` junction of the given pipes.

    ``d_in_mm`` / ``d_out_mm``: inner diameters (mm, integers: the cache key);
    ``time_budget``: RRTConnect's time (s). ``seed``: OMPL honours it only before the
    process's first random draw, so results are reproducible only in a fresh process.
    """
    geometry = (robot.joint_half_height, robot.tip_length, robot.proximal_length,
                robot.outer_diameter, robot.joint_limit, robot.proximal_joint_limit)
    return _fits_cached(geometry, int(turn_deg), int(d_in_mm), int(d_out_mm), float(time_budget),
                        int(seed))


def junction_checker(geometry: tuple, turn_deg: int, d_in_mm: int, d_out_mm: int):
    """``(valid_q, s0, s1, e_max)``: the validity test of configurations (s, e, a1, a2)
    and the advance of the start and goal configurations, for one junction shape.

    ``geometry`` = (h, tip_length, proximal_length, outer_diameter, joint_limit,
    proximal_joint_limit), SI.
    """
    import fcl

    from vineplan.network import Node, Pipe, PipeNetwork

    h, l_tip, l_prox, d_dev, q_dist, q_prox = geometry
    phi = math.radians(turn_deg)
    r_dev = d_dev / 2.0
    reach = 2 * h + l_prox + h + l_tip          # proximal joint centre to tip end
    leg = 2.0 * reach + max(d_in_mm, d_out_mm) * 1e-3
    out_dir = np.array([math.sin(phi), 0.0, math.cos(phi)])
    net = PipeNetwork("junction", [Node("a", [0.0, 0.0, -leg]), Node("j", [0.0, 0.0, 0.0]),
                                   Node("b", (leg * out_dir).tolist())],
                      [Pipe("in", "a", "j", (), d_in_mm * 1e-3), Pipe("out", "j", "b", (), d_out_mm * 1e-3)])
    mesh = net.to_mesh(sections=24)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(mesh.vertices), len(mesh.faces))
    bvh.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int32))
    bvh.endModel()
    wall = fcl.CollisionObject(bvh, fcl.Transform())
    seg_prox = fcl.CollisionObject(fcl.Cylinder(r_dev, l_prox), fcl.Transform())
    seg_tip = fcl.CollisionObject(fcl.Cylinder(r_dev, l_tip), fcl.Transform())
    request = fcl.CollisionRequest()

    # the body's centreline rounds the corner on an arc of the narrower pipe's radius,
    # so the proximal joint's pose is continuous in s
    r_arc = min(d_in_mm, d_out_mm) * 1e-3 / 2.0
    cut = r_arc * math.tan(phi / 2.0)
    arc = r_arc * phi

    def centreline(s: float) -> tuple[np.ndarray, float]:
        if s <= leg - cut:
            return np.array([0.0, 0.0, s - leg]), 0.0
        if s >= leg - cut + arc:
            return (s - (leg - cut + arc) + cut) * out_dir, phi
        psi = (s - (leg - cut)) / r_arc           # on the arc, centre at (r_arc, 0, -cut)
        return np.array([r_arc - r_arc * math.cos(psi), 0.0, -cut + r_arc * math.sin(psi)]), psi

    def place(obj: fcl.CollisionObject, base: np.ndarray, ang: float, offset: float, length: float) -> None:
        u = np.array([math.sin(ang), 0.0, math.cos(ang)])
        obj.setTransform(fcl.Transform(_rot_to(u), base + (offset + length / 2.0) * u))

    r_in, r_out = d_in_mm * 5e-4, d_out_mm * 5e-4

    def inside(x: np.ndarray) -> bool:
        """Whether a point lies inside the pipes (either half-cylinder at the node); a
        rigid section wholly outside the tubes would not touch their walls either."""
        if x[2] <= 0.0 and math.hypot(x[0], x[1]) <= r_in:
            return True
        along = float(x @ out_dir)
        return along >= 0.0 and float(np.linalg.norm(x - along * out_dir)) <= r_out

    def valid_q(s: float, e: float, a1: float, a2: float) -> bool:
        if abs(a1) > q_prox or abs(a2) > q_dist:
            return False
        p, psi = centreline(s)
        p = p + e * np.array([math.cos(psi), 0.0, -math.sin(psi)])
        ang1 = psi + a1
        u1 = np.array([math.sin(ang1), 0.0, math.cos(ang1)])
        distal = p + (2 * h + l_prox) * u1
        ang2 = ang1 + a2
        tip_end = distal + (h + l_tip) * np.array([math.sin(ang2), 0.0, math.cos(ang2)])
        if not (inside(p) and inside(distal) and inside(tip_end)):
            return False
        place(seg_prox, p, ang1, h, l_prox)
        if fcl.collide(seg_prox, wall, request, fcl.CollisionResult()):
            return False
        place(seg_tip, distal, ang2, h, l_tip)
        return not fcl.collide(seg_tip, wall, request, fcl.CollisionResult())

    s0 = leg - reach - r_dev
    s1 = leg + reach + r_dev
    return valid_q, s0, s1, max(d_in_mm, d_out_mm) * 1e-3 / 2.0


@lru_cache(maxsize=4096)
def _fits_cached(geometry: tuple, turn_deg: int, d_in_mm: int, d_out_mm: int,
                 time_budget: float, seed: int) -> FitResult:
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    d_dev = geometry[3]
    q_dist, q_prox = geometry[4], geometry[5]
    valid_q, s0, s1, e_max = junction_checker(geometry, turn_deg, d_in_mm, d_out_mm)
    common = {"turn_deg": turn_deg, "d_in_mm": d_in_mm, "d_out_mm": d_out_mm, "planner": "RRTConnect"}
    if not valid_q(s0, 0.0, 0.0, 0.0):
        return FitResult(False, detail=f"the straight device ({d_dev * 1e3:.3g} mm) does not fit "
                         f"the {d_in_mm} mm incoming pipe", **common)
    if not valid_q(s1, 0.0, 0.0, 0.0):
        return FitResult(False, detail=f"the straight device ({d_dev * 1e3:.3g} mm) does not fit "
                         f"the {d_out_mm} mm outgoing pipe", **common)
    space = ob.RealVectorStateSpace(4)
    bounds = ob.RealVectorBounds(4)
    for i, (lo, hi) in enumerate(((s0, s1), (-e_max, e_max), (-q_prox, q_prox), (-q_dist, q_dist))):
        bounds.setLow(i, lo)
        bounds.setHigh(i, hi)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda st: valid_q(st[0], st[1], st[2], st[3]))
    start, goal = space.allocState(), space.allocState()
    for i, v in enumerate((s0, 0.0, 0.0, 0.0)):
        start[i] = v
    for i, v in enumerate((s1, 0.0, 0.0, 0.0)):
        goal[i] = v
    setup.setStartAndGoalStates(start, goal)
    si = setup.getSpaceInformation()
    si.setStateValidityCheckingResolution(RESOLUTION)
    setup.setPlanner(og.RRTConnect(si))
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    try:
        setup.solve(time_budget)
        solved = setup.haveExactSolutionPath()
        path = ()
        if solved:
            sol = setup.getSolutionPath()
            path = tuple(tuple(sol.getState(i)[j] for j in range(4))
                         for i in range(sol.getStateCount()))
    finally:
        ou.setLogLevel(level)
    if solved:
        return FitResult(True, detail="RRTConnect found a collision-free manoeuvre", path=path,
                         **common)
    return FitResult(False, detail=f"no collision-free manoeuvre found by RRTConnect in "
                     f"{time_budget:g} s", **common)


__all__ = ["TIME_BUDGET", "FitResult", "junction_fits", "trivial_fit_diameter"]
