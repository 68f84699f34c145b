"""The steering device: three spool gearmotors, their tendons, the tip's joint angles.

* **Gearmotors** (:class:`Gearmotor`). Pololu 700:1 plastic planetary gearmotors driven
  by PWM (DRV8838) from the tip board's 3.3 V: at duty ``d`` the effective voltage is
  ``d V``, so the torque-speed line is ``omega = omega_nl (d - tau / tau_stall)`` at the
  spool. Stall torque 13.0 N*mm (paper Sec. VI-B, at 3.3 V), gear ratio 700:1 (paper
  Sec. V-A); no-load speed 25 rpm at the spool (estimate: Pololu's sub-micro 700:1
  plastic planetary family at 3 V; the paper gives none). The gearbox is not
  back-drivable (a stopped motor holds its spool). The plastic gearbox's wear (the
  decaying blocked force of Sec. VI-B) is an optional loss of stall torque per hour
  run. A motor whose load reaches its torque at the commanded duty stalls.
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
  limit. Solved by Newton's method from the previous pose, whenever an input changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sims import models
from sims.floatmath import FLOAT
from vineplan.kinematics import spool_domain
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
#: newton iterations stop below this residual (N*m/rad)
RESIDUAL_TOLERANCE = 1e-7


@dataclass(frozen=True)
class GearmotorSpec:
    """One spool gearmotor at the supply voltage (see module docstring for sources).

    ``stall_torque`` N*m and ``no_load_speed`` rad/s at the spool; ``wear_per_hour``:
    fraction of stall torque the plastic gearbox loses per hour of running (0: none).
    """

    stall_torque: float
    no_load_speed: float = 25.0 * 2.0 * math.pi / 60.0
    gear_ratio: float = 700.0
    supply_voltage: float = 3.3
    wear_per_hour: float = 0.0

    @classmethod
    def for_robot(cls, robot: Robot, **changes: float) -> GearmotorSpec:
        return cls(stall_torque=robot.stall_torque, gear_ratio=robot.gear_ratio, **changes)


@dataclass
class Gearmotor:
    """State of one spool motor: command, spool angle (rad), load, wear, faults."""

    spec: GearmotorSpec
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
        wear = min(0.9, self.spec.wear_per_hour * self.run_time_s / 3600.0)
        return self.spec.stall_torque * (1.0 - wear) * self.torque_scale

    def speed(self, load: float) -> float:
        """Spool speed (rad/s, + winds in) at the commanded duty against tension torque
        ``load`` (N*m). Zero when stopped or stalled (the gearbox does not back-drive)."""
        if not self.running:
            return 0.0
        d = self.duty
        if d > 0:
            tau_s = self.available_torque
            if tau_s <= 0.0:
                return 0.0
            return max(0.0, self.spec.no_load_speed * (d - load / tau_s))
        return self.spec.no_load_speed * d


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
def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _angle(a, b) -> float:
    cx, cy, cz = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


@dataclass(frozen=True)
class Walls:
    """The lumen in frame {2} (:class:`sims.world.Lumen` expressed in the device frame):
    in a pipe the tip stays within ``cone`` of ``axis`` (3,); at a junction (``floor``
    not None) its component along ``up`` (3,) stays above ``floor``."""

    axis: tuple[float, float, float]
    cone: float
    up: tuple[float, float, float]
    floor: float | None

    def penetration(self, d) -> float:
        """How far (rad, about) direction ``d`` (3,) in {2} is beyond the walls; <= 0 inside."""
        if self.floor is None:
            return _angle(d, self.axis) - self.cone
        return self.floor - (d[0] * self.up[0] + d[1] * self.up[1] + d[2] * self.up[2])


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

    def __init__(self, robot: Robot, spec: GearmotorSpec | None = None):
        self.robot = robot
        spec = GearmotorSpec.for_robot(robot) if spec is None else spec
        self.motors = [Gearmotor(spec, phi=p) for p in installed_spool_angles(robot)]
        self.pose = DevicePose()
        self.phi_min, self.phi_max = spool_domain(robot)
        self._key: tuple | None = None
        self._jac: tuple[float, ...] | None = None
        self._shortening = tuple(float(v) for v in models.tendon_shortening(robot, 0.0, 0.0))
        self.solves = 0
        self.evaluations = 0

    # ---------------------------------------------------------------- commands
    def drive(self, motor: int, duty: float, until: float) -> None:
        m = self.motors[motor]
        m.duty, m.until, m.running = duty, until, duty != 0.0
        m.stalled = False

    def stop(self, motor: int | None = None) -> None:
        for i, m in enumerate(self.motors):
            if motor is None or i == motor:
                m.duty, m.running, m.stalled = 0.0, False, False

    def next_event(self) -> float:
        """Earliest time a running motor's duration ends (inf: none runs)."""
        return min((m.until for m in self.motors if m.running), default=math.inf)

    @property
    def active(self) -> bool:
        return any(m.running for m in self.motors)

    # ---------------------------------------------------------------- physics
    def tensions_at(self, theta: float, beta: float) -> tuple[float, float, float]:
        s = models.tendon_shortening(self.robot, theta, beta, FLOAT)
        rm = self.robot.r_m
        out = []
        for j, m in enumerate(self.motors):
            stretch = rm * m.phi - float(s[j])
            out.append(TENDON_STIFFNESS * stretch if (m.tendon_intact and stretch > 0.0) else 0.0)
        return (out[0], out[1], out[2])

    def advance_motors(self, t: float, dt: float) -> None:
        """Turn the spools for ``dt`` s against the current tensions; stop expired ones."""
        rm = self.robot.r_m
        for j, m in enumerate(self.motors):
            if not m.running:
                continue
            load = rm * self.pose.tensions[j]
            w = m.speed(load)
            m.run_time_s += dt
            phi = m.phi + w * dt
            if phi >= self.phi_max:
                phi, w = self.phi_max, 0.0
            elif phi <= self.phi_min:
                phi = self.phi_min
            m.phi = phi
            m.stalled = m.duty > 0 and w <= 1e-3 * m.spec.no_load_speed
            if t + 1e-12 >= m.until:
                m.running, m.duty, m.stalled = False, 0.0, False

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
              max_iterations: int = 60) -> DevicePose:
        """Equilibrium joint angles for gravity ``gravity2`` (3,) m/s^2 in frame {2} and
        the ``walls``. Skipped when the inputs are those of the last solve (``key``)."""
        full_key = (self.inputs_key(), key)
        if full_key == self._key:
            return self.pose
        self._key = full_key
        self.solves += 1
        robot = self.robot
        limit = robot.joint_limit
        k = CONTACT_STIFFNESS

        moment = models.gravity_moment(robot)
        g0, g1, g2_ = (float(gravity2[0]), float(gravity2[1]), float(gravity2[2]))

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
                f = k * w / moment
                if walls.floor is None:
                    # pushed back towards the axis: -dw/dd = axis / sin(angle)
                    sa = math.sqrt(max(1e-18, 1.0 - min(1.0, _dot(d, walls.axis)) ** 2))
                    gx += f * walls.axis[0] / sa
                    gy += f * walls.axis[1] / sa
                    gz += f * walls.axis[2] / sa
                else:
                    gx += f * walls.up[0]
                    gy += f * walls.up[1]
                    gz += f * walls.up[2]
            over = models.bend_angle(th, be) - limit
            if over > 0.0:
                # the rigid sections touch: pushed back towards the device axis e_z
                sb = math.sqrt(max(1e-18, 1.0 - d[2] * d[2]))
                gz += k * over / moment / sb
            q = models.equilibrium_residual(robot, th, be, self.tensions_at(th, be),
                                            (gx, gy, gz), xp=FLOAT)
            return float(q[0]), float(q[1])

        def jacobian(th: float, be: float, r: tuple[float, float]) -> tuple[float, ...]:
            h = 1e-6
            rt = residual(th + h, be)
            rb = residual(th, be + h)
            return ((rt[0] - r[0]) / h, (rb[0] - r[0]) / h, (rt[1] - r[1]) / h, (rb[1] - r[1]) / h)

        th, be = self.pose.theta, self.pose.beta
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
                jac = None  # the kept Jacobian no longer serves: take a fresh one
                it -= 1
                continue
            # backtrack until the residual does not grow
            for _ in range(8):
                if abs(rn[0]) + abs(rn[1]) <= abs(r[0]) + abs(r[1]) or step < 1e-9:
                    break
                dth, dbe = 0.5 * dth, 0.5 * dbe
                rn = residual(th + dth, be + dbe)
            th, be, r = th + dth, be + dbe, rn
            fresh = False
        self._jac = jac
        self.pose.theta, self.pose.beta = th, be
        self.pose.tensions = self.tensions_at(th, be)
        self._shortening = models.tendon_shortening(robot, th, be, FLOAT)
        self.pose.residual = abs(r[0]) + abs(r[1])
        if self.pose.residual > RESIDUAL_TOLERANCE:
            self._key = None   # not converged: go on from here at the next step
        # a load beyond the gearbox's holding limit back-drives the spool: it pays out
        # until the tension is at the limit (next solve)
        rm = robot.r_m
        for j, m in enumerate(self.motors):
            limit_n = BACKDRIVE_FACTOR * m.spec.stall_torque / rm
            if self.pose.tensions[j] > limit_n:
                m.phi -= (self.pose.tensions[j] - limit_n) / (TENDON_STIFFNESS * rm)
        self.pose.iterations = it
        self.pose.contact = walls.penetration(models.tip_direction(th, be, FLOAT)) > 0
        return self.pose

