"""Inverse kinematics and tendon allocation: a wanted tip direction -> spool angles.

The problem (one per robot, built once, see :func:`ik_problem`): decision variables
``x = [theta, beta, F0/Fmax, F1/Fmax, F2/Fmax]``,
parameters ``p = [d_target (3), M g (3)]`` with ``M`` the tip's first mass moment
(kg*m, payload included) and ``g`` gravity in frame {2}. Constraints: joint bounds,
tendons only pull and stay below the motors' holding limit, the quasi-static torque
balance of the tip section (:func:`vineplan.statics.equilibrium_residual`) and the
antagonist rule ``F0 F1 <= P^2``.
Objective: ``|d(theta, beta) - d_target|^2`` first, then least tendon effort (the
lexicographic order is explained in docs/ik.md).

Two solvers for the same problem: ``"ipopt"`` (the default) and ``"fast"`` (CasADi's
``sqpmethod`` with the ``qrqp`` QP solver, generated as C, compiled once per robot with
the machine's C compiler and cached on disk). :func:`solve_ik` returns an
:class:`IKSolution`; an unreachable target is a result (``reachable=False`` and
``limiting`` says why), a solve that did not converge says so in ``status``.

>>> import vineplan
>>> sol = vineplan.solve_ik(vineplan.load_robot(), [0.3, 0.2, 1.0])
>>> sol.reachable, sol.error < 1e-6, sol.limiting
(True, True, ())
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
import time
from dataclasses import dataclass, field, fields, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vineplan.allocation import (
    CasadiOps,
    least_effort_tensions,
    least_of,
    tension_candidates,
    tension_ends,
)
from vineplan.errors import InvalidInputError, SolverError
from vineplan.kinematics import (
    angle_between,
    as_direction,
    joint_angles_from_direction,
    spool_angles,
    tendon_jacobian,
    tip_direction,
    unit_joint_angles,
)
from vineplan.robot import Robot
from vineplan.statics import (
    equilibrium_residual,
    gravity_moment,
    gravity_torque,
    motor_torques,
    stiffness_torque,
    roll_equilibrium,
    roll_rotate,
    tension_limit,
    validate_gravity,
)
from vineplan.tolerances import tol

_log = logging.getLogger(__name__)

#: the solver backends of :func:`solve_ik`
BACKENDS = ("ipopt", "fast")

#: weight of the effort term against the direction term (see docs/ik.md): small enough
#: that it moves the angles by far less than tol.angle, the exact least-effort tensions
#: are then recovered by :func:`vineplan.allocation.least_effort_tensions` at the solved angles
EFFORT_WEIGHT = 1e-8
#: points per axis of the joint grid that seeds targets outside the workspace
GRID_SEEDS = 25
#: how many of its poses nearest the target start a solve, at least this far apart (rad)
GRID_STARTS = 3
GRID_SEPARATION = 0.2
#: a polished answer farther (rad) from the NLP's than this drops the NLP's multipliers
POLISH_RADIUS = 1e-4
#: primal (scaled torque, rad) and dual feasibility accepted as converged
PRIMAL_TOL = 1e-8
DUAL_TOL = 1e-6
#: a tension (as a fraction of the limit) this close to a bound is "at the bound"
TENSION_ACTIVE = 1e-6
#: an angle (rad) this close to the joint limit is "at the limit"
JOINT_ACTIVE = 1e-6
EVALUATE_NAME = "vineplan_ik_evaluate"
#: bump when the formulation changes: part of the on-disk cache key of the fast backend
FORMULATION_VERSION = "ik-1"

_NX, _NP, _NG = 5, 6, 3


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class IKSolution:
    """Result of :func:`solve_ik`. SI units, radians, arrays in frame {2} and motor order.

    ``theta``, ``beta`` : joint angles (rad). ``spool_angles`` : (3,) rad from the straight
    calibrated pose, the angles that keep each tendon exactly taut. ``tendon_tensions`` :
    (3,) N, ``motor_torques`` : (3,) N*m holding torque at each spool. ``direction`` :
    (3,) achieved unit tip direction, ``target`` : (3,) the normalised request, ``error``
    : angle between them (rad). ``reachable`` : converged and ``error <= tol.angle``.
    ``limiting`` : active limits among ``"joint"``, ``"torque"``, ``"gravity"`` (the up
    tendon is slack and the tip cannot droop further); an unreachable answer with none
    active names why the target itself cannot be held (:func:`target_limits`), so it is
    never empty when ``reachable`` is False. ``status`` :
    the solver's status text, ``converged`` whether the KKT conditions hold,
    ``solve_time`` : wall time of the call (s).
    """

    theta: float
    beta: float
    spool_angles: np.ndarray
    tendon_tensions: np.ndarray
    motor_torques: np.ndarray
    direction: np.ndarray
    target: np.ndarray
    error: float
    reachable: bool
    converged: bool
    limiting: tuple[str, ...]
    status: str
    backend: str
    solve_time: float
    #: solver state (x, lam_x, lam_g) for warm starts; not part of the public result
    solver_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, repr=False)
    #: roll (rad) of the unbraced body at this command (``braced=False``; 0 when braced);
    #: then ``direction``, ``target`` and ``error`` are in the pipe's frame
    roll: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain JSON types (floats, lists, strings), SI units and radians."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "solver_state":
                continue
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value = [float(v) for v in value]
            elif isinstance(value, tuple):
                value = list(value)
            elif isinstance(value, float | np.floating):
                value = float(value)
            out[f.name] = value
        return out


# ----------------------------------------------------------------------------- entry point
def solve_ik(
    robot: Robot,
    direction: Any,
    *,
    gravity: Any = None,
    payload: float = 0.0,
    backend: str = "ipopt",
    warm_start: IKSolution | None = None,
    braced: bool = True,
) -> IKSolution:
    """Joint angles, spool angles and least-effort tendon tensions for a tip direction.

    ``direction`` : (3,) float in frame {2}, any length > 0 (normalised here).
    ``gravity`` : (3,) m/s^2 in frame {2}, default device horizontal (along -y).
    ``payload`` : extra mass (kg) at the tip, >= 0. ``backend`` : one of
    :data:`BACKENDS`. ``warm_start`` : a previous :class:`IKSolution` to start from.
    ``braced`` : False when the brace is retracted: the body then rolls under the steer
    (:func:`vineplan.statics.roll_equilibrium`), ``direction`` and ``gravity`` are in the
    pipe's frame, and the answer is the command that, after the roll it causes, points
    the tip at the target (``roll`` says how far the body rolled); ``"roll"`` in
    ``limiting`` when the roll prevents it.

    Never raises for an unreachable target (see ``reachable`` and ``limiting``); raises
    :class:`~vineplan.errors.InvalidInputError` for malformed input.
    """
    start = time.perf_counter()
    target = _unit(direction)
    g = validate_gravity(gravity)
    if isinstance(payload, bool) or not isinstance(payload, int | float | np.number) \
            or not math.isfinite(payload) or payload < 0:
        raise InvalidInputError("payload", payload, "a finite mass >= 0 kg")
    if backend not in BACKENDS:
        raise InvalidInputError("backend", backend, f"one of: {', '.join(BACKENDS)}")
    if warm_start is not None and not isinstance(warm_start, IKSolution):
        raise InvalidInputError("warm_start", type(warm_start).__name__,
                                "None or an IKSolution from an earlier solve_ik call")
    engine = _engine(robot, backend)
    if not braced:
        return _solve_unbraced(engine, robot, target, g, float(payload), warm_start, start)
    p = np.concatenate([target, gravity_moment(robot, float(payload)) * g])
    sol = engine.solve(target, p, warm_start, start)
    if not sol.reachable and not sol.limiting:  # no bound is active where it stopped: say
        # why the target itself cannot be held (an unreachable answer always names its limit)
        sol = replace(sol, limiting=target_limits(robot, target, g, float(payload)))
    return sol


#: fixed-point steps of the unbraced solve (command -> roll -> command in the rolled frame)
ROLL_ITERATIONS = 30


def _solve_unbraced(engine: _Engine, robot: Robot, target: np.ndarray, g: np.ndarray,
                    payload: float, warm: IKSolution | None, start: float) -> IKSolution:
    """Braced solves in the rolled device frame until the roll they cause stops changing."""
    phi, sol, moved = (0.0 if warm is None else warm.roll), warm, math.inf
    for _ in range(ROLL_ITERATIONS):
        # pipe-frame vectors seen from the device rolled by phi: rotate by -phi
        t_dev, g_dev = roll_rotate(-phi, target), roll_rotate(-phi, g)
        p = np.concatenate([t_dev, gravity_moment(robot, payload) * g_dev])
        sol = engine.solve(t_dev, p, sol, start)
        new = roll_equilibrium(robot, sol.theta, sol.beta, g, payload=payload)
        moved, phi = abs(new.roll - phi), new.roll
        if moved <= tol.angle or new.rolled_over:
            break
    direction = roll_rotate(phi, sol.direction)
    error = angle_between(direction, target)
    settled = moved <= tol.angle and not new.rolled_over
    reachable = sol.reachable and settled and error <= tol.angle
    limiting = sol.limiting
    if not reachable:  # is it the roll? the braced device would reach the target
        p0 = np.concatenate([target, gravity_moment(robot, payload) * g])
        if engine.solve(target, p0, None, start).reachable:
            limiting = limiting + ("roll",)
    return replace(sol, direction=direction, target=target, error=error, reachable=reachable,
                   limiting=limiting, roll=phi, solve_time=time.perf_counter() - start)


# ----------------------------------------------------------------------------- problem
@dataclass(frozen=True)
class IKProblem:
    """The parametric NLP of one robot as CasADi expressions and numeric bounds.

    ``nlp`` : dict(x, p, f, g) of SX. ``evaluate`` : Function (x, p, lam_x, lam_g) ->
    (``[primal, dual]`` infeasibility of the KKT conditions, the pose at x, the pose at
    the closed-form angles of the target preceded by those two angles), a pose being
    ``[direction (3), spool angles (3), tendon Jacobian (3, 2) column-major (6), tendon
    torque needed for balance (2)]``.
    """

    robot: Robot
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    f_max: float
    torque_scale: float
    evaluate: Any


@lru_cache(maxsize=32)
def ik_problem(robot: Robot) -> IKProblem:
    """Build (once per robot) the IK problem from the kinematics and statics modules."""
    import casadi as ca

    f_max = tension_limit(robot)
    torque_scale = f_max * robot.r  # largest torque one tendon can exert, N*m
    # The statics functions are linear in the tip's mass moment M; evaluating them on a
    # copy of the robot whose moment is 1 kg*m lets the parameter carry M g, so payload
    # and gravity are parameters and one solver serves every call.
    unit_moment = robot.with_(tip_mass=1.0, com_distance=1.0)
    x = ca.SX.sym("x", _NX)
    p = ca.SX.sym("p", _NP)
    theta, beta, f_hat = x[0], x[1], x[2:5]
    target, moment_gravity = p[0:3], p[3:6]
    d = tip_direction(theta, beta, xp=ca)
    residual = equilibrium_residual(unit_moment, theta, beta, f_max * f_hat,
                                    gravity=moment_gravity, payload=0.0, xp=ca)
    g = ca.vertcat(residual / torque_scale, f_hat[0] * f_hat[1])
    f = ca.sumsqr(d - target) + EFFORT_WEIGHT * ca.sumsqr(f_hat)
    lim = robot.joint_limit
    pre = (robot.antagonist_pretension / f_max) ** 2
    lbx = np.array([-lim, -lim, 0.0, 0.0, 0.0])
    ubx = np.array([lim, lim, 1.0, 1.0, 1.0])
    lbg = np.array([0.0, 0.0, -np.inf])
    ubg = np.array([0.0, 0.0, pre])

    lam_x, lam_g = ca.SX.sym("lam_x", _NX), ca.SX.sym("lam_g", _NG)
    primal = ca.vertcat(ca.fmax(0, g - ca.DM(ubg)), ca.fmax(0, ca.DM(lbg) - g),
                        ca.fmax(0, x - ca.DM(ubx)), ca.fmax(0, ca.DM(lbx) - x))
    dual = ca.gradient(f, x) + ca.jtimes(g, x, lam_g, True) + lam_x

    ops = CasadiOps(ca)

    def pose(t, b):  # direction, spool angles, moment arms, tendon torque for balance,
        # whether tensions hold it and the least-effort ones (the second objective level)
        needed = -equilibrium_residual(unit_moment, t, b, ca.DM.zeros(3),
                                       gravity=moment_gravity, payload=0.0, xp=ca)
        jac = tendon_jacobian(robot, t, b, xp=ca)
        rows = [[jac[i, 0], jac[i, 1]] for i in range(3)]
        ok, tensions = least_of(tension_ends(rows, [needed[0], needed[1]], f_max,
                                             robot.antagonist_pretension, ops), ops)
        return ca.vertcat(tip_direction(t, b, xp=ca), spool_angles(robot, t, b, xp=ca),
                          ca.vec(jac), needed, ok, *tensions)

    # the closed-form inverse of the direction formula, for the polish
    theta_c, beta_c = unit_joint_angles(target, xp=ca)
    evaluate = ca.Function(
        EVALUATE_NAME, [x, p, lam_x, lam_g],
        [ca.vertcat(ca.mmax(primal), ca.mmax(ca.fabs(dual))), ca.densify(pose(theta, beta)),
         ca.densify(ca.vertcat(theta_c, beta_c, pose(theta_c, beta_c)))])
    return IKProblem(robot, {"x": x, "p": p, "f": f, "g": g}, lbx, ubx, lbg, ubg, f_max,
                     torque_scale, evaluate)


# ----------------------------------------------------------------------------- solvers
class _Buffered:
    """A CasADi Function called through numpy buffers: no DM conversion per call."""

    def __init__(self, function: Any):
        self.function = function
        self.args = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self.res = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._buf, self._eval = function.buffer()
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *inputs: np.ndarray | None) -> list[np.ndarray]:
        """Evaluate; an input given as None keeps the value already in its buffer."""
        for a, v in zip(self.args, inputs, strict=False):
            if v is not None:
                a[:] = v
        self._eval()
        return self.res

    def stats(self) -> dict:
        return self._buf.stats()


class _Run(NamedTuple):
    """One local solve: its verdict, the solver state for warm starts and the evaluation
    (pose at x, closed-form pose of the target) the result is built from."""

    reached: bool
    converged: bool
    error: float
    status: str
    state: tuple[np.ndarray, np.ndarray, np.ndarray]
    here: np.ndarray
    closed: np.ndarray


class _Engine:
    """One backend's solver for one robot: seeds, solves, polishes, builds the result."""

    def __init__(self, problem: IKProblem, backend: str, cold: Any, warm: Any,
                 fallback: _Engine | None = None, evaluate: Any = None):
        self.problem = problem
        self.fallback = fallback
        self.backend = backend
        self._cold = _Buffered(cold)
        self._warm = _Buffered(warm) if warm is not cold else self._cold
        bounds = (problem.lbx, problem.ubx, problem.lbg, problem.ubg)
        for solver in (self._cold, self._warm):  # the bounds never change: set them once
            for i, b in enumerate(bounds, start=2):
                solver.args[i][:] = b
        self._stats = backend == "ipopt"
        self._evaluate = _Buffered(problem.evaluate if evaluate is None else evaluate)
        self._zeros = (np.zeros(_NX), np.zeros(_NG))
        self._lock = threading.Lock()
        lim = problem.robot.joint_limit
        self._lim = lim
        axis = np.linspace(-lim, lim, GRID_SEEDS)
        self._grid = np.array([(t, b) for t in axis for b in axis])
        self._grid_directions = tip_direction(self._grid[:, 0], self._grid[:, 1]).T
        self._pre = problem.robot.antagonist_pretension

    def solve(self, target: np.ndarray, p: np.ndarray, warm: IKSolution | None,
              start: float) -> IKSolution:
        with self._lock:
            best = self._search(target, p, warm)
        if warm is None and not best.reached and self.backend == "ipopt":
            best = self._sqp_second_opinion(best, target, p)
        return self._result(best, target, p, start)

    def _search(self, target: np.ndarray, p: np.ndarray, warm: IKSolution | None) -> _Run:
        """The starts of one solve (call with the lock held); the best local solve."""
        best = None
        if warm is not None and warm.solver_state is not None:
            best = self._attempt(self._warm, warm.solver_state, p, target)
        # seed from the closed form clipped to the joint limits: always when cold, and
        # when a warm start did not converge
        if best is None or not best.converged:
            seeded = self._attempt(self._cold, self._seed(target, p), p, target)
            if best is None or _better(seeded, best):
                best = seeded
        if warm is None and not best.reached:
            # outside the workspace the problem is non-convex (the droop boundary
            # bends, targets behind the tip have saddles): also start from the
            # reachable grid poses nearest the target
            for seed in self._grid_seeds(target, p):
                gridded = self._attempt(self._cold, seed, p, target)
                if _better(gridded, best):
                    best = gridded
        if best.converged and not best.reached:
            # the tensions that hold a pose can form two intervals (the antagonist
            # product): restart on the least-effort branch, which may slide further
            restart = self._branch_restart(best.state[0], p)
            if restart is not None:
                branched = self._attempt(self._cold, restart, p, target)
                if _better(branched, best):
                    best = branched
        return best

    def _sqp_second_opinion(self, best: _Run, target: np.ndarray, p: np.ndarray) -> _Run:
        """Outside the workspace IPOPT's barrier can lead it from the seed into another
        basin than an active-set SQP takes (e.g. onto the torque limit instead of the
        joint limit): run the compiled SQP's starts, let IPOPT finish from its answer,
        and keep the better KKT point. Called without this engine's lock held; it never
        holds both engines' locks at once (the fast engine takes IPOPT's lock for its
        fallback)."""
        try:
            fast = _engine(self.problem.robot, "fast")
        except SolverError:  # no C compiler: IPOPT's own starts are all there is
            return best
        with fast._lock:  # the fast engine's own starts (its IPOPT fallback takes our lock)
            sqp = fast._search(target, p, None)
        if not sqp.converged or not _better(sqp, best):
            return best
        with self._lock:
            finished = self._run(self._cold, sqp.state, p, target)
        if _better(finished, best) and not _better(sqp, finished):
            return finished
        # IPOPT's barrier can leave even the SQP's KKT point for its own basin: the SQP's
        # answer passed the same KKT check, so it stands, and the status says whose it is
        return sqp._replace(status=f"Solve_Succeeded (compiled SQP; IPOPT's own starts: "
                                   f"{best.status}, {best.error - sqp.error:.3g} rad farther)")

    def _pose(self, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tendon moment arms (3, 2) and the tendon torque (2,) balance needs at x."""
        here = self._evaluate(x, p, *self._zeros)[1]
        return here[6:12].reshape(2, 3).T, here[12:14]

    def _least_effort(self, x: np.ndarray, p: np.ndarray) -> np.ndarray | None:
        """Least-effort tensions (3,) N holding the angles of x, or None."""
        here = self._evaluate(x, p, *self._zeros)[1]
        return here[15:18].copy() if here[14] > 0.5 else None

    def _branch_restart(self, x: np.ndarray, p: np.ndarray):
        """The same pose with the tensions of the other branch, if there is one."""
        jac, needed = self._pose(x, p)
        found = tension_candidates(jac, needed, self.problem.f_max, self._pre)
        if not found:
            return None
        f_hat = max((f for _, f in found), key=lambda f: float(np.max(np.abs(f - x[2:5] * self.problem.f_max))))
        f_hat = f_hat / self.problem.f_max
        if np.max(np.abs(f_hat - x[2:5])) <= 1e-3:
            return None
        x0 = x.copy()
        # a little inside the tension box, so an interior-point start is not pinned to
        # the bound that this branch has just left
        x0[2:5] = np.clip(f_hat, 0.01, 0.99)
        return x0, np.zeros(_NX), np.zeros(_NG)

    def _attempt(self, solver: _Buffered, state, p: np.ndarray, target: np.ndarray) -> _Run:
        """One solve; when the SQP fails (its QPs can, far from a solution), the
        interior-point solver of the fallback engine retries from the same start."""
        run = self._run(solver, state, p, target)
        if run.converged or self.fallback is None:
            return run
        fb = self.fallback
        with fb._lock:
            alt = fb._run(fb._cold, state, p, target)
        return alt._replace(status=f"{run.status}; ipopt from the same start: {alt.status}")

    def _grid_seeds(self, target: np.ndarray, p: np.ndarray):
        """The GRID_STARTS poses of a coarse joint grid that hold in equilibrium and point
        nearest the target (several: ties and neighbouring basins, e.g. mirror images)."""
        order = np.argsort(-(self._grid_directions @ target), kind="stable")
        chosen: list[np.ndarray] = []
        for i in order:
            if any(np.max(np.abs(self._grid[i] - c)) < GRID_SEPARATION for c in chosen):
                continue
            x0 = np.zeros(_NX)
            x0[0:2] = self._grid[i]
            tensions = self._least_effort(x0, p)
            if tensions is not None:
                x0[2:5] = tensions / self.problem.f_max
                yield x0, np.zeros(_NX), np.zeros(_NG)
                chosen.append(self._grid[i])
                if len(chosen) == GRID_STARTS:
                    return

    def _seed(self, target: np.ndarray, p: np.ndarray):
        theta, beta = joint_angles_from_direction(target)
        x0 = np.zeros(_NX)
        x0[0] = min(max(theta, -self._lim), self._lim)
        x0[1] = min(max(beta, -self._lim), self._lim)
        tensions = self._least_effort(x0, p)
        x0[2:5] = (0.0, 0.0, 0.1) if tensions is None else tensions / self.problem.f_max
        return x0, np.zeros(_NX), np.zeros(_NG)

    def _run(self, solver: _Buffered, state, p: np.ndarray, target: np.ndarray) -> _Run:
        x0, lam_x0, lam_g0 = state
        pr = self.problem
        x, _, _, lam_x, lam_g, _ = solver(x0, p, None, None, None, None, lam_x0, lam_g0)
        x = np.minimum(np.maximum(x, pr.lbx), pr.ubx)  # IPOPT relaxes bounds by ~1e-8
        lam_x, lam_g = lam_x.copy(), lam_g.copy()
        kkt, here, closed = (a.copy() for a in self._evaluate(x, p, lam_x, lam_g))
        primal, dual = kkt.tolist()
        kkt_ok = primal <= PRIMAL_TOL and dual <= DUAL_TOL
        if self._stats:
            stats = solver.stats()
            status = str(stats["return_status"])
            converged = bool(stats["success"]) and kkt_ok
        else:
            converged = kkt_ok
            status = "Solve_Succeeded" if kkt_ok else "Not_Converged"
        if not kkt_ok:
            status += f" (KKT: primal infeasibility {primal:.2g}, dual infeasibility {dual:.2g})"
        error = angle_between(here[0:3], target)
        return _Run(converged and error <= tol.angle, converged, error, status,
                    (x, lam_x, lam_g), here, closed)

    def _result(self, best: _Run, target: np.ndarray, p: np.ndarray, start: float) -> IKSolution:
        converged, error, status, state = best.converged, best.error, best.status, best.state
        here, closed = best.here, best.closed
        pr = self.problem
        x = state[0]
        theta, beta = float(x[0]), float(x[1])
        tensions = None
        theta_c, beta_c = closed[0:2].tolist()
        if converged and abs(theta_c) <= self._lim and abs(beta_c) <= self._lim and closed[16] > 0.5:
            # polish: the closed-form inverse of the direction formula holds in
            # equilibrium (within the joint limits, tensions within bounds and the
            # antagonist rule), so it is the exact, global answer of the first level.
            # Next to the target this removes the ~1e-5 rad an interior-point solve
            # stops short where a tension sits at a degenerate bound; farther away the
            # NLP found a local optimum and the warm start restarts from the exact pose.
            theta, beta, here = theta_c, beta_c, closed[2:]
            tensions = here[15:18].copy()
            if error > POLISH_RADIUS:
                x_exact = np.concatenate([[theta_c, beta_c], tensions / pr.f_max])
                state = (x_exact, np.zeros(_NX), np.zeros(_NG))
            error = angle_between(here[0:3], target)
        direction, spool = here[0:3].copy(), here[3:6].copy()
        if converged and tensions is None and here[14] > 0.5:
            # second level of the lexicographic objective, exactly: least effort at the
            # angles the first level chose (least_effort_tensions, compiled)
            tensions = here[15:18].copy()
        if tensions is None:
            tensions = pr.f_max * x[2:5]
            f0, f1 = tensions[0], tensions[1]
            if f0 * f1 > self._pre**2:
                # a non-converged iterate may co-contract: never report tensions that
                # break the antagonist rule (relax the weaker of the pair)
                tensions[int(f0 > f1)] = self._pre**2 / max(f0, f1)
        reachable = converged and error <= tol.angle
        limiting = active_limits(theta, beta, tensions, direction, target,
                                 joint_limit=self._lim, f_max=pr.f_max, reached=reachable)
        torques = motor_torques(pr.robot, tensions)
        for a in (spool, tensions, direction, torques, target):
            a.setflags(write=False)
        return IKSolution(
            theta=theta, beta=beta, spool_angles=spool, tendon_tensions=tensions,
            motor_torques=torques, direction=direction, target=target, error=error,
            reachable=reachable, converged=converged, limiting=limiting,
            status=status, backend=self.backend,
            solve_time=time.perf_counter() - start, solver_state=state,
        )


def _unit(direction: Any) -> np.ndarray:
    """The normalised target; :func:`as_direction` validates and words every error, this
    only skips its array machinery for the common case (a finite float (3,) array),
    which matters in a 1 kHz loop."""
    if type(direction) is np.ndarray and direction.shape == (3,) and direction.dtype == np.float64:
        x, y, z = direction.tolist()
        n = math.sqrt(x * x + y * y + z * z)
        if math.isfinite(n) and n > 1e-12:
            return np.array((x / n, y / n, z / n))
    return as_direction(direction)


def _better(a: _Run, b: _Run) -> bool:
    """Whether run ``a`` beats run ``b``: converged first, then smaller angle error."""
    return (a.converged, -a.error) > (b.converged, -b.error)


@lru_cache(maxsize=32)
def _engine(robot: Robot, backend: str) -> _Engine:
    problem = ik_problem(robot)
    if backend == "ipopt":
        return _Engine(problem, backend, _ipopt(problem, warm=False), _ipopt(problem, warm=True))
    solver, evaluate = _fast_solver(problem)
    return _Engine(problem, backend, solver, solver, fallback=_engine(robot, "ipopt"),
                   evaluate=evaluate)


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


def _fast_solver(problem: IKProblem) -> tuple[Any, Any]:
    """sqpmethod + qrqp generated as C, compiled, cached on disk by a hash of the robot.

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
        _compile([solver, problem.evaluate], name, library)
    return ca.external(name, str(library)), ca.external(EVALUATE_NAME, str(library))


def cache_dir() -> Path:
    """Where compiled solvers live: $VINEPLAN_CACHE_DIR, else the user cache dir."""
    env = os.environ.get("VINEPLAN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "vineplan" / "ik"


def _compile(functions: list, name: str, library: Path) -> None:
    import casadi as ca

    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        raise SolverError(f"the 'fast' IK backend compiles generated C but the compiler "
                          f"{compiler!r} was not found (install gcc or set CC), or use "
                          f"backend='ipopt'")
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
            raise SolverError(f"compiling the 'fast' IK backend failed ({' '.join(cmd)}): "
                              f"{done.stderr.strip()[:500]}")
        os.replace(out, library)  # atomic: a concurrent process sees all or nothing


# ----------------------------------------------------------------------------- pure functions
def active_limits(theta: float, beta: float, tensions: np.ndarray, direction: np.ndarray,
                  target: np.ndarray, *, joint_limit: float, f_max: float,
                  reached: bool) -> tuple[str, ...]:
    """Which limits bind at a solution: ``"joint"``, ``"torque"``, ``"gravity"``.

    ``"joint"`` : a joint angle at its limit. ``"torque"`` : a tendon at the motors'
    holding limit. ``"gravity"`` : the target was not reached, it lies lower (-y in frame
    {2}) than the achieved direction and the up tendon is slack: the tip already hangs as
    far as gravity and the joint's stiffness let it (there is no down tendon).
    """
    out = []
    if max(abs(theta), abs(beta)) >= joint_limit - JOINT_ACTIVE:
        out.append("joint")
    if max(tensions.tolist()) >= f_max * (1.0 - TENSION_ACTIVE):
        out.append("torque")
    if not reached and tensions[2] <= f_max * TENSION_ACTIVE and target[1] < direction[1]:
        out.append("gravity")
    return tuple(out)


def target_limits(robot: Robot, target: np.ndarray, gravity: np.ndarray,
                  payload: float = 0.0) -> tuple[str, ...]:
    """Why the pose pointing exactly at ``target`` cannot be held, for an unreachable
    answer that stopped where no bound is active (:func:`active_limits` found none).

    ``target`` : (3,) unit direction in frame {2}; ``gravity`` : (3,) m/s^2 in frame {2};
    ``payload`` : kg. At the target's closed-form joint angles: ``"joint"`` beyond the
    joint limit; ``"torque"`` held only by tensions above the motors' holding limit;
    ``"antagonist"`` only by co-contracting the right/left pair beyond its pretension;
    ``"gravity"`` by no pulling tendons at all (gravity and the joint's stiffness would
    need a push, e.g. a tip bent up while it points up with a payload: there is no down
    tendon); ``"solver"`` the target can be held and the solver stopped short of it.
    """
    theta, beta = (float(a) for a in unit_joint_angles(np.asarray(target, dtype=float)))
    if max(abs(theta), abs(beta)) > robot.joint_limit:
        return ("joint",)
    needed = -(gravity_torque(robot, theta, beta, gravity, payload)
               + stiffness_torque(robot, theta, beta))
    jac = tendon_jacobian(robot, theta, beta)
    f_max, pre, unlimited = tension_limit(robot), robot.antagonist_pretension, 1e12
    if least_effort_tensions(jac, needed, f_max, pre) is not None:
        return ("solver",)
    if least_effort_tensions(jac, needed, unlimited, pre) is not None:
        return ("torque",)
    if least_effort_tensions(jac, needed, f_max, unlimited) is not None:
        return ("antagonist",)
    if least_effort_tensions(jac, needed, unlimited, unlimited) is not None:
        return ("torque", "antagonist")
    return ("gravity",)


__all__ = [
    "BACKENDS",
    "IKProblem",
    "IKSolution",
    "active_limits",
    "cache_dir",
    "ik_problem",
    "solve_ik",
    "target_limits",
]
