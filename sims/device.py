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
#: newton iterations stop below this residual (N*m/rad)
RESIDUAL_TOLERANCE = 1e-8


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
        self.solves = 0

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
        s = models.tendon_shortening(self.robot, theta, beta)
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

    def solve(self, gravity2: np.ndarray, walls: Walls, key: tuple,
              max_iterations: int = 30) -> DevicePose:
        """Equilibrium joint angles for gravity ``gravity2`` (3,) m/s^2 in frame {2} and
        the ``walls``. Skipped when the inputs are those of the last solve (``key``)."""
        phis = tuple(m.phi for m in self.motors)
        intact = tuple(m.tendon_intact for m in self.motors)
        full_key = (phis, intact, key)
        if full_key == self._key:
            return self.pose
        self._key = full_key
        self.solves += 1
        robot = self.robot
        limit = robot.joint_limit
        k = CONTACT_STIFFNESS

        def energy(a: float, b: float) -> float:
            """Contact energy (J) of the wall and the joint-limit stop at (a, b)."""
            d = models.tip_direction(a, b)
            w = walls.penetration((float(d[0]), float(d[1]), float(d[2])))
            e = 0.5 * k * w * w if w > 0 else 0.0
            over = models.bend_angle(a, b) - limit
            return e + (0.5 * k * over * over if over > 0 else 0.0)

        def residual(th: float, be: float) -> tuple[float, float]:
            q = models.equilibrium_residual(robot, th, be, self.tensions_at(th, be), gravity2)
            ct = cb = 0.0
            if energy(th, be) > 0 or energy(th + 1e-3, be) + energy(th - 1e-3, be) \
                    + energy(th, be + 1e-3) + energy(th, be - 1e-3) > 0:
                # generalised contact force -dE/dq, central differences
                h = 1e-7
                ct = -(energy(th + h, be) - energy(th - h, be)) / (2 * h)
                cb = -(energy(th, be + h) - energy(th, be - h)) / (2 * h)
            return float(q[0]) + ct, float(q[1]) + cb

        th, be = self.pose.theta, self.pose.beta
        r = residual(th, be)
        it = 0
        while abs(r[0]) + abs(r[1]) > RESIDUAL_TOLERANCE and it < max_iterations:
            it += 1
            h = 1e-6
            rt = residual(th + h, be)
            rb = residual(th, be + h)
            j11, j21 = (rt[0] - r[0]) / h, (rt[1] - r[1]) / h
            j12, j22 = (rb[0] - r[0]) / h, (rb[1] - r[1]) / h
            det = j11 * j22 - j12 * j21
            if abs(det) < 1e-14:
                dth, dbe = 0.01 * r[0], 0.01 * r[1]
            else:
                dth = -(j22 * r[0] - j12 * r[1]) / det
                dbe = -(-j21 * r[0] + j11 * r[1]) / det
            step = max(abs(dth), abs(dbe))
            if step > 0.05:
                dth, dbe = dth * 0.05 / step, dbe * 0.05 / step
            # backtrack until the residual does not grow
            for _ in range(8):
                rn = residual(th + dth, be + dbe)
                if abs(rn[0]) + abs(rn[1]) <= abs(r[0]) + abs(r[1]) or step < 1e-9:
                    break
                dth, dbe = 0.5 * dth, 0.5 * dbe
            th, be, r = th + dth, be + dbe, rn
        self.pose.theta, self.pose.beta = th, be
        self.pose.tensions = self.tensions_at(th, be)
        self.pose.residual = abs(r[0]) + abs(r[1])
        # a load beyond the gearbox's holding limit back-drives the spool: it pays out
        # until the tension is at the limit (next solve)
        rm = robot.r_m
        for j, m in enumerate(self.motors):
            limit_n = BACKDRIVE_FACTOR * m.spec.stall_torque / rm
            if self.pose.tensions[j] > limit_n:
                m.phi -= (self.pose.tensions[j] - limit_n) / (TENDON_STIFFNESS * rm)
        self.pose.iterations = it
        d = models.tip_direction(th, be)
        self.pose.contact = walls.penetration((float(d[0]), float(d[1]), float(d[2]))) > 0
        return self.pose

