"""Does the tip fit through a junction? Closed-form geometry first, then a small
motion-planning problem, solved with OMPL.

Every change of heading on a route (a node or a vertex inside a pipe) has a bend
radius (the network's ``bend_radius``, or its default by kind:
:mod:`vineplan.network.bend_radius`). A curved bend is decided in closed form
(:mod:`vineplan.bend_fit`: each rigid section as a chord of the bend); a sharp corner
(radius 0, or tighter than the device's :func:`curved_bend_min_radius`) by the search
below.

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

For a sharp corner: a configuration is valid while ``|a1| <= proximal_joint_limit``,
``|a2| <= joint_limit`` and neither cylinder collides (python-fcl) with the wall mesh
of the junction. The wall mesh is the mitred elbow of the two pipes
(:meth:`PipeNetwork.to_mesh` of a two-pipe network): other branches at a real junction
only open the wall, so this is conservative. OMPL's RRTConnect searches from the
straight device wholly in the incoming pipe to the straight device past the node in the
outgoing pipe.

**Deterministic and monotone by construction** (docs/planner.md, "Junction fit"):

* Geometry settles most shapes without sampling: a pipe narrower than the device cannot
  hold it (reject); pipes at least :func:`trivial_fit_diameter` wide on both sides let
  every turn pass (accept); a turn no larger than the longest rigid section's tilt in
  the narrower pipe passes any corner (accept); a curved bend whose rigid sections pass
  as chords passes (accept, :func:`vineplan.bend_fit.curved_bend_fit`).
* Otherwise the answer is read from the robot's *fit threshold*: for the narrower pipe
  ``m`` (mm, the conservative stand-in for both; rounded down to :data:`DIAMETER_STEP_MM`)
  the sharpest turn ``T(m)`` (deg, on a :data:`TURN_STEP_DEG` grid) through which the
  search succeeded, found by bisection over the turn grid with RRTConnect, a fixed seed
  and a budget of :data:`STATE_BUDGET` validity checks (a count: never a time budget),
  then made non-decreasing in ``m`` (``T(m) = max(T(m), T(m - step))``). A turn fits iff
  it is at most ``T(m)``: so if a turn fits, every gentler turn in the same or wider
  pipes fits too.
* Thresholds are cached on disk per robot geometry (``junction_fits.json`` in
  :func:`fit_cache_dir`: ``$VINEPLAN_CACHE_DIR`` or next to the IK's compiled cache),
  across plans and processes; a replan never repeats a search.

OMPL seeds every random generator from one seed generator that ``RNG.setSeed`` restarts;
a search is reproducible when that generator's first seed is the project's
(:data:`FIT_SEED`). Where the process had drawn random numbers before (the first seed
is then OMPL's own), the search runs in a fresh interpreter, so the answer never depends
on what ran before, on the machine or on its load.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vineplan.robot import Robot

#: validity checks one RRTConnect search may make (a count, never a time), the seed of
#: OMPL's generators, the grids of the fit threshold, and the collision-checking
#: resolution (fraction of the space's extent); TABLE_VERSION is part of the cache key
#: (2: thresholds over every turn, not only those beyond the joint limit; bend radii)
TABLE_VERSION = 2
STATE_BUDGET = 40000
FIT_SEED = 1
TURN_STEP_DEG = 5
DIAMETER_STEP_MM = 2
RESOLUTION = 0.01


@dataclass(frozen=True)
class FitResult:
    """Outcome of one junction-fit check: ``fits``, the deciding step (``planner``:
    "geometry", "bend" for the closed-form curved bend, "RRTConnect" for the sharp-corner
    search), a ``detail`` text, and the shape (turn deg, diameters mm, bend radius mm)."""

    fits: bool
    turn_deg: int
    d_in_mm: int
    d_out_mm: int
    planner: str
    detail: str
    path: tuple[tuple[float, float, float, float], ...] = ()
    radius_mm: int = 0


def trivial_fit_diameter(robot: Robot) -> float:
    """Pipe diameter (m) from which every turn fits without a search.

    A rigid cylinder of length L and diameter d turns freely inside a ball of diameter
    sqrt(L^2 + d^2); the mitred junction of two pipes at least that wide contains such a
    ball at the node, and the soft body behind the proximal joint bends freely.
    """
    longest = max(robot.proximal_length, robot.tip_length)
    return math.hypot(longest, robot.outer_diameter)


def curved_bend_min_radius(robot: Robot) -> float:
    """Least bend radius (m) modelled as a curved bend: half of
    :func:`trivial_fit_diameter`. Any pipe that needs a fit check is narrower than that
    diameter, so such a bend is no tighter than the pipe's own radius (a proper torus
    section); a tighter bend is taken as a sharp corner. A bound independent of the pipe
    keeps the answer monotone in the diameter."""
    return trivial_fit_diameter(robot) / 2.0


def _rot_to(u: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking +z to the unit vector ``u`` (u in the x-z plane)."""
    ang = math.atan2(u[0], u[2])
    c, s = math.cos(ang), math.sin(ang)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def robot_geometry(robot: Robot) -> tuple[float, ...]:
    """The robot's parameters the fit depends on: (h, tip_length, proximal_length,
    outer_diameter, joint_limit, proximal_joint_limit), SI."""
    return (robot.joint_half_height, robot.tip_length, robot.proximal_length,
            robot.outer_diameter, robot.joint_limit, robot.proximal_joint_limit)


