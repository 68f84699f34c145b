"""Inverse kinematics and tendon allocation: a wanted tip direction -> spool angles.

:func:`solve_ik` states the problem (:mod:`vineplan.ik_problem`: the joint cone, tendons
taut within ``[min_tension, F_max]``, the tip's quasi-static balance, the antagonist
rule; nearest direction first, then least effort), picks a solver
(:mod:`vineplan.ik_backends`: ``"ipopt"``, the default, or ``"fast"``, a compiled SQP)
and returns an :class:`IKSolution`. An unreachable target is a result
(``reachable=False`` and ``limiting`` says why), a solve that did not converge says so
in ``status``.

>>> import vineplan
>>> sol = vineplan.solve_ik(vineplan.load_robot(), [0.3, 0.2, 1.0])
>>> sol.reachable, sol.error < 1e-6, sol.limiting
(True, True, ())
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from vineplan.allocation import least_effort_tensions
from vineplan.errors import InvalidInputError, SolverError
from vineplan.ik_backends import PRIMAL_TOL, Run, cache_dir, engine, search
from vineplan.ik_problem import EFFORT_WEIGHT, IKProblem, ik_problem
from vineplan.kinematics import (
    angle_between,
    as_direction,
    in_joint_cone,
    joint_angles_from_direction,
    tendon_jacobian,
)
from vineplan.robot import Robot
from vineplan.statics import (
    gravity_moment,
    gravity_torque,
    motor_torques,
    roll_equilibrium,
    roll_rotate,
    stiffness_torque,
    tension_limit,
    validate_gravity,
)
from vineplan.tolerances import tol

#: the solver backends of :func:`solve_ik`
BACKENDS = ("ipopt", "fast")
#: a tension (as a fraction of the limit) this close to a bound is "at the bound"
TENSION_ACTIVE = 1e-6
#: an angle (rad) this close to the joint cone's edge is "at the limit"
JOINT_ACTIVE = 1e-6


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class IKSolution:
    """Result of :func:`solve_ik`. SI units, radians, arrays in frame {2} and motor order.

    ``theta``, ``beta`` : joint angles (rad). ``spool_angles`` : (3,) rad from the straight
    calibrated pose, the angles that keep each tendon exactly taut. ``tendon_tensions`` :
    (3,) N, ``motor_torques`` : (3,) N*m holding torque at each spool. ``direction`` :
    (3,) achieved unit tip direction, ``target`` : (3,) the normalised request, ``error``
    : angle between them (rad). ``reachable`` : converged and ``error <= tol.angle``.
    ``limiting`` : active limits among ``"joint"``, ``"torque"``, ``"antagonist"``,
    ``"gravity"`` (:func:`active_limits`); an unreachable answer with none active names
    why the target itself cannot be held (:func:`target_limits`), so it is never empty
    when ``reachable`` is False. ``status`` :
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
    global_search: bool = True,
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

    Thread-safe: any number of threads may call it at once, with the same or different
    robots and backends (the supervisor calls it live with warm starts); each compiled
    function owns its buffers and lock (:mod:`vineplan.ik_backends`) and the answer
    does not depend on what other threads solve. Never raises for an unreachable
    target (see ``reachable`` and ``limiting``); raises
    :class:`~vineplan.errors.InvalidInputError` for malformed input.
    """
    start = time.perf_counter()
    target = normalised_target(direction)
    g = validate_gravity(gravity)
    if isinstance(payload, bool) or not isinstance(payload, int | float | np.number) \
            or not math.isfinite(payload) or payload < 0:
        raise InvalidInputError("payload", payload, "a finite mass >= 0 kg")
    if backend not in BACKENDS:
        raise InvalidInputError("backend", backend, f"one of: {', '.join(BACKENDS)}")
    if warm_start is not None and not isinstance(warm_start, IKSolution):
        raise InvalidInputError("warm_start", type(warm_start).__name__,
                                "None or an IKSolution from an earlier solve_ik call")
    if not isinstance(global_search, bool):
        raise InvalidInputError("global_search", global_search, "True or False")
    if not braced:
        return _solve_unbraced(robot, target, g, float(payload), backend, warm_start, start,
                               global_search)
    solver = engine(robot, backend)
    p = np.concatenate([target, gravity_moment(robot, float(payload)) * g])
    second = None
    if backend == "ipopt" and warm_start is None and global_search:
        try:
            second = engine(robot, "fast")
        except SolverError:  # no C compiler: IPOPT's own starts are all there is
            second = None
    warm = None if warm_start is None else warm_start.solver_state
    best = search(solver, target, p, warm, second_opinion=second, global_search=global_search)
    return _result(robot, backend, best, target, g, float(payload), start)


#: fixed-point steps of the unbraced solve (command -> roll -> command in the rolled frame)
ROLL_ITERATIONS = 30


def _solve_unbraced(robot: Robot, target: np.ndarray, g: np.ndarray, payload: float,
                    backend: str, warm: IKSolution | None, start: float,
                    global_search: bool = True) -> IKSolution:
    """Braced solves in the rolled device frame until the roll they cause stops changing."""
    phi, sol, moved, settled = (0.0 if warm is None else warm.roll), warm, math.inf, False
    for _ in range(ROLL_ITERATIONS):
        # pipe-frame vectors seen from the device rolled by phi: rotate by -phi
        sol = solve_ik(robot, roll_rotate(-phi, target), gravity=roll_rotate(-phi, g),
                       payload=payload, backend=backend, warm_start=sol, global_search=global_search)
        new = roll_equilibrium(robot, sol.theta, sol.beta, g, payload=payload)
        moved, phi = abs(new.roll - phi), new.roll
        settled = moved <= tol.angle and not new.rolled_over
        if settled or new.rolled_over:
            break
    direction = roll_rotate(phi, sol.direction)
    error = angle_between(direction, target)
    reachable = sol.reachable and settled and error <= tol.angle
    limiting = sol.limiting
    if not reachable and solve_ik(robot, target, gravity=g, payload=payload, backend=backend,
                                  global_search=global_search).reachable:
        limiting = limiting + ("roll",)  # the braced device would reach it: the roll prevents it
    direction.setflags(write=False)
    return replace(sol, direction=direction, target=target, error=error, reachable=reachable,
                   limiting=limiting, roll=phi, solve_time=time.perf_counter() - start)


def _result(robot: Robot, backend: str, best: Run, target: np.ndarray, gravity: np.ndarray,
            payload: float, start: float) -> IKSolution:
    """The :class:`IKSolution` of the search's best run."""
    f_max, m, cap = tension_limit(robot), robot.min_tension, robot.antagonist_pretension
    x, pose = best.state[0], best.pose
    theta, beta = float(x[0]), float(x[1])
    if best.converged and pose.holds:
        # second level of the lexicographic objective, exactly: least effort at the
        # angles the first level chose (least_effort_tensions, compiled)
        tensions = pose.tensions
    else:
        tensions = np.clip(f_max * x[2:5], m, f_max)
        f0, f1 = tensions[0] - m, tensions[1] - m
        if f0 * f1 > (cap - m) ** 2 + PRIMAL_TOL * f_max**2:
            # a non-converged iterate may co-contract: never report tensions that break
            # the antagonist rule beyond the solvers' tolerance (relax the weaker of the pair)
            tensions[int(f0 > f1)] = m + (cap - m) ** 2 / max(f0, f1)
    direction, spool = pose.direction, pose.spool_angles
    reachable = (best.converged and best.error <= tol.angle
                 and bool(in_joint_cone(robot, theta, beta, passive=True)))
    limiting = active_limits(robot, theta, beta, tensions, direction, target, reached=reachable)
    if not reachable and not limiting:  # no bound is active where it stopped: say why the
        # target itself cannot be held (an unreachable answer always names its limit)
        limiting = target_limits(robot, target, gravity, payload)
    torques = motor_torques(robot, tensions)
    for a in (spool, tensions, direction, torques, target):
        a.setflags(write=False)
    return IKSolution(
        theta=theta, beta=beta, spool_angles=spool, tendon_tensions=tensions,
        motor_torques=torques, direction=direction, target=target, error=best.error,
        reachable=reachable, converged=best.converged, limiting=limiting,
        status=best.status, backend=backend,
        solve_time=time.perf_counter() - start, solver_state=best.state,
    )


