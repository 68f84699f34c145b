"""Reachable workspace (paper Sec. VI-A, Fig. 6) and its CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vineplan import kinematics, workspace
from vineplan.cli import main
from vineplan.errors import InvalidInputError
from vineplan.robot import load_robot

ROBOT = load_robot()


def test_summary_is_the_cone_and_the_analytic_solid_angle():
    s = workspace.workspace_summary(ROBOT, samples=1000)
    assert math.degrees(s.max_steer_right) == pytest.approx(52.5)
    assert math.degrees(s.max_steer_up) == pytest.approx(52.5)
    # the paper measured 51.7 deg, 1.54 % below the model's 52.5 deg
    assert abs(51.7 - math.degrees(s.max_steer_right)) / 52.5 == pytest.approx(0.0154, abs=5e-4)
    assert s.sphere_radius == pytest.approx(0.0883)
    # issue 9: the up half of the cone, pi (1 - cos q_max) = 1.2291 sr; the largest tilt
    # is the cone's 52.5 deg (the box's corner had 68.2 deg)
    assert s.solid_angle_analytic == pytest.approx(1.2291, abs=1e-4)
    assert s.solid_angle_analytic == pytest.approx(math.pi * (1 - math.cos(ROBOT.joint_limit)))
    assert math.degrees(s.max_off_axis) == pytest.approx(52.5)


@pytest.fixture(scope="module")
def sampled():
    return workspace.workspace_summary(ROBOT, samples=2000)


def test_sampled_solid_angle_is_what_the_ik_reaches(sampled):
    """The IK reaches nearly all of the half cone, device vertical: a little less, since
    the up tendon's holding tension lifts the tip off the level plane and the tip stops
    short of the contact points. (2000 samples: about 2.6 % binomial spread.)"""
    s = sampled
    assert s.samples == 2000 and s.backend == "fast"
    assert 0.90 * s.solid_angle_analytic < s.solid_angle_sampled < 1.03 * s.solid_angle_analytic
    # deterministic: a fixed seed, the same figure every run
    again = workspace.workspace_summary(ROBOT, samples=2000)
    assert again.solid_angle_sampled == s.solid_angle_sampled


def test_sampled_solid_angle_shrinks_with_weak_motors(sampled):
    """The sampled figure comes from the IK, not the cone: with a tenth of the stall
    torque the tendons reach less, while the analytic figure is the geometry's."""
    weak = ROBOT.with_(stall_torque=ROBOT.stall_torque / 10)
    s = workspace.workspace_summary(weak, samples=500)
    assert s.solid_angle_analytic == pytest.approx(sampled.solid_angle_analytic)
    assert s.solid_angle_sampled < 0.8 * sampled.solid_angle_sampled


def test_sample_count_is_checked():
    with pytest.raises(InvalidInputError, match="samples"):
        workspace.workspace_summary(ROBOT, samples=0)


def test_sampled_points_lie_on_the_sphere_of_radius_r_eff():
    pts = workspace.sample_workspace(ROBOT, 21)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=-1), ROBOT.r_eff)
    assert np.all(pts[..., 1] >= -1e-15)  # actively only up (y >= 0)


def test_workspace_is_symmetric_left_right():
    pts = workspace.sample_workspace(ROBOT, 31).reshape(-1, 3)
    mirrored = pts * np.array([-1.0, 1.0, 1.0])
    # every mirrored sample is itself a sample
    dist = np.min(np.linalg.norm(mirrored[:, None, :] - pts[None, :, :], axis=-1), axis=1)
    assert dist.max() < 1e-12
    dirs = workspace.fibonacci_sphere(5000)
    inside = np.array([workspace.in_active_workspace(ROBOT, d) for d in dirs])
    inside_mirror = np.array([workspace.in_active_workspace(ROBOT, d * [-1, 1, 1]) for d in dirs])
    assert np.array_equal(inside, inside_mirror)


def test_membership_at_the_edges():
    q = ROBOT.joint_limit
    assert not workspace.in_active_workspace(ROBOT, kinematics.tip_direction(-q, q))  # box corner: 68 deg tilt
    assert workspace.in_active_workspace(ROBOT, kinematics.tip_direction(0.0, q))
    assert workspace.in_active_workspace(ROBOT, kinematics.tip_direction(-q, 0.0))
    assert workspace.in_active_workspace(ROBOT, [0, 0, 1])
    assert not workspace.in_active_workspace(ROBOT, kinematics.tip_direction(-q - 0.01, 0))
    assert not workspace.in_active_workspace(ROBOT, kinematics.tip_direction(0.1, 0))  # down is passive
    assert not workspace.in_active_workspace(ROBOT, [0, 0, -1])


def test_boundary_is_closed_and_on_the_cone_or_level():
    edge = workspace.workspace_boundary(ROBOT, 20)
    np.testing.assert_allclose(edge[0], edge[-1])
    np.testing.assert_allclose(np.linalg.norm(edge, axis=1), ROBOT.r_eff)
    q = ROBOT.joint_limit
    for p in edge:
        theta, beta = kinematics.joint_angles_from_direction(p)
        on_edge = min(abs(kinematics.tilt_angle(theta, beta) - q), abs(theta))
        assert on_edge < 1e-9
        assert kinematics.in_joint_cone(ROBOT, theta, beta)


def test_sampled_workspace_is_inside_the_active_cone():
    pts = workspace.sample_workspace(ROBOT, 15).reshape(-1, 3)
    assert all(workspace.in_active_workspace(ROBOT, p) for p in pts)


def test_cli_prints_figures_and_draws(tmp_path, capsys):
    out = tmp_path / "ws.png"
    assert main(["workspace", "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "52.5" in text and "88.3 mm" in text
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_json(capsys):
    assert main(["workspace", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["max_steer_right_deg"] == pytest.approx(52.5)
    assert data["sphere_radius"] == pytest.approx(0.0883)


def test_cli_bad_robot_file_is_one_clear_line(tmp_path, capsys):
    bad = tmp_path / "r.yaml"
    bad.write_text("geometry: {}\n")
    assert main(["--robot", str(bad), "workspace"]) == 2
    err = capsys.readouterr().err
    assert "error" in err and str(bad) in err and "Traceback" not in err
