"""Synthetic sensor streams: a tip moving along a network route, with BNO055-like noise.

For evaluating the estimators of :mod:`vineplan.localization` without the simulator: the
tip moves along the route's centreline (:class:`vineplan.route_geometry.RoutePath`) at a
constant speed, roll zero; the IMU's heading is the direction of the chord of the path over the last
``tip_chord_m`` (the rigid tip section spans corners). Each sample is a :class:`vineplan.port.Telemetry` (IMU, base encoder, DHT22 every
``environment_period_s``) with the matching ground truth record of the recording format
(``tip_position``, ``tip_heading``, ``pipe``, ``arc_m``, ``roll``).

Odometry. The tip advances half the released material (the everting body is a doubled
tube): released = 2 * arc / (1 + ``odometry_scale_error``), counted by the encoder in
steps of ``metres_per_count`` (``released_length_m`` is count * metres_per_count).

Faults: ``imu_freeze=(t0, t1)`` repeats the last IMU sample before t0 until t1 (a hung
sensor: every number bit-identical); ``encoder_slip=(t0, t1)`` stops the count while the
tip moves on (the counts are lost for good).

>>> from vineplan.network import load_network
>>> s = synthetic_stream(load_network("lab3d"), noise=SensorNoise.none(), speed_m_s=0.1,
...                      tip_chord_m=0.0)
>>> len(s.telemetry), s.truth[-1]["pipe"], round(s.truth[-1]["arc_m"], 6)
(1201, 'P6', 1.2)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from vineplan import port as P
from vineplan.errors import InvalidInputError
from vineplan.network.model import PipeNetwork
from vineplan.recording import Recorder
from vineplan.robot import Robot, load_robot
from vineplan.route_geometry import RoutePath, frame_from_heading, route_path
from vineplan.tip_sensors import section_heading
from vineplan.transitions import tip_play

#: standard gravity, m/s^2
G = 9.80665
#: Earth's field in the world frame, T: 48 uT at 61 deg inclination, north along +x
#: (estimate: central California, NOAA WMM 2025 gives about 48 uT and 61 deg)
EARTH_FIELD_T = (48e-6 * math.cos(math.radians(61.0)), 0.0, -48e-6 * math.sin(math.radians(61.0)))




@dataclass(frozen=True)
class SensorNoise:
    """Noise of the tip IMU (BNO055) and the base encoder. Angles in degrees (edge values).

    ``orientation_white_deg``: per-axis jitter of the fused orientation per sample
    (estimate: the BNO055's fused Euler output wanders by a few tenths of a degree at rest).
    ``bias_deg``: constant (roll, pitch, yaw) error of the fused orientation in the world
    (estimate: pitch/roll are gravity-referenced to about 1 deg, the heading is magnetic,
    Bosch quotes about +-2.5 deg). ``yaw_drift_deg_per_sqrt_s``: heading random walk
    (estimate: magnetic disturbance of a pipe wall, slow). ``gyro_noise_rad_s``,
    ``accel_noise_m_s2``, ``mag_noise_t``: white noise per sample (BNO055 datasheet
    densities 0.014 deg/s/sqrt(Hz), 150 ug/sqrt(Hz), about 0.3 uT rms, at 100 Hz).
    ``metres_per_count``: encoder resolution in released material (estimate: a 600-count
    encoder on a spool of 20 mm radius gives 0.21 mm). ``odometry_scale_error``: the tip
    advances (1 + e) times half the released length (estimate: body strain and spool
    radius change, 1.5 %).
    """

    orientation_white_deg: float = 0.3
    bias_deg: tuple[float, float, float] = (0.5, -0.5, 2.5)
    yaw_drift_deg_per_sqrt_s: float = 0.05
    gyro_noise_rad_s: float = math.radians(0.014) * math.sqrt(50.0)
    accel_noise_m_s2: float = 150e-6 * G * math.sqrt(50.0)
    mag_noise_t: float = 0.3e-6
    metres_per_count: float = 2.1e-4
    odometry_scale_error: float = 0.015

    @classmethod
    def none(cls, metres_per_count: float = 1e-9) -> SensorNoise:
        """No noise, no bias, (almost) no quantisation, exact odometry."""
        return cls(0.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0, metres_per_count, 0.0)


def default_environment(arc_m: float, t: float) -> tuple[float, float]:
    """(temperature, degC; relative humidity, 0..1) at arc ``arc_m`` of a burrow: settles
    from the surface's 19.2 degC and 31 % to the paper's 17.2 degC and 39.4 % within about
    0.15 m of the mouth (paper Sec. VII-D: about 17.2 degC and 39.4 %; the profile is an
    estimate)."""
    decay = math.exp(-arc_m / 0.15)
    return 17.2 + 2.0 * decay, 0.394 - 0.084 * decay


@dataclass
class SyntheticStream:
    """Telemetry samples with their truth records (same ``t``), and the route's path."""

    telemetry: list[P.Telemetry]
    truth: list[dict[str, Any]]
    path: RoutePath
    meta: dict[str, Any] = field(default_factory=dict)

    def write(self, path: str | Path) -> Path:
        """Write a recording (meta, then telemetry and truth lines in time order)."""
        with Recorder(path) as rec:
            rec.write("meta", 0.0, **self.meta)
            for tm, truth in zip(self.telemetry, self.truth):
                rec.telemetry(tm)
                rec.write("truth", truth["t"], **{k: v for k, v in truth.items() if k != "t"})
        return Path(path)


def _quat(r: Rotation) -> np.ndarray:
    """(k, 4) (w, x, y, z) from a scipy Rotation (scalar last)."""
    xyzw = r.as_quat()
    return np.column_stack((xyzw[:, 3], xyzw[:, :3]))


def synthetic_stream(network: PipeNetwork, route: Sequence[str] | None = None, *,
                     start: str | None = None, speed_m_s: float = 0.02, rate_hz: float = 100.0,
                     noise: SensorNoise | None = None, seed: int = 0,
                     environment: Callable[[float, float], tuple[float, float]] | None
                     = default_environment, environment_period_s: float = 2.0,
                     imu_freeze: tuple[float, float] | None = None,
                     encoder_slip: tuple[float, float] | None = None,
                     tip_chord_m: float | None = None,
                     robot: Robot | None = None) -> SyntheticStream:
    """A tip moving from the route's start to its end at ``speed_m_s`` (m/s of tip),
    sampled at ``rate_hz``; ``noise`` defaults to :class:`SensorNoise` (BNO055-like);
    ``environment(arc_m, t)`` gives the DHT22's (degC, RH 0..1), read every
    ``environment_period_s`` and rounded to its 0.1 degC / 0.1 % resolution (None: no
    DHT22). ``tip_chord_m``: the IMU's rigid tip section spans this length behind the tip
    (default ``robot``'s r_eff, the bundled paper device's 88.3 mm): its heading is that of
    :func:`vineplan.tip_sensors.section_heading`, within ``robot``'s tip play of the
    path's chord over that length, as near as it can to the path's direction at the
    section's joint (0: the centreline tangent, turning at the node). Deterministic for a
    given ``seed``."""
    robot = robot if robot is not None else load_robot()
    tip_chord_m = robot.r_eff if tip_chord_m is None else tip_chord_m
    if not (isinstance(tip_chord_m, (int, float)) and 0.0 <= tip_chord_m < 1.0):
        raise InvalidInputError("tip_chord_m", tip_chord_m, "a length in [0, 1) m")
    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise InvalidInputError("speed_m_s", speed_m_s, "a tip speed > 0 m/s")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise InvalidInputError("rate_hz", rate_hz, "a sample rate > 0 Hz")
    noise = SensorNoise() if noise is None else noise
    rng = np.random.default_rng(seed)
    path = route_path(network, route, start)
    n = math.floor(path.length / speed_m_s * rate_hz + 1e-9) + 1
    t = np.arange(n) / rate_hz
    arc = np.minimum(t * speed_m_s, path.length)
    dt = 1.0 / rate_hz

    pos = path.position_at(arc)
    if tip_chord_m > 0:
        # the IMU's rigid tip section spans a chord of the path ending at the tip
        back = arc - tip_chord_m
        tail = np.where((back >= 0)[:, None], path.position_at(np.maximum(back, 0.0)),
                        path.points[0] + back[:, None] * path.heading_at(0.0))
        chord = pos - tail
        chord /= np.maximum(np.linalg.norm(chord, axis=1, keepdims=True), 1e-12)
        chord = np.where((np.abs(arc) > 1e-9)[:, None], chord, path.heading_at(arc))
        play = np.asarray(tip_play(robot, network.arrays.diameter), dtype=float)
        play = play[[network.pipe_index(p) for p in path.pipes]][path.pipe_at(arc)]
        heading = section_heading(chord, path.heading_at(np.maximum(back, 0.0)),
                                  np.cos(play), np.sin(play))
    else:
        heading = path.heading_at(arc)
    pipe = path.pipe_at(arc)
    r_true = Rotation.from_matrix(np.array([frame_from_heading(h) for h in heading]))

    # fused orientation: world bias * yaw drift * truth * body jitter
    bias = Rotation.from_euler("xyz", np.radians(noise.bias_deg))
    drift = np.cumsum(rng.normal(0.0, math.radians(noise.yaw_drift_deg_per_sqrt_s) * math.sqrt(dt), n))
    drift_r = Rotation.from_euler("z", drift[:, None])
    jitter = Rotation.from_rotvec(rng.normal(0.0, math.radians(noise.orientation_white_deg), (n, 3)))
    q_fused = _quat(bias * drift_r * r_true * jitter)

    # raw sensors from the true motion
    rel = (r_true[:-1].inv() * r_true[1:]).as_rotvec() / dt
    gyro = np.vstack((np.zeros((1, 3)), rel))  # the turn from the previous sample to this one
    vel = np.gradient(pos, dt, axis=0) if n > 1 else np.zeros((1, 3))
    acc_world = np.gradient(vel, dt, axis=0) if n > 1 else np.zeros((1, 3))
    lin = r_true.inv().apply(acc_world)
    raw_acc = r_true.inv().apply(acc_world + np.array([0.0, 0.0, G]))
    mag = r_true.inv().apply(np.tile(EARTH_FIELD_T, (n, 1)))
    gyro = gyro + rng.normal(0.0, noise.gyro_noise_rad_s, (n, 3))
    lin = lin + rng.normal(0.0, noise.accel_noise_m_s2, (n, 3))
    raw_acc = raw_acc + rng.normal(0.0, noise.accel_noise_m_s2, (n, 3))
    mag = mag + rng.normal(0.0, noise.mag_noise_t, (n, 3))

    # base encoder: released material, quantised; a slip loses the counts it misses
    released = 2.0 * arc / (1.0 + noise.odometry_scale_error)
    counts = np.floor(released / noise.metres_per_count + 1e-9)
    if encoder_slip is not None:
        t0, t1 = encoder_slip
        inside = (t >= t0) & (t <= t1)
        if inside.any():
            i0, i1 = int(np.argmax(inside)), int(np.flatnonzero(inside)[-1])
            lost = counts[i1] - counts[i0]
            counts[i0:i1 + 1] = counts[i0]
            counts[i1 + 1:] -= lost
    env_next = 0.0
    frozen: P.ImuSample | None = None
    telemetry: list[P.Telemetry] = []
    truth: list[dict[str, Any]] = []
    pipes = path.pipes
    for k in range(n):
        tk = float(t[k])
        imu = P.ImuSample(
            orientation=tuple(q_fused[k].tolist()), angular_rate=tuple(gyro[k].tolist()),
            linear_acceleration=tuple(lin[k].tolist()), magnetic_field=tuple(mag[k].tolist()),
            acceleration=tuple(raw_acc[k].tolist()))
        if imu_freeze is not None and imu_freeze[0] <= tk <= imu_freeze[1]:
            frozen = frozen or (telemetry[-1].imu if telemetry else imu)
            imu = frozen
        env = None
        if environment is not None and tk >= env_next - 1e-9:
            temp, rh = environment(float(arc[k]), tk)
            env = P.Environment(round(temp, 1), round(rh, 3))
            env_next += environment_period_s
        telemetry.append(P.Telemetry(
            t=tk, imu=imu, encoder_count=int(counts[k]),
            released_length_m=float(counts[k] * noise.metres_per_count), environment=env))
        truth.append({"t": tk, "tip_position": pos[k].tolist(), "tip_heading": heading[k].tolist(),
                      "pipe": pipes[int(pipe[k])], "arc_m": float(arc[k]), "roll": 0.0})
    meta = {"source": "vineplan.synthetic", "network": network.name, "route": list(pipes),
            "seed": seed, "speed_m_s": speed_m_s, "rate_hz": rate_hz,
            "metres_per_count": noise.metres_per_count}
    return SyntheticStream(telemetry, truth, path, meta)


__all__ = [
    "EARTH_FIELD_T",
    "G",
    "SensorNoise",
    "SyntheticStream",
    "default_environment",
    "synthetic_stream",
]