def normalised_target(direction: Any) -> np.ndarray:
    """The normalised target (3,); :func:`as_direction` validates and words every error,
    this only skips its array machinery for the common case (a finite float (3,) array),
    which matters in a 1 kHz loop."""
    if type(direction) is np.ndarray and direction.shape == (3,) and direction.dtype == np.float64:
        x, y, z = direction.tolist()
        n = math.sqrt(x * x + y * y + z * z)
        if math.isfinite(n) and n > 1e-12:
            return np.array((x / n, y / n, z / n))
    return as_direction(direction)


# ----------------------------------------------------------------------------- pure functions
def active_limits(robot: Robot, theta: float, beta: float, tensions: np.ndarray,
                  direction: np.ndarray, target: np.ndarray, *, reached: bool) -> tuple[str, ...]:
    """Which limits bind at a solution: ``"joint"``, ``"torque"``, ``"antagonist"``, ``"gravity"``.

    ``theta``, ``beta`` (rad), ``tensions`` (3,) N, ``direction`` and ``target`` (3,)
    unit vectors in frame {2}. ``"joint"`` : the pose is on the joint cone's edge (within
    :data:`JOINT_ACTIVE`, by :func:`vineplan.kinematics.in_joint_cone`). ``"torque"`` : a
    tendon at the motors' holding limit. ``"antagonist"`` : the side pair co-contracts as
    far as the antagonist rule allows (how a drooped tip is pulled lower, or a tendon's
    floor balanced). ``"gravity"`` : the target was not reached, it
    lies lower (-y in frame {2}) than the achieved direction and the up tendon is at its
    holding tension ``min_tension``: the tip already hangs as far as gravity and the
    joint's stiffness let it (there is no down tendon).
    """
    f_max = tension_limit(robot)
    out = []
    if not in_joint_cone(robot, theta, beta, -JOINT_ACTIVE, passive=True):
        out.append("joint")
    if max(tensions.tolist()) >= f_max * (1.0 - TENSION_ACTIVE):
        out.append("torque")
    m, cap = robot.min_tension, robot.antagonist_pretension
    if (cap - m) ** 2 > 0 and (tensions[0] - m) * (tensions[1] - m) >= (cap - m) ** 2 * (1.0 - 1e-6):
        out.append("antagonist")
    if (not reached and tensions[2] <= m + f_max * TENSION_ACTIVE
            and target[1] < direction[1]):
        out.append("gravity")
    return tuple(out)


