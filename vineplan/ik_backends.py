"""The IK's solvers (the *methods*) and its search strategy.

Two solvers for the problem of :mod:`vineplan.ik_problem`: ``"ipopt"`` and ``"fast"``
(CasADi's ``sqpmethod`` with the ``qrqp`` QP solver, generated as C, compiled once per
robot with the machine's C compiler and cached on disk). :class:`Engine` holds one
backend's solvers for one robot; :func:`search` is the strategy (closed form first,
then seeds, grid starts, branch restarts and a second opinion) and returns a
:class:`Run`, from which :func:`vineplan.ik.solve_ik` builds its result.

Thread safety: every compiled function is called through a :class:`BufferedFunction`,
which owns its numpy buffers and a lock and copies its results out before releasing it;
all IPOPT calls also share one lock (its linear solver keeps global state). An engine
has no other mutable state, so any number of threads may search at once.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import shutil
import subprocess
import tempfile
import threading
from dataclasses import fields
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vineplan.allocation import tension_candidates
from vineplan.errors import SolverError
from vineplan.ik_problem import EVALUATE_NAME, NG, NX, IKProblem, Pose, ik_problem
from vineplan.kinematics import (
    angle_between,
    clip_to_joint_cone,
    in_joint_cone,
    joint_angles_from_direction,
    tip_direction,
)
from vineplan.robot import Robot
from vineplan.tolerances import tol

#: points per axis of the joint grid that seeds targets outside the workspace
GRID_SEEDS = 25
#: how many of its poses nearest the target start a solve, at least this far apart (rad)
GRID_STARTS = 3
GRID_SEPARATION = 0.2
#: primal (scaled torque, rad) and dual feasibility accepted as converged: 1e-7 of the
#: largest tendon torque is 1.2e-8 N*m (next to a tendon's contact point IPOPT's own
#: row scaling leaves ~1.4e-8 of unscaled residual where it reports success)
PRIMAL_TOL = 1e-7
DUAL_TOL = 1e-6
#: bump when the formulation changes: part of the on-disk cache key of the fast backend
FORMULATION_VERSION = "ik-4"
#: a target this close (sin of the angle) to straight back has no azimuth: every pose on
#: the cone's edge is equally near, so the closed form does not decide it
NO_AZIMUTH = 1e-9

_log = logging.getLogger("vineplan.ik")  # the IK's logger: the CLI shows its progress lines

#: one lock for every IPOPT call in the process: its linear solver (MUMPS) is not reentrant
_IPOPT_LOCK = threading.Lock()

State = tuple[np.ndarray, np.ndarray, np.ndarray]


def bind_buffers(function: Any) -> tuple[list[np.ndarray], list[np.ndarray], Any, Any]:
    """``(inputs, outputs, buffer, evaluate)``: one numpy array per input and per output
    of the CasADi ``function``, bound to its evaluation buffer; ``evaluate()`` runs it on
    them in place (keep ``buffer`` alive while using ``evaluate``)."""
    inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
    outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
    buf, evaluate = function.buffer()
    for i, a in enumerate(inputs):
        buf.set_arg(i, memoryview(a))
    for i, r in enumerate(outputs):
        buf.set_res(i, memoryview(r))
    return inputs, outputs, buf, evaluate


class BufferedFunction:
    """A CasADi Function called through numpy buffers it owns, under its own lock.

    No DM conversion per call; the results are copied out before the lock is released,
    so concurrent callers never see each other's buffers.
    """

    def __init__(self, function: Any, lock: threading.Lock | None = None):
        self.function = function
        self._args, self._res, self._buf, self._eval = bind_buffers(function)
        self._lock = threading.Lock() if lock is None else lock

    def set_constant(self, index: int, value: np.ndarray) -> None:
        """Fix input ``index`` once (the bounds); later calls pass None for it."""
        with self._lock:
            self._args[index][:] = value

    def __call__(self, *inputs: np.ndarray | None, stats: bool = False
                 ) -> tuple[list[np.ndarray], dict | None]:
        """Evaluate (an input given as None keeps its buffer's value); returns copies of
        the results and, if ``stats``, the solver's statistics of this very call."""
        with self._lock:
            for a, v in zip(self._args, inputs, strict=False):
                if v is not None:
                    a[:] = v
            self._eval()
            return [r.copy() for r in self._res], (self._buf.stats() if stats else None)


class Run(NamedTuple):
    """One local solve (or the closed form): its verdict, the solver state for warm
    starts (x, lam_x, lam_g) and the pose at its x."""

    reached: bool
    converged: bool
    error: float
    status: str
    state: State
    pose: Pose


class Engine:
    """One backend's solvers for one robot, and the moves the search strategy makes."""

    def __init__(self, problem: IKProblem, backend: str, cold: Any, warm: Any,
                 evaluate: Any, fallback: Engine | None = None):
        self.problem = problem
        self.robot = problem.robot
        self.backend = backend
        self.fallback = fallback
        lock = _IPOPT_LOCK if backend == "ipopt" else threading.Lock()
        self._solvers = {"cold": BufferedFunction(cold, lock)}
        self._solvers["warm"] = self._solvers["cold"] if warm is cold else BufferedFunction(warm, lock)
        for solver in self._solvers.values():  # the bounds never change: set them once
            for i, b in enumerate((problem.lbx, problem.ubx, problem.lbg, problem.ubg), start=2):
                solver.set_constant(i, b)
        self._evaluate = BufferedFunction(evaluate)
        self._zeros = (np.zeros(NX), np.zeros(NG))
        axis = np.linspace(-self.robot.joint_limit, self.robot.joint_limit, GRID_SEEDS)
        grid = np.array([(t, b) for t in axis for b in axis])
        self._grid = grid[in_joint_cone(self.robot, grid[:, 0], grid[:, 1], passive=True)]
        self._grid_directions = tip_direction(self._grid[:, 0], self._grid[:, 1]).T

    # ------------------------------------------------------------------ evaluations
    def zero_multipliers(self) -> tuple[np.ndarray, np.ndarray]:
        """Fresh zero multipliers (lam_x (NX,), lam_g (NG,)) for a start of one's own."""
        return np.zeros(NX), np.zeros(NG)

    def pose(self, x: np.ndarray, p: np.ndarray) -> Pose:
        """The :class:`Pose` at the joint angles of ``x``."""
        return Pose.from_flat(self._evaluate(x, p, *self._zeros)[0][1])

    def closed_form(self, target: np.ndarray, p: np.ndarray) -> Run | None:
        """The exact answer when it exists: the target's closed-form angles, clipped onto
        the joint cone's edge at the same azimuth (the direction on the cone nearest the
        target), if tensions in bounds hold them. That pose minimises the direction error
        over the whole cone, so over the feasible poses too: the first level's global
        optimum; its least-effort tensions are the second level's. None otherwise (the
        statics bind: droop, payload, torque), or for a target straight back."""
        tx, ty, tz = target.tolist()
        if math.hypot(tx, ty) < NO_AZIMUTH and tz < 0:
            return None
        x = np.zeros(NX)
        # the closed-form inverse of the direction formula (unit target), in plain floats
        x[0:2] = clip_to_joint_cone(self.robot, -math.atan2(ty, math.hypot(tx, tz)), math.atan2(tx, tz))
        pose = self.pose(x, p)
        if not pose.holds:
            return None
        x[2:5] = pose.tensions / self.problem.f_max
        error = angle_between(pose.direction, target)
        return Run(error <= tol.angle, True, error, "Solve_Succeeded", (x, *self._zeros), pose)

    # ------------------------------------------------------------------ solves
    def run(self, kind: str, state: State, p: np.ndarray, target: np.ndarray) -> Run:
        """One local solve with the ``"cold"`` or ``"warm"`` solver from ``state``."""
        x0, lam_x0, lam_g0 = state
        pr = self.problem
        ipopt = self.backend == "ipopt"
        (x, _, _, lam_x, lam_g, _), stats = self._solvers[kind](
            x0, p, None, None, None, None, lam_x0, lam_g0, stats=ipopt)
        x = np.minimum(np.maximum(x, pr.lbx), pr.ubx)  # IPOPT relaxes bounds by ~1e-8
        # ... and constraints by ~1e-10: an answer is never outside the joint cone
        x[0], x[1] = clip_to_joint_cone(self.robot, float(x[0]), float(x[1]))
        (kkt, flat), _ = self._evaluate(x, p, lam_x, lam_g)
        primal, dual = kkt.tolist()
        kkt_ok = primal <= PRIMAL_TOL and dual <= DUAL_TOL
        if stats is not None:
            status = str(stats["return_status"])
            converged = bool(stats["success"]) and kkt_ok
        else:
            converged = kkt_ok
            status = "Solve_Succeeded" if kkt_ok else "Not_Converged"
        if not kkt_ok:
            status += f" (KKT: primal infeasibility {primal:.2g}, dual infeasibility {dual:.2g})"
        pose = Pose.from_flat(flat)
        error = angle_between(pose.direction, target)
        return Run(converged and error <= tol.angle, converged, error, status, (x, lam_x, lam_g), pose)

    def attempt(self, kind: str, state: State, p: np.ndarray, target: np.ndarray) -> Run:
        """One solve; when the SQP fails (its QPs can, far from a solution), the
        interior-point solver of the fallback engine retries from the same start."""
        run = self.run(kind, state, p, target)
        if run.converged or self.fallback is None:
            return run
        alt = self.fallback.run("cold", state, p, target)
        return alt._replace(status=f"{run.status}; ipopt from the same start: {alt.status}")

    def local(self, state: State, p: np.ndarray, target: np.ndarray) -> Run:
        """One solve by IPOPT's warm-start solver (this engine's, or its fallback's) from
        ``state``: its barrier starts low (``mu_init`` 1e-9), so it stays in the start's
        basin where the cold one, started at IPOPT's default barrier, can leave it."""
        return (self.fallback or self).run("warm", state, p, target)

    # ------------------------------------------------------------------ starts
    def seed(self, target: np.ndarray, p: np.ndarray) -> State:
        """The closed form clipped to the joint cone, with its least-effort tensions."""
        x0 = np.zeros(NX)
        x0[0:2] = clip_to_joint_cone(self.robot, *joint_angles_from_direction(target))
        pose = self.pose(x0, p)
        f_lo = self.problem.lbx[2]
        x0[2:5] = pose.tensions / self.problem.f_max if pose.holds else (f_lo, f_lo, max(0.1, f_lo))
        return x0, *self._zeros

    def grid_seeds(self, target: np.ndarray, p: np.ndarray):
        """The GRID_STARTS poses of a coarse grid of the cone that hold in equilibrium and
        point nearest the target (several: ties and neighbouring basins, e.g. mirror images)."""
        order = np.argsort(-(self._grid_directions @ target), kind="stable")
        chosen: list[np.ndarray] = []
        for i in order:
            if any(np.max(np.abs(self._grid[i] - c)) < GRID_SEPARATION for c in chosen):
                continue
            x0 = np.zeros(NX)
            x0[0:2] = self._grid[i]
            pose = self.pose(x0, p)
            if pose.holds:
                x0[2:5] = pose.tensions / self.problem.f_max
                yield x0, *self._zeros
                chosen.append(self._grid[i])
                if len(chosen) == GRID_STARTS:
                    return

    def branch_restart(self, x: np.ndarray, p: np.ndarray) -> State | None:
        """The same pose with the tensions of the other branch, if there is one."""
        pose = self.pose(x, p)
        f_max = self.problem.f_max
        found = tension_candidates(pose.jacobian, pose.needed, f_max,
                                   self.robot.antagonist_pretension, self.robot.min_tension)
        if not found:
            return None
        f_hat = max((f for _, f in found), key=lambda f: float(np.max(np.abs(f - x[2:5] * f_max))))
        f_hat = f_hat / f_max
        if np.max(np.abs(f_hat - x[2:5])) <= 1e-3:
            return None
        x0 = x.copy()
        # a little inside the tension box, so an interior-point start is not pinned to
        # the bound that this branch has just left
        x0[2:5] = np.clip(f_hat, max(0.01, self.problem.lbx[2] + 0.01), 0.99)
        return x0, *self._zeros


# ----------------------------------------------------------------------------- strategy
def better(a: Run, b: Run) -> bool:
    """Whether run ``a`` beats run ``b``: converged first, then smaller angle error."""
    return (a.converged, -a.error) > (b.converged, -b.error)


#: the left-right mirror (frame {2}'s x -> -x) of a target (3,) and of the parameters
#: p = (target, gravity moment) (6,); of x = (theta, beta, f_right, f_left, f_up): the
#: permutation and signs below
MIRROR_TARGET = np.array([-1.0, 1.0, 1.0])
MIRROR_P = np.array([-1.0, 1.0, 1.0, -1.0, 1.0, 1.0])
MIRROR_X_ORDER = np.array([0, 1, 3, 2, 4])
MIRROR_X_SIGN = np.array([1.0, -1.0, 1.0, 1.0, 1.0])


def search(engine: Engine, target: np.ndarray, p: np.ndarray, warm: State | None, *,
           second_opinion: Engine | None = None, cross_check: bool = True,
           global_search: bool = True) -> Run:
    """The best :class:`Run` for ``target``: :func:`search_side` on the problem's
    right-hand side.

    The device is left-right symmetric (the right and left tendons are mirror images,
    the up tendon and the centre of mass lie in the mirror plane): mirroring target and
    gravity (x -> -x in frame {2}) mirrors the answer (beta -> -beta, right and left
    tendons swapped). A local solver is not mirror-symmetric in floating point, so a cold
    solve of a left-hand problem (target x < 0, or x = 0 with gravity's x < 0) is solved
    as its mirror image and mirrored back: the two sides then give the same answer by
    construction (make fuzz found mirrored problems whose local searches ended in
    different optima). Warm starts keep their own side (the earlier answer's basin).
    ``global_search``: see :func:`search_side`.
    """
    if warm is None and (target[0] < 0.0 or (target[0] == 0.0 and p[3] < 0.0)):
        run = search_side(engine, target * MIRROR_TARGET, p * MIRROR_P, None,
                          second_opinion=second_opinion, cross_check=cross_check,
                          global_search=global_search)
        return _mirrored(engine, run, target, p)
    return search_side(engine, target, p, warm, second_opinion=second_opinion,
                       cross_check=cross_check, global_search=global_search)


def _mirrored(engine: Engine, run: Run, target: np.ndarray, p: np.ndarray) -> Run:
    """The mirror image of ``run`` (a run of the mirrored problem) as a run of the
    problem (``target``, ``p``): mirrored joint angles and tensions, the pose evaluated
    there, the multipliers left to the next solve (zero, like any cold start)."""
    x = run.state[0][MIRROR_X_ORDER] * MIRROR_X_SIGN
    pose = engine.pose(x, p)
    error = angle_between(pose.direction, target)
    return Run(run.reached, run.converged, error, run.status, (x, *engine.zero_multipliers()), pose)


def search_side(engine: Engine, target: np.ndarray, p: np.ndarray, warm: State | None, *,
                second_opinion: Engine | None = None, cross_check: bool = True,
                global_search: bool = True) -> Run:
    """The search strategy of one solve, on the problem as given: the best
    :class:`Run` for ``target``.

    ``target`` (3,) unit in frame {2}, ``p`` the problem's parameters, ``warm`` the solver
    state of an earlier answer or None. The closed form decides whenever it holds in
    equilibrium (exact, global). Otherwise: the warm start, then the seed from the clipped
    closed form; outside the workspace (cold) also the grid starts nearest the target
    (and, when the nearest one's solve slid into another basin, a local solve from it
    by :meth:`Engine.local`), a restart on the other tension branch; for the compiled
    SQP (an engine with a ``fallback``), when ``cross_check``, one IPOPT solve from the
    seed; for IPOPT the ``second_opinion`` engine's search finished by this one's
    solver. The best run (:func:`better`) of all of them is the answer. ``global_search=False`` stops after
    the seed's solve (a bounded local answer: the nearest pose of the seed's basin; the
    planner uses it where the statics already settle that the target is unreachable).
    """
    exact = engine.closed_form(target, p)
    if exact is not None:
        return exact
    best = None
    if warm is not None:
        best = engine.attempt("warm", warm, p, target)
    if best is None or not best.converged:
        seeded = engine.attempt("cold", engine.seed(target, p), p, target)
        if best is None or better(seeded, best):
            best = seeded
    if not global_search:
        return best
    if warm is None and not best.reached:
        # outside the workspace the problem is non-convex (the droop boundary bends,
        # targets behind the tip have saddles): also start from the reachable grid
        # poses nearest the target
        seeds = list(engine.grid_seeds(target, p))
        slid = False
        for i, seed in enumerate(seeds):
            gridded = engine.attempt("cold", seed, p, target)
            if i == 0:
                slid = float(np.max(np.abs(gridded.state[0][:2] - seed[0][:2]))) > GRID_SEPARATION
            if better(gridded, best):
                best = gridded
        if slid:
            # the nearest holding grid pose's cold solve ended in another basin: along a
            # flat stretch of the boundary (a tendon at its limit, the target behind the
            # tip) the boundary's error can have shallow minima 1e-4 rad apart, and the
            # cold barrier path (or the SQP's regularised steps) slides past the one next
            # to the start; IPOPT's warm solver (barrier started low) stays in its basin
            local = engine.local(seeds[0], p, target)
            if better(local, best):
                best = local
    if best.converged and not best.reached:
        # the tensions that hold a pose can form two intervals (the antagonist product):
        # restart on the least-effort branch, which may slide further
        restart = engine.branch_restart(best.state[0], p)
        if restart is not None:
            branched = engine.attempt("cold", restart, p, target)
            if better(branched, best):
                best = branched
    if warm is None and not best.reached and cross_check and engine.fallback is not None:
        # the compiled SQP's active-set steps and IPOPT's barrier path leave the seed for
        # different basins (straight back, the SQP slides down the droop's symmetry line
        # where IPOPT breaks sideways to a contact point): one IPOPT solve from the seed
        # as well, kept when it is nearer
        alt = engine.fallback.run("cold", engine.seed(target, p), p, target)
        if better(alt, best):
            best = alt._replace(status=f"{alt.status} (IPOPT from the seed; the compiled "
                                       f"SQP's starts: {best.error - alt.error:.3g} rad farther)")
    if warm is None and not best.reached and second_opinion is not None:
        best = _second_opinion(engine, second_opinion, best, target, p)
    return best


def _second_opinion(engine: Engine, other: Engine, best: Run, target: np.ndarray,
                    p: np.ndarray) -> Run:
    """Outside the workspace IPOPT's barrier can lead it from the seed into another
    basin than an active-set SQP takes (e.g. onto the torque limit instead of the joint
    limit): run the other engine's search, let this engine finish from its answer, and
    keep the better KKT point."""
    sqp = search_side(other, target, p, None, cross_check=False)  # this engine's seed run is done
    if not sqp.converged or not better(sqp, best):
        return best
    finished = engine.run("cold", sqp.state, p, target)
    if better(finished, best) and not better(sqp, finished):
        return finished
    # IPOPT's barrier can leave even the SQP's KKT point for its own basin: the SQP's
    # answer passed the same KKT check, so it stands, and the status says whose it is
    return sqp._replace(status=f"Solve_Succeeded (compiled SQP; IPOPT's own starts: "
                               f"{best.status}, {best.error - sqp.error:.3g} rad farther)")


# ----------------------------------------------------------------------------- building
_ENGINES_LOCK = threading.Lock()


def engine(robot: Robot, backend: str) -> Engine:
    """The engine of ``backend`` for ``robot``, built (and for "fast" compiled) once."""
    with _ENGINES_LOCK:  # two threads never build (or compile) the same engine twice
        return _build_engine(robot, backend)


@lru_cache(maxsize=32)
def _build_engine(robot: Robot, backend: str) -> Engine:
    problem = ik_problem(robot)
    if backend == "ipopt":
        return Engine(problem, backend, _ipopt(problem, warm=False), _ipopt(problem, warm=True),
                      problem.evaluate)
    solver, evaluate = compiled_sqp(problem)
    return Engine(problem, backend, solver, solver, evaluate, fallback=_build_engine(robot, "ipopt"))


def _ipopt(problem: IKProblem, warm: bool) -> Any:
    import casadi as ca

    opts: dict[str, Any] = {
        "expand": True, "print_time": False,
        "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-10,
        "ipopt.max_iter": 200,
        # start where the seed is (IPOPT's default pushes it 1 % into the box): seeds on
        # a bound are often next to a narrow sliver of feasible poses
        "ipopt.bound_push": 1e-8, "ipopt.bound_frac": 1e-8,
    }
    if warm:
        opts.update({
            # a warm start sits next to the answer: start the barrier low, stop at 1e-8
            # (the KKT check still applies); ~3 iterations instead of ~6 on a sweep
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-9, "ipopt.tol": 1e-8,
            "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9,
            "ipopt.warm_start_slack_bound_push": 1e-9,
        })
    return ca.nlpsol("vineplan_ik_ipopt", "ipopt", problem.nlp, opts)


_SQP_OPTIONS: dict[str, Any] = {
    "expand": True, "print_time": False, "print_header": False, "print_iteration": False,
    "print_status": False, "qpsol": "qrqp", "tol_pr": 1e-10, "tol_du": 1e-9, "max_iter": 50,
    # the direction error is concave for targets behind the tip: convexify the QPs
    "convexify_strategy": "regularize", "convexify_margin": 1e-6,
    "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                      "error_on_fail": False},
}
_CFLAGS = ("-O3", "-fPIC", "-shared")


def compiled_sqp(problem: IKProblem) -> tuple[Any, Any]:
    """sqpmethod + qrqp generated as C, compiled, cached on disk by a hash of the problem.

    Returns the solver and the problem's ``evaluate`` function, both from the library."""
    import casadi as ca

    # the key covers the robot's parameters and the problem itself (its expressions and
    # bounds), so a changed model or formulation never loads a stale library
    key = hashlib.sha256(repr((
        FORMULATION_VERSION, ca.__version__, sorted(_SQP_OPTIONS.items(), key=str), _CFLAGS,
        [(f.name, getattr(problem.robot, f.name)) for f in fields(problem.robot) if f.compare],
        str(problem.nlp["f"]), str(problem.nlp["g"]), str(problem.evaluate),
        [str(e) for e in problem.evaluate.call(problem.evaluate.sx_in())],
        [b.tolist() for b in (problem.lbx, problem.ubx, problem.lbg, problem.ubg)],
    )).encode()).hexdigest()[:20]
    name = "vineplan_ik_fast"
    library = cache_dir() / f"{name}_{key}.so"
    if not library.is_file():
        _log.info("compiling the fast IK solver for robot %r (first use of this model; "
                  "cached in %s)", problem.robot.name, library.parent)
        solver = ca.nlpsol(name, "sqpmethod", problem.nlp, _SQP_OPTIONS)
        compile_library([solver, problem.evaluate], name, library)
    return ca.external(name, str(library)), ca.external(EVALUATE_NAME, str(library))


def cache_dir() -> Path:
    """Where compiled solvers live: $VINEPLAN_CACHE_DIR, else the user cache dir."""
    env = os.environ.get("VINEPLAN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "vineplan" / "ik"


def compile_library(functions: list, name: str, library: Path, *,
                    user: str = "the 'fast' IK backend",
                    instead: str = "use backend='ipopt'") -> None:
    """Generate C for the CasADi ``functions`` and compile it with $CC (default gcc) into
    the shared ``library`` (atomically: a concurrent process sees all or nothing), no
    network needed. ``user`` and ``instead`` name the caller and its alternative in the
    :class:`~vineplan.errors.SolverError` raised when there is no compiler or it fails."""
    import casadi as ca

    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        raise SolverError(f"{user} compiles generated C but the compiler "
                          f"{compiler!r} was not found (install gcc or set CC), or "
                          f"{instead}")
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for function in functions:
            gen.add(function)
        gen.generate(str(tmp) + os.sep)  # prefix: the folder, no chdir (threads share the cwd)
        out = Path(tmp) / library.name
        cmd = [compiler, *_CFLAGS, str(Path(tmp) / f"{name}.c"), "-o", str(out), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise SolverError(f"compiling {user} failed ({' '.join(cmd)}): "
                              f"{done.stderr.strip()[:500]}")
        os.replace(out, library)  # atomic: a concurrent process sees all or nothing


__all__ = ["BufferedFunction", "Engine", "Run", "better", "bind_buffers", "cache_dir", "compile_library",
           "compiled_sqp",
           "engine", "search", "search_side"]
