"""Reachable workspace of the steering device (paper Sec. VI-A, Fig. 6).

The paper characterised the workspace with the device vertical (gravity along the
device axis, so nothing droops): the tip reaches the directions with
``|beta| <= q_max`` (left/right, motors 0 and 1) and ``-q_max <= theta <= 0`` (up,
motor 2), a patch of the sphere of radius ``r_eff`` that the paper calls a truncated
quarter sphere. Down directions (theta > 0) have no tendon and are reached only
passively; they depend on gravity and are the IK solver's business.

Analytic figures: the surface element of ``d(theta, beta)`` is ``cos(theta)``, so the
patch's solid angle is ``Omega = 2 q_max sin(q_max)`` and its area ``r_eff^2 Omega``;
the largest angle off the device axis is at a corner, ``acos(cos^2 q_max)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.kinematics import in_joint_cone, joint_angles_from_direction, tip_direction
from vineplan.robot import Robot
from vineplan.tolerances import tol


def active_joint_bounds(robot: Robot) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((theta_lo, theta_hi), (beta_lo, beta_hi))`` (rad) reachable with the tendons alone."""
    q = robot.joint_limit
    return (-q, 0.0), (-q, q)


def in_active_workspace(robot: Robot, direction: np.ndarray, atol: float = tol.angle) -> bool:
    """Whether a direction (3,) in frame {2} is reached actively (no gravity needed).

    The joint cone of :func:`vineplan.kinematics.in_joint_cone` on its active side.
    """
    theta, beta = joint_angles_from_direction(direction)
    return bool(in_joint_cone(robot, theta, beta, atol))


def sample_workspace(robot: Robot, n: int = 41) -> np.ndarray:
    """Tip positions (n, n, 3) m in frame {2} on a grid of the active joint ranges."""
    if n < 2:
        raise InvalidInputError("n", n, "an integer >= 2")
    (t_lo, t_hi), (b_lo, b_hi) = active_joint_bounds(robot)
    theta, beta = np.meshgrid(np.linspace(t_lo, t_hi, n), np.linspace(b_lo, b_hi, n), indexing="ij")
    return np.moveaxis(tip_direction(theta, beta), 0, -1) * robot.r_eff


def workspace_boundary(robot: Robot, n: int = 50) -> np.ndarray:
    """Closed boundary curve of the active workspace, (4 n + 1, 3) tip positions (m)."""
    (t_lo, t_hi), (b_lo, b_hi) = active_joint_bounds(robot)
    s = np.linspace(0.0, 1.0, n, endpoint=False)
    theta = np.concatenate([np.full(n, t_hi), t_hi + (t_lo - t_hi) * s, np.full(n, t_lo), t_lo + (t_hi - t_lo) * s])
    beta = np.concatenate([b_lo + (b_hi - b_lo) * s, np.full(n, b_hi), b_hi + (b_lo - b_hi) * s, np.full(n, b_lo)])
    theta, beta = np.append(theta, theta[0]), np.append(beta, beta[0])
    return tip_direction(theta, beta).T * robot.r_eff


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (n, 3) on the sphere (golden-angle spiral)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


@dataclass(frozen=True)
class WorkspaceSummary:
    """Figures of the active workspace. Angles in rad, lengths in m, solid angles in sr."""

    max_steer_right: float
    max_steer_left: float
    max_steer_up: float
    max_off_axis: float
    sphere_radius: float
    solid_angle_analytic: float
    solid_angle_sampled: float
    area_analytic: float
    samples: int

    def to_dict(self) -> dict[str, float]:
        out = asdict(self)
        for key in ("max_steer_right", "max_steer_left", "max_steer_up", "max_off_axis"):
            out[key + "_deg"] = math.degrees(out[key])
        return out


def workspace_summary(robot: Robot, samples: int = 200_000) -> WorkspaceSummary:
    """Analytic workspace figures, and the solid angle re-measured by sampling the sphere."""
    q = robot.joint_limit
    dirs = fibonacci_sphere(samples)
    theta = -np.arcsin(np.clip(dirs[:, 1], -1, 1))
    beta = np.arctan2(dirs[:, 0], dirs[:, 2])
    inside = (theta >= -q) & (theta <= 0.0) & (np.abs(beta) <= q)
    omega = 2.0 * q * math.sin(q)
    return WorkspaceSummary(
        max_steer_right=q,
        max_steer_left=q,
        max_steer_up=q,
        max_off_axis=math.acos(math.cos(q) ** 2),
        sphere_radius=robot.r_eff,
        solid_angle_analytic=omega,
        solid_angle_sampled=4.0 * math.pi * float(np.mean(inside)),
        area_analytic=omega * robot.r_eff**2,
        samples=samples,
    )


def plot_workspace(robot: Robot, path: str | Path, n: int = 41) -> Path:
    """Draw the workspace surface and its boundary in frame {2} to a PNG file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = sample_workspace(robot, n) * 1e3
    edge = workspace_boundary(robot) * 1e3
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(pts[..., 0], pts[..., 2], pts[..., 1], color="tab:red", alpha=0.35, linewidth=0)
    ax.plot(edge[:, 0], edge[:, 2], edge[:, 1], color="tab:red", lw=2, label="boundary")
    ax.plot([0, 0], [0, robot.r_eff * 1e3], [0, 0], color="k", lw=1, ls="--", label="device axis (z)")
    ax.scatter([0], [0], [0], color="k", s=20)
    ax.set_xlabel("x, right (mm)")
    ax.set_ylabel("z, forward (mm)")
    ax.set_zlabel("y, up (mm)")
    summary = workspace_summary(robot, samples=20_000)
    ax.set_title(
        f"Active workspace in frame {{2}}: r_eff = {robot.r_eff * 1e3:.1f} mm, "
        f"+/-{math.degrees(summary.max_steer_right):.1f} deg L/R, "
        f"{math.degrees(summary.max_steer_up):.1f} deg up"
    )
    ax.set_box_aspect((1, 1, 0.6))
    ax.view_init(elev=20, azim=-60)
    ax.legend(loc="upper left")
    path = Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


__all__ = [
    "WorkspaceSummary",
    "active_joint_bounds",
    "fibonacci_sphere",
    "in_active_workspace",
    "plot_workspace",
    "sample_workspace",
    "workspace_boundary",
    "workspace_summary",
]
