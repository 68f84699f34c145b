"""Pure steering arithmetic for the supervisor: IMU heading, target error, PWM pulses.

Functions of arrays and the robot model, no state: the supervisor composes them.

>>> import numpy as np
>>> q = quaternion_from_axes(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]))
>>> [float(round(v, 9)) + 0.0 for v in imu_heading(q)]
[1.0, 0.0, 0.0]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.gearmotor import Gearmotor
from vineplan.port import MotorPWM

#: spool angle changes below this are not worth a pulse (rad; 0.6 deg of spool, 18 um of tendon)
MIN_PULSE_ANGLE = 0.01


def quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation matrix of a (4,) quaternion (w, x, y, z), normalised here."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-9:
        raise InvalidInputError("orientation", tuple(q), "a finite non-zero quaternion (w, x, y, z)")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def imu_heading(q: Sequence[float]) -> np.ndarray:
    """(3,) unit tip heading in the world from an IMU quaternion: ``R(q) @ (0, 1, 0)``
    ({imu} y is forward along the tip, vineplan.port)."""
    return quaternion_matrix(q)[:, 1]


def quaternion_from_axes(forward: np.ndarray, up: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the {imu} frame whose y is ``forward`` and z is as near ``up`` as
    possible ((3,) world vectors); x = y cross z is the tip's right."""
    y = np.asarray(forward, dtype=float)
    y = y / np.linalg.norm(y)
    z = np.asarray(up, dtype=float) - float(np.dot(up, y)) * y
    if np.linalg.norm(z) < 1e-9:
        z = np.array([0.0, 1.0, 0.0]) - y[1] * y
    z = z / np.linalg.norm(z)
    m = np.column_stack((np.cross(y, z), y, z))
    # Shepperd's method, branch on the largest diagonal term
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = ((m[k, j] - m[j, k]) / s, *v)
    return tuple(float(c) for c in q)  # type: ignore[return-value]


def heading_error(measured: np.ndarray, target: np.ndarray) -> float:
    """Angle (rad) between two (3,) world directions."""
    a = np.asarray(measured, dtype=float)
    b = np.asarray(target, dtype=float)
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.acos(max(-1.0, min(1.0, c)))


def corrected_target(target: np.ndarray, measured: np.ndarray, frame: np.ndarray,
                     gain: float = 1.0) -> np.ndarray:
    """Next IK target in frame {2}: the target pushed past the miss, ``t + gain (t - m)``.

    ``target``, ``measured`` : (3,) unit world directions; ``frame`` : (3, 3) axes of {2}
    in the world (``kinematics.device_frame`` of the incoming heading). Returns (3,) unit.
    """
    t = frame.T @ np.asarray(target, dtype=float)
    m = frame.T @ np.asarray(measured, dtype=float)
    d = t + gain * (t - m)
    d[2] = max(0.05, d[2])  # never ask for a target behind the joint plane
    return d / np.linalg.norm(d)


def steer_pulses(gearmotor: Gearmotor, current: np.ndarray, goal: np.ndarray, *,
                 duty: float, loads: np.ndarray | None = None,
                 max_duration_s: float) -> list[MotorPWM]:
    """MotorPWM pulses that turn the spools from ``current`` to ``goal``.

    ``current``, ``goal`` : (3,) spool angles, rad (right, left, up). ``loads`` : (3,)
    N*m tendon load at each spool (default 0). Each pulse is capped at
    ``max_duration_s`` (the caller sends the rest when it ends). Motors whose change is
    below :data:`MIN_PULSE_ANGLE` get none.
    """
    loads = np.zeros(3) if loads is None else np.asarray(loads, dtype=float)
    pulses = []
    for motor in range(3):
        delta = float(goal[motor] - current[motor])
        if abs(delta) < MIN_PULSE_ANGLE:
            continue
        d, duration = gearmotor.pulse_for(delta, duty=duty, load=float(loads[motor]))
        pulses.append(MotorPWM(motor, d, min(duration, max_duration_s)))
    return pulses


__all__ = [
    "MIN_PULSE_ANGLE",
    "corrected_target",
    "heading_error",
    "imu_heading",
    "quaternion_from_axes",
    "quaternion_matrix",
    "steer_pulses",
]
