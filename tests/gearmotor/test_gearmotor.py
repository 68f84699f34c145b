"""The spool gearmotor model: the pulse for an angle turns that angle; stalls; bad input."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vineplan.errors import InvalidInputError
from vineplan.gearmotor import FREE_SPEED_RAD_S, MAX_WEAR, Gearmotor


@pytest.fixture
def gm(robot):
    return Gearmotor.of(robot)


def test_of_robot_uses_its_measured_stall_torque(gm, robot):
    assert gm.stall_torque == robot.stall_torque == pytest.approx(0.013)
    assert gm.free_speed == pytest.approx(25 * 2 * math.pi / 60) == FREE_SPEED_RAD_S


@given(angle=st.floats(-30, 30).filter(lambda a: abs(a) > 1e-6),
       duty=st.floats(0.3, 1.0), load_fraction=st.floats(0.0, 0.25))
def test_the_pulse_for_an_angle_turns_that_angle(angle, duty, load_fraction):
    gm = Gearmotor(stall_torque=0.013)
    load = load_fraction * gm.stall_torque
    d, duration = gm.pulse_for(angle, duty=duty, load=load)
    assert math.copysign(1, d) == math.copysign(1, angle) and abs(d) == duty
    turned = gm.turn(d, duration, load if angle > 0 else 0.0)
    assert turned == pytest.approx(angle, rel=1e-9, abs=1e-12)


def test_load_slows_winding_in_and_stalls_it(gm):
    assert gm.speed(0.8, load=0.0) > gm.speed(0.8, load=0.004) > 0.0
    assert gm.speed(0.5, load=0.007) == 0.0 and gm.stalls(0.5, 0.007)
    assert not gm.stalls(0.8, 0.0065)
    assert gm.speed(-0.5, load=0.01) == pytest.approx(-0.5 * gm.free_speed)  # paying out
    assert gm.speed(0.0) == 0.0
    with pytest.raises(InvalidInputError, match="stalls"):
        gm.pulse_for(1.0, duty=0.5, load=0.007)


def test_min_duty_is_the_break_away(robot):
    gm = Gearmotor.of(robot, min_duty=0.1)
    assert gm.speed(0.05) == 0.0 and gm.speed(0.2) > 0.0


@pytest.mark.parametrize("bad", [math.nan, 1.5, -1.01, "0.5"])
def test_bad_duty(gm, bad):
    with pytest.raises(InvalidInputError, match="duty"):
        gm.speed(bad)


@pytest.mark.parametrize("field,value", [("stall_torque", 0.0), ("free_speed", math.inf),
                                         ("min_duty", 1.0)])
def test_bad_parameters(field, value):
    kwargs = {"stall_torque": 0.013, field: value}
    with pytest.raises(InvalidInputError, match=field):
        Gearmotor(**kwargs)


def test_wear_lowers_the_stall_torque_to_a_floor(robot):
    gm = Gearmotor.of(robot, wear_per_hour=0.2)
    assert gm.available_torque() == gm.stall_torque
    assert gm.available_torque(1800.0) == pytest.approx(0.9 * gm.stall_torque)
    assert gm.available_torque(100 * 3600.0) == pytest.approx((1 - MAX_WEAR) * gm.stall_torque)
    worn = gm.available_torque(3600.0)
    assert gm.speed(0.5, load=0.45 * gm.stall_torque, torque=worn) == 0.0   # worn: stalls
    assert gm.speed(0.5, load=0.45 * gm.stall_torque) > 0.0                 # new: turns
    assert gm.speed(0.5, torque=0.0) == 0.0                                 # jammed
    assert gm.speed(-0.5, torque=0.0) == pytest.approx(-0.5 * gm.free_speed)


@pytest.mark.parametrize("bad", [-0.1, math.nan])
def test_bad_wear(bad):
    with pytest.raises(InvalidInputError, match="wear_per_hour"):
        Gearmotor(stall_torque=0.013, wear_per_hour=bad)
