"""A scripted robot double for the supervisor tests: the tip on the network's centrelines.

Kinematic, not the simulator (``sims``): the tip advances at half the feed rate when the
body is pressurised, the distal joint settles where the wound-in tendons, the joint
stiffness and gravity balance (the IK's own model, solved forward here), and at a node the
tip takes the outgoing pipe nearest its heading. Faults are injected by kind at a time.
Its clock advances only in ``poll``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from vineplan import port as P
from vineplan.errors import LinkError
from vineplan.gearmotor import Gearmotor
from vineplan.kinematics import (
    device_frame,
    joint_angle_from_spool,
    spool_angles,
    spool_domain,
    tip_direction,
    world_to_device,
)
from vineplan.statics import STANDARD_GRAVITY, gravity_moment
from vineplan.steering import quaternion_from_axes

SIM_FAULTS = ("motor-stall", "tendon-snap", "pressure-leak", "imu-freeze")


class RailRobot:
    period_s = 0.02
    heartbeat_timeout_s = 1.0
    brace_time_s = 1.0

    def __init__(self, robot, network, start: str, *, brace_works: bool = True,
                 faults: dict[str, float] | None = None, seed: int = 0):
        self.robot, self.net = robot, network
        self.gm = Gearmotor.of(robot)
        self.faults = dict(faults or {})
        self.rng = np.random.default_rng(seed)
        self.brace_works = brace_works
        self._t = 0.0
        self._closed = False
        self.phi = np.zeros(3)
        self.pulses = [None, None, None]  # (duty, until)
        self.estop_latched = False
        self.heartbeat_lost = False
        self._last_hb = 0.0
        self._sp, self._p = 0.0, 0.0
        self.feed_rate = 0.0
        self._brace, self._brace_t = P.BraceState.RETRACTED, 0.0
        self._brace_cmd = False
        self.arc = 0.0
        self.released = 0.0
        self._snapped: set[int] = set()
        self._frozen: P.ImuSample | None = None
        self._q_cache: tuple | None = None
        self._q = (0.0, 0.0)
        # the path: pipes walked so far, the current one entered at node `_from`
        self._node = start
        pipes = network.pipes_at(start)
        self.pipe = pipes[0]
        self._from = start
        self.pipes_taken = [self.pipe]
        self._pipe_arc0 = 0.0
        self._blocked = False
        self._caps = P.Capabilities(name="rail-double", ground_truth=True,
                                    heartbeat_period_s=self.heartbeat_timeout_s)

    # --- port --------------------------------------------------------------------
    @property
    def capabilities(self) -> P.Capabilities:
        return self._caps

    def now(self) -> float:
        return self._t

    def close(self) -> None:
        self._closed = True

    def _fault_on(self, kind: str) -> bool:
        t = self.faults.get(kind)
        return t is not None and self._t >= t

    def send(self, command: P.Command) -> None:
        P.check_command(command)
        if self._closed:
            raise LinkError("rail double is closed")
        if isinstance(command, P.Heartbeat):
            self._last_hb = self._t
            return
        if isinstance(command, P.Rearm):
            self.estop_latched = self.heartbeat_lost = False
            self._last_hb = self._t
            return
        if isinstance(command, (P.EStop, P.StopMotors)):
            self._settle(stop=True)
            if isinstance(command, P.EStop):
                self.estop_latched, self.feed_rate = True, 0.0
            return
        latched = self.estop_latched or self.heartbeat_lost
        if isinstance(command, P.MotorPWM) and not latched:
            self._settle()
            self.pulses[command.motor] = (command.duty, self._t + command.duration_s)
        elif isinstance(command, P.SetPressure):
            self._sp = command.pa
        elif isinstance(command, P.Feed) and not latched:
            self.feed_rate = command.rate_m_s
        elif isinstance(command, P.Brace) and not latched:
            self._brace_cmd, self._brace_t = command.extend, self._t
            self._brace = P.BraceState.EXTENDING if command.extend else P.BraceState.RETRACTING

    def _settle(self, stop: bool = False, dt: float | None = None) -> None:
        for m, p in enumerate(self.pulses):
            if p is None:
                continue
            duty, until = p
            if self._stalled(m, duty):
                if stop or self._t >= until:
                    self.pulses[m] = None
                continue
            if dt is not None:
                run = max(0.0, min(dt, until - (self._t - dt)))
                self.phi[m] += self.gm.turn(duty, run)
            if stop or self._t >= until:
                self.pulses[m] = None

    def _stalled(self, motor: int, duty: float) -> bool:
        return self._fault_on("motor-stall") and duty > 0

    def poll(self, timeout_s: float) -> P.Telemetry | None:
        if self._closed:
            raise LinkError("rail double is closed")
        if timeout_s < self.period_s:
            self._t += timeout_s
            return None
        self._t = round(self._t + self.period_s, 9)
        self._step(self.period_s)
        return self._telemetry()

    # --- world ---------------------------------------------------------------------
    def _step(self, dt: float) -> None:
        if self._t - self._last_hb > self.heartbeat_timeout_s and not self.heartbeat_lost:
            self.heartbeat_lost = True
            self._settle(stop=True)
            self.feed_rate = 0.0
        self._settle(dt=dt)
        if self._fault_on("tendon-snap"):  # the right and the up tendon break
            self._snapped = {0, 2}
        target = self._sp * (0.3 if self._fault_on("pressure-leak") else 1.0)
        self._p += (target - self._p) * min(1.0, dt / 0.3)
        if self._brace_cmd and self._brace is P.BraceState.EXTENDING and self.brace_works \
                and self._t - self._brace_t >= self.brace_time_s:
            self._brace = P.BraceState.EXTENDED
        if not self._brace_cmd and self._brace is P.BraceState.RETRACTING \
                and self._t - self._brace_t >= self.brace_time_s:
            self._brace = P.BraceState.RETRACTED
        grows = (self._p >= self.robot.yield_pressure + 500.0 and not self.estop_latched
                 and not self.heartbeat_lost and self.feed_rate > 0 and not self._blocked)
        if grows:
            self._advance(self.feed_rate * dt / 2.0)

    def _pipe_length(self, pid: str) -> float:
        length = self.net.pipes[pid].length
        return float(length if length is not None else self.net.drawn_length(pid))

    def _advance(self, ds: float) -> None:
        while ds > 0:
            left = self._pipe_length(self.pipe) - (self.arc - self._pipe_arc0)
            if ds < left:
                self.arc += ds
                self.released += 2 * ds
                return
            self.arc += left
            self.released += 2 * left
            ds -= left
            node = self.net.other_end(self.pipe, self._from)
            heading = self._tip_heading()
            options = [p for p in self.net.pipes_at(node) if p != self.pipe]
            if not options:
                self._blocked = True
                return
            best = max(options, key=lambda p: float(self.net.heading_leaving(p, node) @ heading))
            self._from, self.pipe, self._pipe_arc0 = node, best, self.arc
            self.pipes_taken.append(best)

    def _heading_in(self) -> np.ndarray:
        return self.net.heading_leaving(self.pipe, self._from)

    def _joint(self) -> tuple[float, float]:
        """Joint angles where stiffness and gravity balance the wound-in tendons."""
        key = (tuple(np.round(self.phi, 4)), tuple(self._snapped), tuple(self._heading_in()))
        if key == self._q_cache:
            return self._q
        r = self.robot
        g2 = world_to_device(self._heading_in(), np.array([0.0, 0.0, -STANDARD_GRAVITY]))
        m = gravity_moment(r)
        live = [j for j in range(3) if j not in self._snapped and self.phi[j] > 0.01]
        if not live:
            q = (0.0, 0.0)
        else:
            def energy(x):
                return 0.5 * r.joint_stiffness * (x[0] ** 2 + x[1] ** 2) - m * float(
                    g2 @ tip_direction(x[0], x[1]))
            cons = [{"type": "ineq", "fun": (lambda x, j=j: float(
                spool_angles(r, x[0], x[1])[j] - self.phi[j]))} for j in live]
            res = minimize(energy, self._guess(), constraints=cons, method="SLSQP",
                           bounds=[(-r.joint_limit, r.joint_limit)] * 2)
            q = (float(res.x[0]), float(res.x[1]))
        self._q_cache, self._q = key, q
        return q

    def _guess(self) -> np.ndarray:
        """Each axis by the paper's one-tendon map: a start inside the feasible set."""
        lo, hi = spool_domain(self.robot)
        q = [joint_angle_from_spool(self.robot, float(np.clip(v, lo, hi))) if v > 0 else 0.0
             for v in self.phi]
        return np.array([-q[2], q[0] if q[0] >= q[1] else -q[1]])

    def _tip_heading(self) -> np.ndarray:
        h = self._heading_in()
        to_node = self._pipe_length(self.pipe) - (self.arc - self._pipe_arc0)
        if to_node > 1.2 * self.robot.r_eff:  # the pipe wall keeps the tip straight
            return h
        theta, beta = self._joint()
        return device_frame(h) @ tip_direction(theta, beta)

    def position(self) -> np.ndarray:
        line = self.net.centreline(self.pipe)
        if self._from != self.net.pipes[self.pipe].start:
            line = line[::-1]
        frac = (self.arc - self._pipe_arc0) / self._pipe_length(self.pipe)
        seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
        s = frac * seg.sum()
        i = int(min(np.searchsorted(np.cumsum(seg), s), len(seg) - 1))
        s0 = float(np.cumsum(seg)[i] - seg[i])
        return line[i] + (line[i + 1] - line[i]) * ((s - s0) / seg[i])

    def truth(self) -> dict:
        return {"tip_position": self.position().tolist(), "tip_heading": self._tip_heading().tolist(),
                "pipe": self.pipe, "arc_m": self.arc, "roll": 0.0}

    def _telemetry(self) -> P.Telemetry:
        faults = set()
        if self.estop_latched:
            faults.add(P.Fault.ESTOP)
        if self.heartbeat_lost:
            faults.add(P.Fault.HEARTBEAT_LOST)
        motors = []
        for m, p in enumerate(self.pulses):
            stalled = p is not None and self._stalled(m, p[0])
            if stalled:
                faults.add(P.Fault.MOTOR_STALL)
            motors.append(P.MotorState(running=p is not None and not stalled,
                                       duty=p[0] if p else 0.0, stalled=stalled))
        if self._fault_on("imu-freeze") and self._frozen is not None:
            imu = self._frozen
        else:
            h = self._tip_heading()
            noise = self.rng.normal(0.0, 1e-4, 3)
            q = quaternion_from_axes(h + noise, np.array([0.0, 0.0, 1.0]))
            imu = P.ImuSample(q, tuple(self.rng.normal(0, 1e-3, 3)), (0.0, 0.0, 0.0),
                              (2e-5, 0.0, -4e-5))
            self._frozen = imu
        return P.Telemetry(t=self._t, imu=imu, encoder_count=int(self.released * 1e4),
                           released_length_m=self.released, pressure_pa=self._p,
                           brace=self._brace, brace_grip=None, motors=tuple(motors),
                           faults=frozenset(faults))