def junction_fits(robot: Robot, turn_deg: int, d_in_mm: int, d_out_mm: int,
                  radius_mm: int = 0, *, budget: int = STATE_BUDGET) -> FitResult:
    """Whether the rigid sections fit through a ``turn_deg`` junction of the given pipes.

    ``d_in_mm`` / ``d_out_mm``: inner diameters (mm, integers: the cache key);
    ``radius_mm``: the bend's centreline radius (mm, a whole number, rounded down by the
    caller: 0 for a sharp corner); ``budget``: validity checks per search (see the
    module docstring for the rule). Deterministic: the same robot and shape give the
    same answer on any machine; monotone: a gentler turn, wider pipes or a larger radius
    never turn a fit into a refusal.
    """
    from vineplan.bend_fit import curved_bend_fit, section_tilt
    from vineplan.errors import InvalidInputError

    for name, v in (("turn_deg", turn_deg), ("d_in_mm", d_in_mm), ("d_out_mm", d_out_mm),
                    ("radius_mm", radius_mm), ("budget", budget)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer):
            raise InvalidInputError(name, v, "a whole number")
    if not 0 <= turn_deg <= 180:
        raise InvalidInputError("turn_deg", turn_deg, "a turn in [0, 180] deg")
    if radius_mm < 0:
        raise InvalidInputError("radius_mm", radius_mm, "a bend radius >= 0 mm (0: sharp)")
    if budget <= 0:
        raise InvalidInputError("budget", budget, "a positive number of validity checks")
    geometry = robot_geometry(robot)
    common = {"turn_deg": int(turn_deg), "d_in_mm": int(d_in_mm), "d_out_mm": int(d_out_mm),
              "radius_mm": int(radius_mm)}
    d_dev = geometry[3]
    narrow = min(d_in_mm, d_out_mm)
    if narrow * 1e-3 < d_dev - 1e-9:
        return FitResult(False, planner="geometry", detail=f"the device ({d_dev * 1e3:.3g} mm) "
                         f"does not fit the {narrow} mm pipe", **common)
    if narrow * 1e-3 >= trivial_fit_diameter(robot):
        return FitResult(True, planner="geometry", detail="pipes wider than the rigid sections' "
                         "diagonal: every turn passes", **common)
    longest = max(geometry[1], geometry[2])
    tilt = section_tilt(longest, d_dev, narrow * 1e-3)
    if math.radians(turn_deg) <= tilt + 1e-12:
        return FitResult(True, planner="geometry", detail=f"the turn is within the rigid "
                         f"sections' tilt in the {narrow} mm pipe ({math.degrees(tilt):.3g} deg)",
                         **common)
    bend = ""
    if radius_mm * 1e-3 >= curved_bend_min_radius(robot) - 1e-12:
        ok, bend = curved_bend_fit(geometry, math.radians(turn_deg), narrow * 1e-3,
                                   radius_mm * 1e-3)
        if ok:
            return FitResult(True, planner="bend", detail=bend, **common)
        bend = f"curved bend: {bend}; as a sharp corner: "
    elif radius_mm > 0:
        bend = (f"a {radius_mm} mm bend is tighter than "
                f"{curved_bend_min_radius(robot) * 1e3:.3g} mm: a sharp corner; ")
    m = _grid_diameter(geometry, narrow)
    limit = fit_threshold(geometry, m, int(budget))
    fits = int(turn_deg) <= limit
    detail = (f"{bend}sharpest turn through {m} mm pipes: {limit} deg (RRTConnect, seed "
              f"{FIT_SEED}, {int(budget)} validity checks per search, docs/planner.md)")
    return FitResult(fits, planner="RRTConnect", detail=detail, **common)


