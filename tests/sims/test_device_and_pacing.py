"""The gearmotor model, the installed slack, gearbox wear; pacing to the wall clock."""

from __future__ import annotations

import pytest

from sims import VineSim
from sims.device import Device, SpoolMotor, installed_spool_angles
from sims.pacing import Paced
from tests.port.contract import PortContract
from tests.sims.conftest import keep_alive
from vineplan import kinematics
from vineplan import port as P
from vineplan.errors import InvalidInputError
from vineplan.gearmotor import Gearmotor


@pytest.fixture
def gm(robot):
    return Gearmotor.of(robot)


def test_torque_speed_line(gm):
    m = SpoolMotor(gm, running=True, duty=0.8)
    assert m.speed(0.0) == pytest.approx(0.8 * gm.free_speed)
    half = 0.4 * gm.stall_torque
    assert m.speed(half) == pytest.approx(0.4 * gm.free_speed)
    assert m.speed(0.8 * gm.stall_torque) == 0.0                 # stalls at duty x stall torque
    assert SpoolMotor(gm).speed(0.0) == 0.0                       # stopped: holds (no back-drive)
    paying_out = SpoolMotor(gm, running=True, duty=-0.5)
    assert paying_out.speed(0.01) == pytest.approx(-0.5 * gm.free_speed)
    assert gm.stall_torque == pytest.approx(13.0e-3)


def test_the_device_uses_the_supervisors_gearmotor_model(robot):
    """One model: the simulator's spool speed is vineplan.gearmotor's, bit for bit."""
    gm = Gearmotor.of(robot)
    for duty in (-1.0, -0.3, 0.2, 0.8, 1.0):
        for load in (0.0, 0.002, 0.006, 0.02):
            assert SpoolMotor(gm, running=True, duty=duty).speed(load) == gm.speed(duty, load)
    assert Device(robot).motors[0].model == gm


def test_gearbox_wear_lowers_the_stall_torque(robot):
    worn = SpoolMotor(Gearmotor.of(robot, wear_per_hour=0.1), running=True, duty=1.0,
                      run_time_s=3600.0)
    assert worn.available_torque == pytest.approx(0.9 * robot.stall_torque)
    assert worn.speed(0.95 * robot.stall_torque) == 0.0
    jammed = SpoolMotor(Gearmotor.of(robot), running=True, duty=1.0, torque_scale=0.0)
    assert jammed.speed(0.0) == 0.0                               # a jammed gearbox cannot wind in


def test_a_motor_pulling_the_tip_into_the_wall_stalls_at_its_blocked_force(make_sim, robot):
    """In a straight pipe the wall stops the tip: the tendon tension rises until the load
    reaches the stall torque (7.4 N blocked force), less what the worn gearbox lost."""
    def stall_tension(wear):
        sim = make_sim("maze2d", start_arc=0.05,
                       motor=Gearmotor.of(robot, wear_per_hour=wear))
        sim.device.motors[0].run_time_s = 3600.0                   # an hour of use behind it
        sim.send(P.MotorPWM(0, 1.0, 30.0))
        tm = keep_alive(sim, 20.0)
        assert tm.motors[0].stalled and P.Fault.MOTOR_STALL in tm.faults
        return sim.truth().tensions[0], sim.device.motors[0].available_torque
    new, torque_new = stall_tension(0.0)
    worn, torque_worn = stall_tension(0.2)                        # a fifth lost per hour
    assert new == pytest.approx(robot.blocked_force, rel=0.02)
    assert torque_worn == pytest.approx(0.8 * torque_new, rel=0.01)
    assert worn == pytest.approx(0.8 * new, rel=0.03)


def test_installed_slack_lets_the_tip_reach_the_opposite_limit(robot):
    phi = installed_spool_angles(robot)
    q = robot.joint_limit
    reach = [kinematics.spool_angles(robot, 0.0, -q)[0], kinematics.spool_angles(robot, 0.0, q)[1],
             kinematics.spool_angles(robot, q, 0.0)[2]]
    assert phi == pytest.approx(tuple(reach))
    assert all(p < 0 for p in phi)
    # and straight, all three are slack: no tension
    d = Device(robot)
    assert d.tensions_at(0.0, 0.0) == (0.0, 0.0, 0.0)


class FakeWall:
    def __init__(self):
        self.t = 0.0
        self.slept = []

    def clock(self):
        return self.t

    def sleep(self, dt):
        self.slept.append(dt)
        self.t += dt


def test_paced_keeps_simulated_time_at_the_wall_pace(robot):
    wall = FakeWall()
    sim = VineSim(robot, "maze2d")
    paced = Paced(sim, 10.0, clock=wall.clock, sleep=wall.sleep)
    while sim.now() < 5.0 - 1e-9:
        paced.poll(0.05)
    assert sim.now() == pytest.approx(5.0)
    assert wall.t == pytest.approx(0.5, abs=1e-3)                 # 10x real time
    assert sum(wall.slept) == pytest.approx(wall.t)


def test_paced_refuses_a_bad_factor(robot):
    with pytest.raises(InvalidInputError, match="factor"):
        Paced(VineSim(robot, "maze2d"), 0.0)


class TestPacedSimPort(PortContract):
    @pytest.fixture
    def port(self, robot):
        wall = FakeWall()
        p = Paced(VineSim(robot, "maze2d", seed=5), 100.0, clock=wall.clock, sleep=wall.sleep)
        yield p
        p.close()
