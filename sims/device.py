"""The steering device: three spool gearmotors, their tendons, the tip's joint angles.

* **Gearmotors** (:class:`SpoolMotor`): the project's one gearmotor model,
  :class:`vineplan.gearmotor.Gearmotor` (the supervisor's too): Pololu 700:1 plastic
  planetary gearmotors on PWM at 3.3 V, the torque-speed line ``omega = omega_nl (d -
  tau / tau_stall)`` at the spool, stall torque 13.0 N*mm (paper Sec. VI-B), no-load
  speed 25 rpm (estimate), not back-drivable, optional gearbox wear per hour run (its
  docstring has the sources). Here each motor adds its state: the command, the spool
  angle, the hours run (wear), a jammed gearbox (fault) and a snapped tendon. A
  motor whose load reaches its torque at the commanded duty stalls; a load past
  :data:`BACKDRIVE_FACTOR` times the stall torque back-drives the stopped gearbox.
* **Tendons** wind on the spools (radius r_m): tendon j is taut when the length wound
  in, ``r_m phi_j``, exceeds the shortening its path needs at the joint angles
  (:func:`sims.models.tendon_shortening`, the project's tendon-path function); its
  tension is that excess times the tendon's axial stiffness (estimate 3000 N/m: a
  braided line about 0.15 m long). A snapped tendon carries nothing and its motor runs
  free.
* **Joint angles** are the quasi-static equilibrium of the tip (statics'
  ``equilibrium_residual``: tendon torques by virtual work, gravity, joint stiffness)
  plus contact: the pipe wall (a stiff penalty outside the directions the lumen
  allows, :class:`sims.world.Lumen`) and the rigid sections touching at the joint
  limit. Solved by Newton's method from the previous pose, whenever an input changed;
  its Jacobian is kept from solve to solve and corrected along every step by Broyden's
  update (:func:`broyden_update`), fresh finite differences only where it no longer
  improves the residual.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sims import models
from sims.floatmath import FLOAT
from vineplan.gearmotor import Gearmotor
from vineplan.robot import Robot

#: tendon axial stiffness (N/m). Estimate: braided line, EA ~ 450 N over ~0.15 m.
TENDON_STIFFNESS = 3000.0
#: contact stiffness of the wall and of the joint-limit stop (N*m/rad of generalised
#: torque per rad of penetration). Estimate: stiff against the tendons' ~0.15 N*m.
CONTACT_STIFFNESS = 5.0
#: a stopped gearbox slips (is back-driven) above this multiple of its stall torque
#: (estimate: a plastic planetary's holding limit)
BACKDRIVE_FACTOR = 1.5
#: a tendon slacker than this (m) at the last pose cannot change it (inputs_key)
SLACK_MARGIN_M = 1e-4
#: largest Newton step (rad of joint angle)
MAX_NEWTON_STEP = 0.1
#: newton iterations stop below this residual (N*m/rad): with the joint's stiffness of
#: 0.05 N*m/rad and more, the pose is then within 2e-4 rad (0.01 deg)
RESIDUAL_TOLERANCE = 1e-5


@dataclass
class SpoolMotor:
    """State of one spool motor (its physics: ``model``, :class:`vineplan.gearmotor.
    Gearmotor`): command, spool angle (rad), stalled, run time (s, for wear), faults."""

    model: Gearmotor
    phi: float = 0.0
    duty: float = 0.0
    until: float = 0.0
    running: bool = False
    stalled: bool = False
    run_time_s: float = 0.0
    torque_scale: float = 1.0        # 0 when the gearbox jams (motor-stall fault)
    tendon_intact: bool = True       # False after a tendon snap

    @property
    def available_torque(self) -> float:
        """Stall torque now (N*m at the spool), after wear and faults."""
        return self.model.available_torque(self.run_time_s) * self.torque_scale

    def speed(self, load: float) -> float:
        """Spool speed (rad/s, + winds in) at the commanded duty against tension torque
        ``load`` (N*m). Zero when stopped or stalled (the gearbox does not back-drive)."""
        if not self.running:
            return 0.0
        return self.model.speed(self.duty, load, torque=self.available_torque)


@dataclass
class DevicePose:
    """Joint angles (rad), tendon tensions (N, (3,)) and roll (rad)."""

    theta: float = 0.0
    beta: float = 0.0
    tensions: tuple[float, float, float] = (0.0, 0.0, 0.0)
    roll: float = 0.0
    residual: float = 0.0
    iterations: int = 0
    contact: bool = False


# ---------------------------------------------------------------- contact geometry
def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _angle(a: Sequence[float], b: Sequence[float]) -> float:
    cx, cy, cz = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


@dataclass(frozen=True)
class Walls:
    """The lumen in frame {2} (:class:`sims.world.Lumen` expressed in the device frame):
    in a pipe the tip stays within ``cone`` of ``axis`` (3,); ``free`` at a junction's
    openings (no wall)."""

    axis: tuple[float, float, float]
    cone: float
    free: bool = False

    def penetration(self, d: Sequence[float]) -> float:
        """How far (rad) direction ``d`` (3,) in {2} is beyond the walls; <= 0 inside."""
        if self.free:
            return -math.inf
        return _angle(d, self.axis) - self.cone


def broyden_update(jac: tuple[float, float, float, float], step: tuple[float, float],
                   change: tuple[float, float]) -> tuple[float, float, float, float]:
    """Broyden's ("good") rank-one update of a 2x2 Jacobian ``(j11, j12, j21, j22)`` so
    that it maps ``step`` (2,) to the residual's ``change`` (2,) over it (the secant);
    unchanged across directions orthogonal to the step. ``step`` must not be zero."""
    j11, j12, j21, j22 = jac
    dx, dy = step
    y0 = change[0] - (j11 * dx + j12 * dy)
    y1 = change[1] - (j21 * dx + j22 * dy)
    nn = dx * dx + dy * dy
    return (j11 + y0 * dx / nn, j12 + y0 * dy / nn, j21 + y1 * dx / nn, j22 + y1 * dy / nn)


def installed_spool_angles(robot: Robot) -> tuple[float, float, float]:
    """Spool angles (rad, from the taut straight calibration) as the tendons are
    installed: each paid out just enough that the tip can reach its joint limit in the
    opposite direction (right and left tendons for a full left and right bend, the up
    tendon for a full passive droop). Estimate: the paper ties the tendons by hand and
    steers one motor at a time (Sec. V-B), which needs slack antagonists."""
    q = robot.joint_limit
    s0 = float(models.tendon_shortening(robot, 0.0, -q)[0])
    s1 = float(models.tendon_shortening(robot, 0.0, q)[1])
    s2 = float(models.tendon_shortening(robot, q, 0.0)[2])
    rm = robot.r_m
    return (s0 / rm, s1 / rm, s2 / rm)


class Device:
    """The three motors and the tip's equilibrium (module docstring)."""

    def __init__(self, robot: Robot, gearmotor: Gearmotor | None = None):
        self.robot = robot
        gm = Gearmotor.of(robot) if gearmotor is None else gearmotor
        self.motors = [SpoolMotor(gm, phi=p) for p in installed_spool_angles(robot)]
        self.pose = DevicePose()
        # the spool pays out at most twice the installed slack beyond it (estimate: the
        # tendon's spare length on the spool); winding in is stopped by the joint cone
        self.phi_min = 3.0 * min(m.phi for m in self.motors)
        self._key: tuple | None = None
        self._jac: tuple[float, ...] | None = None
        self._short_at: tuple[float, float] | None = None
        self._short: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._arms: tuple = ()
        self._straight = models.straight_tendon_length(robot)
        self._gravity: tuple[float, float, float] | None = None
        self._walls: Walls | None = None
        self._last_step: tuple[float, float] | None = None
        self._shortening = tuple(float(v) for v in models.tendon_shortening(robot, 0.0, 0.0))
        self.solves = 0
        self.evaluations = 0
        self.version = 0          # bumped whenever a motor's command or state changes
        self.active = False
        self._next = math.inf

    # ---------------------------------------------------------------- commands
    def drive(self, motor: int, duty: float, until: float) -> None:
        m = self.motors[motor]
        m.duty, m.until, m.running = duty, until, duty != 0.0
        m.stalled = False
        self._changed()

    def stop(self, motor: int | None = None) -> None:
        for i, m in enumerate(self.motors):
            if motor is None or i == motor:
                m.duty, m.running, m.stalled = 0.0, False, False
        self._changed()

    def _changed(self) -> None:
        """The motors' commands or states changed: refresh what is derived from them."""
        self.version += 1
        self.active = any(m.running for m in self.motors)
        self._next = min((m.until for m in self.motors if m.running), default=math.inf)

    def next_event(self) -> float:
        """Earliest time a running motor's duration ends (inf: none runs)."""
        return self._next

    # ---------------------------------------------------------------- physics
    def paths_at(self, theta: float, beta: float) -> tuple[tuple[float, float, float], tuple]:
        """The tendons' shortening (m), (3,), and moment arms (3, 2) m/rad at (theta,
        beta), from one evaluation of the tendon paths; the last pose's are kept."""
        if (theta, beta) != self._short_at:
            lengths, jac = models.tendon_lengths_and_jacobian(self.robot, theta, beta, FLOAT)
            l0 = self._straight
            self._short_at = (theta, beta)
            self._short = (l0 - lengths[0], l0 - lengths[1], l0 - lengths[2])
            self._arms = jac
        return self._short, self._arms

    def shortening_at(self, theta: float, beta: float) -> tuple[float, float, float]:
        """The tendons' shortening (m), (3,), at (theta, beta); the last one is kept."""
        return self.paths_at(theta, beta)[0]

    def tensions_at(self, theta: float, beta: float) -> tuple[float, float, float]:
        """Tendon tensions (N), (3,), at (theta, beta) for the spool angles now."""
        return self._tensions(self.shortening_at(theta, beta))

    def _tensions(self, s: tuple[float, float, float]) -> tuple[float, float, float]:
        rm = self.robot.r_m
        m0, m1, m2 = self.motors
        t0 = rm * m0.phi - s[0]
        t1 = rm * m1.phi - s[1]
        t2 = rm * m2.phi - s[2]
        return (TENDON_STIFFNESS * t0 if (m0.tendon_intact and t0 > 0.0) else 0.0,
                TENDON_STIFFNESS * t1 if (m1.tendon_intact and t1 > 0.0) else 0.0,
                TENDON_STIFFNESS * t2 if (m2.tendon_intact and t2 > 0.0) else 0.0)

    def advance_motors(self, t: float, dt: float) -> None:
        """Turn the spools for ``dt`` s against the current tensions; stop expired ones."""
        if not self.active:
            return
        rm = self.robot.r_m
        changed = False
        for j, m in enumerate(self.motors):
            if not m.running:
                continue
            load = rm * self.pose.tensions[j]
            w = m.speed(load)
            m.run_time_s += dt
            phi = m.phi + w * dt
            phi = max(self.phi_min, phi)
            m.phi = phi
            stalled = m.duty > 0 and w <= 1e-3 * m.model.free_speed
            if stalled != m.stalled:
                m.stalled, changed = stalled, True
            if t + 1e-12 >= m.until:
                m.running, m.duty, m.stalled = False, 0.0, False
                changed = True
        if changed:
            self._changed()

    def inputs_key(self) -> tuple:
        """What the equilibrium depends on from the motors: the spool angle of every
        tendon that is (nearly) taut at the last pose; a slack tendon winding in or
        paying out changes nothing until it goes taut (so its angle is left out)."""
        rm = self.robot.r_m
        s = self._shortening
        return tuple(
            (m.phi if (m.tendon_intact and rm * m.phi - s[j] > -SLACK_MARGIN_M) else None)
            for j, m in enumerate(self.motors))

    def solve(self, gravity2: np.ndarray, walls: Walls, key: tuple,
              max_iterations: int = 60, inputs: tuple | None = None) -> DevicePose:
        """Equilibrium joint angles for gravity ``gravity2`` (3,) m/s^2 in frame {2} and
        the ``walls``. Skipped when the inputs are those of the last solve (``key``;
        ``inputs``: :meth:`inputs_key` now, where the caller has it)."""
        if inputs is None:
            inputs = self.inputs_key()
        full_key = (inputs, key)
        if full_key == self._key:
            return self.pose
        g0, g1, g2_ = (float(gravity2[0]), float(gravity2[1]), float(gravity2[2]))
        gravity = (g0, g1, g2_)
        pose = self.pose
        if (self._key is not None and self._key[0] == inputs and gravity == self._gravity
                and self._walls is not None):
            # the spool angles and gravity are those of the last (converged) solve: if the
            # walls are too, or the tip touched neither the old walls nor the new ones
            # (contact is the walls' only term in the residual), the last equilibrium
            # holds as it is
            if walls == self._walls or (not pose.contact and walls.penetration(
                    models.tip_direction(pose.theta, pose.beta, FLOAT)) <= 0.0):
                self._key = full_key
                self._walls = walls
                return pose
        self._key = full_key
        self._gravity = gravity
        self._walls = walls
        self.solves += 1
        robot = self.robot
        limit = robot.joint_limit
        k = CONTACT_STIFFNESS

        moment = models.gravity_moment(robot)

        def residual(th: float, be: float) -> tuple[float, float]:
            """Net generalised torque (2,) N*m/rad at (th, be), contact included.

            A contact force at the tip is a force along a direction ``v`` (3,) in {2};
            its generalised torque, ``|F| r v . dd/dq``, has the form of the gravity
            term, so it enters statics' residual as an added effective gravity
            ``K w v / M`` (penalty stiffness K, penetration w, M the gravity moment)."""
            self.evaluations += 1
            d = models.tip_direction(th, be, FLOAT)
            w = walls.penetration(d)
            gx, gy, gz = g0, g1, g2_
            if w > 0.0:
                # pushed back towards the axis: -dw/dd = axis / sin(angle)
                f = k * w / moment
                sa = math.sqrt(max(1e-18, 1.0 - min(1.0, _dot(d, walls.axis)) ** 2))
                gx += f * walls.axis[0] / sa
                gy += f * walls.axis[1] / sa
                gz += f * walls.axis[2] / sa
            over = models.tilt_angle(th, be, FLOAT) - limit
            if over > 0.0:
                # the rigid sections touch (the joint cone): pushed back towards e_z
                sb = math.sqrt(max(1e-18, 1.0 - d[2] * d[2]))
                gz += k * over / moment / sb
            short, arms = self.paths_at(th, be)
            q = models.equilibrium_residual(robot, th, be, self._tensions(short),
                                            (gx, gy, gz), xp=FLOAT, jacobian=arms)
            return float(q[0]), float(q[1])

        def jacobian(th: float, be: float, r: tuple[float, float]) -> tuple[float, ...]:
            h = 1e-6
            rt = residual(th + h, be)
            rb = residual(th, be + h)
            return ((rt[0] - r[0]) / h, (rb[0] - r[0]) / h, (rt[1] - r[1]) / h, (rb[1] - r[1]) / h)

        th0, be0 = th, be = self.pose.theta, self.pose.beta
        if self._last_step is not None:
            # while a motor turns the pose moves steadily: start from the last solve's step
            # (Newton's method checks the residual there and corrects it)
            th, be = th + self._last_step[0], be + self._last_step[1]
        r = residual(th, be)
        it = 0
        jac = self._jac
        fresh = False
        while abs(r[0]) + abs(r[1]) > RESIDUAL_TOLERANCE and it < max_iterations:
            it += 1
            if jac is None:
                jac, fresh = jacobian(th, be, r), True
            j11, j12, j21, j22 = jac
            det = j11 * j22 - j12 * j21
            if abs(det) < 1e-14:
                dth, dbe = 0.01 * r[0], 0.01 * r[1]
            else:
                dth = -(j22 * r[0] - j12 * r[1]) / det
                dbe = -(-j21 * r[0] + j11 * r[1]) / det
            step = max(abs(dth), abs(dbe))
            if step > MAX_NEWTON_STEP:
                dth, dbe = dth * MAX_NEWTON_STEP / step, dbe * MAX_NEWTON_STEP / step
            rn = residual(th + dth, be + dbe)
            if abs(rn[0]) + abs(rn[1]) > 0.1 * (abs(r[0]) + abs(r[1])) and not fresh:
                if abs(rn[0]) + abs(rn[1]) < abs(r[0]) + abs(r[1]):
                    # the kept Jacobian still improves: take the step and correct it
                    # along the step by the secant (no residual spent)
                    jac = broyden_update(jac, (dth, dbe), (rn[0] - r[0], rn[1] - r[1]))
                    th, be, r = th + dth, be + dbe, rn
                    continue
                jac = None  # the kept Jacobian no longer serves: take a fresh one
                it -= 1
                continue
            # backtrack until the residual does not grow
            for _ in range(8):
                if abs(rn[0]) + abs(rn[1]) <= abs(r[0]) + abs(r[1]) or step < 1e-9:
                    break
                dth, dbe = 0.5 * dth, 0.5 * dbe
                rn = residual(th + dth, be + dbe)
            if dth or dbe:   # and the Jacobian corrected along the step taken
                jac = broyden_update(jac, (dth, dbe), (rn[0] - r[0], rn[1] - r[1]))
            th, be, r = th + dth, be + dbe, rn
            fresh = False
        self._jac = jac
        self._last_step = (th - th0, be - be0)
        self.pose.theta, self.pose.beta = th, be
        self.pose.tensions = self.tensions_at(th, be)
        self._shortening = self.shortening_at(th, be)
        self.pose.residual = abs(r[0]) + abs(r[1])
        if self.pose.residual > RESIDUAL_TOLERANCE:
            self._key = None   # not converged: go on from here at the next step
        # a load beyond the gearbox's holding limit back-drives the spool: it pays out
        # until the tension is at the limit (next solve)
        rm = robot.r_m
        for j, m in enumerate(self.motors):
            limit_n = BACKDRIVE_FACTOR * m.model.stall_torque / rm
            if self.pose.tensions[j] > limit_n:
                m.phi -= (self.pose.tensions[j] - limit_n) / (TENDON_STIFFNESS * rm)
        self.pose.iterations = it
        self.pose.contact = walls.penetration(models.tip_direction(th, be, FLOAT)) > 0
        return self.pose