def target_limits(robot: Robot, target: np.ndarray, gravity: np.ndarray,
                  payload: float = 0.0) -> tuple[str, ...]:
    """Why the pose pointing exactly at ``target`` cannot be held, for an unreachable
    answer that stopped where no bound is active (:func:`active_limits` found none).

    ``target`` : (3,) unit direction in frame {2}; ``gravity`` : (3,) m/s^2 in frame {2};
    ``payload`` : kg. At the target's closed-form joint angles: ``"joint"`` outside the
    joint cone; ``"torque"`` held only by tensions above the motors' holding limit;
    ``"antagonist"`` only by co-contracting the right/left pair beyond the antagonist
    rule; ``"gravity"`` by no tendons within ``[min_tension, F_max]`` at all (gravity,
    the joint's stiffness and the tendons' holding tensions would need a push: there is
    no down tendon); ``"solver"`` the target can be held and the solver stopped short.
    """
    theta, beta = joint_angles_from_direction(np.asarray(target, dtype=float))
    if not in_joint_cone(robot, theta, beta, passive=True):
        return ("joint",)
    needed = -(gravity_torque(robot, theta, beta, gravity, payload)
               + stiffness_torque(robot, theta, beta))
    jac = tendon_jacobian(robot, theta, beta)
    f_max, pre, m, unlimited = tension_limit(robot), robot.antagonist_pretension, robot.min_tension, 1e12
    if least_effort_tensions(jac, needed, f_max, pre, m) is not None:
        return ("solver",)
    if least_effort_tensions(jac, needed, unlimited, pre, m) is not None:
        return ("torque",)
    if least_effort_tensions(jac, needed, f_max, unlimited, m) is not None:
        return ("antagonist",)
    if least_effort_tensions(jac, needed, unlimited, unlimited, m) is not None:
        return ("torque", "antagonist")
    return ("gravity",)


__all__ = [
    "BACKENDS",
    "EFFORT_WEIGHT",
    "IKProblem",
    "IKSolution",
    "active_limits",
    "cache_dir",
    "ik_problem",
    "normalised_target",
    "solve_ik",
    "target_limits",
]
