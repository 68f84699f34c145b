"""The simulator's equilibrium residual (sims.equilibrium): the core's model, compiled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sims.device import CONTACT_STIFFNESS, TENDON_STIFFNESS, Device
from sims.equilibrium import EquilibriumModel
from vineplan import kinematics, statics

INSIDE = [(0.0, 0.0), (0.2, -0.1), (-0.35, 0.4), (0.05, 0.6)]
#: and one beyond the joint cone (the joint stop acts)
POSES = [*INSIDE, (-0.7, -0.7)]
GRAVITY = (0.0, -9.81, 0.0)


@pytest.fixture(scope="module")
def models(robot):
    return (EquilibriumModel(robot, TENDON_STIFFNESS, CONTACT_STIFFNESS),
            EquilibriumModel(robot, TENDON_STIFFNESS, CONTACT_STIFFNESS, compiled=False))


def wound_for(robot, theta, beta, extra):
    """Wound-in lengths (m) that leave each tendon ``extra`` m beyond taut at a pose."""
    s = kinematics.tendon_shortening(robot, theta, beta)
    return tuple(float(v) + e for v, e in zip(s, extra))


@pytest.mark.parametrize("theta, beta", INSIDE)
def test_without_contact_it_is_the_statics_residual(robot, models, theta, beta):
    """Free walls, inside the joint cone: statics.equilibrium_residual (numpy) with the
    tendons' tensions, and the tendon paths' shortening, to rounding."""
    compiled, _ = models
    assert kinematics.tilt_angle(theta, beta) < robot.joint_limit
    extra = (2e-4, 0.0, -1e-4)          # taut, exactly taut, slack
    compiled.set(wound_for(robot, theta, beta, extra), (1.0, 1.0, 1.0), GRAVITY,
                 (0.0, 0.0, 1.0), 0.1, True)
    out = compiled.at(theta, beta)
    tensions = [TENDON_STIFFNESS * max(0.0, e) for e in extra]
    expect = statics.equilibrium_residual(robot, theta, beta, tensions, np.array(GRAVITY))
    np.testing.assert_allclose(out[0:2], expect, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out[6:9], tensions, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(out[9:12], kinematics.tendon_shortening(robot, theta, beta),
                               rtol=0, atol=1e-15)
    assert out[12] < 0.0                # no wall


@pytest.mark.parametrize("theta, beta", POSES)
@pytest.mark.parametrize("walls", [((0.0, 0.0, 1.0), 0.05, False), ((0.3, 0.0, 0.954), 0.1, False),
                                   ((0.0, 0.0, 1.0), 0.0, True)])
def test_the_jacobian_is_the_residuals_derivative(robot, models, theta, beta, walls):
    """Wall contact, the joint stop, taut and slack tendons: the exact Jacobian agrees
    with central differences, and the compiled function with the interpreted one."""
    compiled, interpreted = models
    axis = np.array(walls[0]) / np.linalg.norm(walls[0])
    for m in models:
        m.set(wound_for(robot, 0.0, 0.0, (3e-4, -2e-4, 1e-4)), (1.0, 1.0, 0.0), GRAVITY,
              tuple(axis), walls[1], walls[2])
    out = compiled.at(theta, beta)
    assert interpreted.at(theta, beta) == pytest.approx(out, rel=1e-12, abs=1e-15)
    h = 1e-7
    for col, (dt, db) in enumerate(((h, 0.0), (0.0, h))):
        up, down = compiled.at(theta + dt, beta + db), compiled.at(theta - dt, beta - db)
        fd = [(up[i] - down[i]) / (2 * h) for i in (0, 1)]
        scale = 1.0 + abs(out[2 + 2 * col]) + abs(out[3 + 2 * col])
        assert out[2 + 2 * col] == pytest.approx(fd[0], abs=1e-5 * scale)
        assert out[3 + 2 * col] == pytest.approx(fd[1], abs=1e-5 * scale)
    assert all(math.isfinite(v) for v in out)


def test_the_wall_pushes_the_tip_back_into_the_lumen(robot, models):
    """Outside the cone the residual points back towards the lumen's axis; the
    penetration is the angle beyond the cone."""
    compiled, _ = models
    compiled.set((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.1, False)
    out = compiled.at(0.0, 0.3)                          # turned right, 0.2 rad past the wall
    assert out[12] == pytest.approx(0.2, abs=1e-12)
    free = compiled.at(0.0, 0.09)
    assert free[12] == pytest.approx(-0.01, abs=1e-12)
    stiff = statics.stiffness_torque(robot, 0.0, 0.3)
    assert out[1] < stiff[1] < 0.0                       # the wall adds to the joint's return


def test_a_snapped_tendon_carries_nothing(robot, models):
    compiled, _ = models
    compiled.set((0.01, 0.01, 0.01), (1.0, 0.0, 1.0), GRAVITY, (0.0, 0.0, 1.0), 0.1, True)
    out = compiled.at(0.0, 0.0)
    assert out[6] > 0 and out[7] == 0.0 and out[8] > 0


def test_the_devices_solve_meets_the_tolerance_with_few_evaluations(robot):
    """Newton's method on the exact Jacobian: a full right pull converges to the
    residual tolerance; the pose's tensions are those at the pose taken."""
    from sims.device import RESIDUAL_TOLERANCE, Walls

    d = Device(robot)
    d.motors[0].phi = 2.0
    pose = d.solve(GRAVITY, Walls((0.0, 0.0, 1.0), 0.0, True), key=("test",))
    assert pose.residual <= RESIDUAL_TOLERANCE
    assert pose.beta > 0.1 and pose.theta > 0.0           # pulled right, and drooping
    assert pose.tensions == pytest.approx(d.tensions_at(pose.theta, pose.beta), rel=1e-12)
    assert d.evaluations <= 3 * pose.iterations + 1


def test_the_interpreted_model_steers_the_simulator_as_the_compiled_one(robot):
    """VineSim(compiled_model=False): no C compiler needed, the same functions
    interpreted by CasADi, the same run to rounding."""
    from sims import VineSim
    from tests.sims.conftest import keep_alive
    from vineplan import port as P

    runs = []
    for compiled in (True, False):
        sim = VineSim(robot, "maze2d", seed=4, start_arc=0.05, compiled_model=compiled)
        sim.send(P.MotorPWM(0, 1.0, 10.0))
        tm = keep_alive(sim, 10.0)
        runs.append((sim.truth(), tm))
    (a, ta), (b, tb) = runs
    assert a.theta == pytest.approx(b.theta, abs=1e-9) and a.beta == pytest.approx(b.beta, abs=1e-9)
    assert a.beta > 0.02 and a.tensions[0] > 0.1                 # it did steer
    assert ta.imu.orientation == pytest.approx(tb.imu.orientation, abs=1e-4)


def test_a_missing_compiler_is_a_clear_error(robot, monkeypatch, tmp_path):
    """No C compiler: the IK's error (naming it), with the interpreted alternative."""
    from sims import VineSim
    from vineplan.errors import SolverError

    monkeypatch.setenv("VINEPLAN_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler-vineplan")
    other = robot.with_(tip_mass=0.0731)             # a robot no other test compiled for
    with pytest.raises(SolverError, match="no-such-compiler-vineplan.*compiled_model=False"):
        VineSim(other, "maze2d")
    assert VineSim(other, "maze2d", compiled_model=False).device.model is not None
    assert not list(tmp_path.glob("*.so"))