def _grid_diameter(geometry: tuple, narrow_mm: int) -> int:
    """The narrower pipe rounded down to the threshold's grid (mm): conservative."""
    base = math.ceil(geometry[3] * 1e3 - 1e-6)
    return base + DIAMETER_STEP_MM * ((int(narrow_mm) - base) // DIAMETER_STEP_MM)


def fit_cache_dir() -> Path:
    """Where the fit thresholds live: ``$VINEPLAN_CACHE_DIR``, else next to the IK's
    compiled cache (the parent of :func:`vineplan.ik.cache_dir`)."""
    env = os.environ.get("VINEPLAN_CACHE_DIR")
    if env:
        return Path(env)
    from vineplan.ik import cache_dir

    return cache_dir().parent


_LOCK = threading.Lock()
_MEMORY: dict[str, dict[str, int]] = {}


def clear_memory_cache() -> None:
    """Forget the thresholds held in this process (the disk cache stays): the state of a
    fresh process, for benchmarks."""
    with _LOCK:
        _MEMORY.clear()


def _geometry_key(geometry: tuple, budget: int) -> str:
    return json.dumps([round(float(v), 9) for v in geometry] + [budget, FIT_SEED, TURN_STEP_DEG,
                                                                 DIAMETER_STEP_MM, TABLE_VERSION])


def _cache_file() -> Path:
    return fit_cache_dir() / "junction_fits.json"


def _read_json(path: Path) -> dict[str, dict[str, int]]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _read_cache() -> dict[str, dict[str, int]]:
    return _read_json(_cache_file())


def _shipped() -> dict[str, dict[str, int]]:
    """Thresholds shipped with the package for the bundled robots' tip device
    (``vineplan/fit_thresholds.json``, computed by this very module: the same answers a
    cold computation gives, without its minutes)."""
    from importlib import resources

    return _read_json(Path(str(resources.files("vineplan") / "fit_thresholds.json")))


def _write_cache(key: str, table: dict[str, int]) -> None:
    """Merge ``table`` into the on-disk cache (atomic replace; a failure only costs time)."""
    path = _cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        data = _read_cache()
        data.setdefault(key, {}).update(table)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data, sort_keys=True), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass


def fit_threshold(geometry: tuple, m: int, budget: int = STATE_BUDGET) -> int:
    """Sharpest turn (deg, grid) that fits pipes of ``m`` mm, non-decreasing in ``m``.

    ``T(m) = max(raw(m), T(m - step))`` from the device's own diameter up; ``raw(m)``
    bisects the whole turn grid (0 if not even the first grid turn passes) with one
    deterministic search per probe. The threshold of a *sharp* corner: curved bends are
    decided in closed form (:func:`junction_fits`).
    """
    key = _geometry_key(geometry, budget)
    with _LOCK:
        table = _MEMORY.setdefault(key, {})
        if str(m) not in table:
            table.update(_shipped().get(key, {}))
            table.update(_read_cache().get(key, {}))
        if str(m) in table:
            return int(table[str(m)])
        base = math.ceil(geometry[3] * 1e3 - 1e-6)
        floor = 0
        best = floor
        new: dict[str, int] = {}
        for mm in range(base, m + 1, DIAMETER_STEP_MM):
            if str(mm) in table:
                best = max(best, int(table[str(mm)]))
                continue
            best = max(best, _raw_threshold(geometry, mm, budget, floor, best))
            table[str(mm)] = new[str(mm)] = best
        if new:
            _write_cache(key, new)
        return int(table[str(m)])


