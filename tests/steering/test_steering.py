"""Steering arithmetic: IMU quaternions, heading error, pulses, corrections."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vineplan.errors import InvalidInputError
from vineplan.gearmotor import Gearmotor
from vineplan.kinematics import device_frame
from vineplan.steering import (
    corrected_target,
    heading_error,
    imu_heading,
    quaternion_from_axes,
    quaternion_matrix,
    steer_pulses,
)

unit = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1)


@given(forward=unit, up=unit)
def test_the_imu_heading_is_the_forward_axis(forward, up):
    if abs(np.dot(forward, up)) / (np.linalg.norm(forward) * np.linalg.norm(up)) > 0.99:
        up = np.cross(forward, [0.3, 0.5, 0.7])
    q = quaternion_from_axes(forward, up)
    assert math.isclose(np.linalg.norm(q), 1.0, rel_tol=1e-9)
    r = quaternion_matrix(q)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9) and np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(imu_heading(q), forward / np.linalg.norm(forward), atol=1e-9)


def test_bad_quaternion():
    with pytest.raises(InvalidInputError, match="orientation"):
        imu_heading((math.nan, 0, 0, 0))


def test_heading_error_and_correction_past_the_miss():
    assert heading_error(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])) == pytest.approx(math.pi / 2)
    frame = device_frame(np.array([1.0, 0.0, 0.0]))
    target = np.array([math.cos(0.7), -math.sin(0.7), 0.0])   # 40 deg right, world
    measured = np.array([math.cos(0.5), -math.sin(0.5), 0.0])  # fell 11 deg short
    d = corrected_target(target, measured, frame)
    assert np.linalg.norm(d) == pytest.approx(1.0)
    pushed = frame @ d
    assert heading_error(pushed, np.array([1.0, 0, 0])) > 0.7   # asks for more than 40 deg


def test_pulses_turn_each_motor_by_its_change(robot):
    gm = Gearmotor.of(robot)
    goal = np.array([9.7, -6.4, 0.005])
    pulses = steer_pulses(gm, np.zeros(3), goal, duty=0.8, max_duration_s=60.0)
    assert [p.motor for p in pulses] == [0, 1]   # the third change is below a pulse
    for p in pulses:
        assert gm.turn(p.duty, p.duration_s) == pytest.approx(goal[p.motor])
    capped = steer_pulses(gm, np.zeros(3), goal, duty=0.8, max_duration_s=0.5)
    assert all(p.duration_s == 0.5 for p in capped)