def _raw_threshold(geometry: tuple, m: int, budget: int, floor: int, known: int) -> int:
    """Bisection over the turn grid (deg) in ``(known, 180]``: the sharpest grid turn whose
    search succeeds, assuming success is monotone there (the caller makes it so)."""
    grid = list(range(TURN_STEP_DEG * (known // TURN_STEP_DEG + 1), 181, TURN_STEP_DEG))
    lo, hi = -1, len(grid)          # grid[lo] fits (or none), grid[hi] does not (or none)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if junction_search(geometry, grid[mid], m, m, budget)[0]:
            lo = mid
        else:
            hi = mid
    return grid[lo] if lo >= 0 else max(floor, known)


def seed_is_ours() -> bool:
    """Whether OMPL's seed generator starts at :data:`FIT_SEED` in this process (then a
    search here is reproducible; else it runs in a fresh interpreter)."""
    import ompl.util as ou

    from vineplan.ompl_log import ompl_log_level

    with ompl_log_level("none"):
        ou.RNG.setSeed(FIT_SEED)
        return ou.RNG.getSeed() == FIT_SEED


def junction_search(geometry: tuple, turn_deg: int, d_in_mm: int, d_out_mm: int, budget: int
                    ) -> tuple[bool, tuple]:
    """One deterministic RRTConnect search through one junction shape: ``(solved, path)``.

    ``geometry`` as :func:`robot_geometry` gives it (SI), ``turn_deg`` the turn (deg),
    ``d_in_mm``/``d_out_mm`` the pipes' diameters (mm), ``budget`` the validity checks
    the search may make (a count). ``path`` is a tuple of configurations (s, e, a1, a2)
    (m, m, rad, rad), empty when not solved. Runs in this process when OMPL's seed
    generator is ours, else in a fresh interpreter (see the module docstring): the same
    answer either way. :func:`fit_threshold` bisects with it."""
    if seed_is_ours():
        return _rrt_connect(geometry, turn_deg, d_in_mm, d_out_mm, budget)
    code = ("import json,sys; from vineplan.manoeuvre import _rrt_connect; "
            "a=json.loads(sys.argv[1]); ok,p=_rrt_connect(tuple(a[0]),*a[1:]); "
            "print(json.dumps([ok,p]))")
    arg = json.dumps([list(geometry), turn_deg, d_in_mm, d_out_mm, budget])
    done = subprocess.run([sys.executable, "-c", code, arg], capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        from vineplan.errors import SolverError

        raise SolverError(f"junction-fit search failed in a subprocess: {done.stderr.strip()[-300:]}")
    ok, path = json.loads(done.stdout.strip().splitlines()[-1])
    return bool(ok), tuple(tuple(p) for p in path)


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


def _rrt_connect(geometry: tuple, turn_deg: int, d_in_mm: int, d_out_mm: int,
                 budget: int) -> tuple[bool, tuple]:
    """RRTConnect from the straight device in the incoming pipe to the straight device
    past the node, ending after ``budget`` validity checks; (solved, path)."""
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    from vineplan.ompl_log import ompl_log_level

    q_dist, q_prox = geometry[4], geometry[5]
    valid_q, s0, s1, e_max = junction_checker(geometry, turn_deg, d_in_mm, d_out_mm)
    if not (valid_q(s0, 0.0, 0.0, 0.0) and valid_q(s1, 0.0, 0.0, 0.0)):
        return False, ()
    checks = [0]

    def valid(st) -> bool:
        checks[0] += 1
        return valid_q(st[0], st[1], st[2], st[3])

    with ompl_log_level("none"):
        ou.RNG.setSeed(FIT_SEED)           # restart OMPL's seed sequence for this search
        space = ob.RealVectorStateSpace(4)
        bounds = ob.RealVectorBounds(4)
        for i, (lo, hi) in enumerate(((s0, s1), (-e_max, e_max), (-q_prox, q_prox),
                                      (-q_dist, q_dist))):
            bounds.setLow(i, lo)
            bounds.setHigh(i, hi)
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(valid)
        start, goal = space.allocState(), space.allocState()
        for i, v in enumerate((s0, 0.0, 0.0, 0.0)):
            start[i] = v
        for i, v in enumerate((s1, 0.0, 0.0, 0.0)):
            goal[i] = v
        setup.setStartAndGoalStates(start, goal)
        si = setup.getSpaceInformation()
        si.setStateValidityCheckingResolution(RESOLUTION)
        setup.setPlanner(og.RRTConnect(si))
        setup.setup()
        setup.solve(ob.PlannerTerminationCondition(lambda: checks[0] >= budget))
        solved = setup.haveExactSolutionPath()
        path: tuple = ()
        if solved:
            sol = setup.getSolutionPath()
            path = tuple(tuple(sol.getState(i)[j] for j in range(4))
                         for i in range(sol.getStateCount()))
    return bool(solved), path


__all__ = [
    "DIAMETER_STEP_MM",
    "FIT_SEED",
    "STATE_BUDGET",
    "TABLE_VERSION",
    "TURN_STEP_DEG",
    "FitResult",
    "clear_memory_cache",
    "curved_bend_min_radius",
    "fit_cache_dir",
    "fit_threshold",
    "junction_fits",
    "junction_search",
    "robot_geometry",
    "seed_is_ours",
    "trivial_fit_diameter",
]
