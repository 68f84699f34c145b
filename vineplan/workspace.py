"""Reachable workspace of the steering device (paper Sec. VI-A, Fig. 6).

The joint's limit is a cone (:func:`vineplan.kinematics.in_joint_cone`): the round
rigid sections touch when the tip axis tilts ``q_max`` from the device axis, in any
direction. The tendons pull right, left and up, so the *active* workspace is the up
half of that cone (``theta <= 0``), a half spherical cap of radius ``r_eff``. Down
directions (theta > 0) have no tendon and are reached only passively; they depend on
gravity and are the IK solver's business.

Analytic figures: a cap of half-angle ``q_max`` has solid angle ``2 pi (1 - cos q_max)``,
so the active half has ``Omega = pi (1 - cos q_max)`` (1.2291 sr for 52.5 deg) and area
``r_eff^2 Omega``; the largest angle off the device axis is ``q_max`` itself, in every
direction. The sampled figure asks the IK (:func:`vineplan.solve_ik`, device vertical as
in the paper's test) which sampled directions it reaches, so it measures what the model
delivers (tendon floors, torque limits, the contact points) rather than restating the
cone.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.kinematics import in_joint_cone, joint_angles_from_direction
from vineplan.robot import Robot
from vineplan.statics import STANDARD_GRAVITY
from vineplan.tolerances import tol

#: gravity in frame {2} for the paper's workspace test: device vertical, pointing down,
#: so the tip hangs along its axis and nothing droops sideways (m/s^2)
VERTICAL_GRAVITY = np.array([0.0, 0.0, STANDARD_GRAVITY])
#: the sampled solid angle's directions: how many, and the seed of their generator
WORKSPACE_SAMPLES = 4000
WORKSPACE_SEED = 20261214
#: the sampled directions fill a cap this much wider than the cone (rad), so the IK also
#: sees the directions just beyond its edge
SAMPLE_MARGIN = math.radians(5.0)


def in_active_workspace(robot: Robot, direction: np.ndarray, atol: float = tol.angle) -> bool:
    """Whether a direction (3,) in frame {2} is reached actively (no gravity needed).

    The joint cone of :func:`vineplan.kinematics.in_joint_cone` on its active side.
    """
    theta, beta = joint_angles_from_direction(direction)
    return bool(in_joint_cone(robot, theta, beta, atol))


def cone_directions(tilt: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    """Unit directions (..., 3) in frame {2} at ``tilt`` off the axis (rad) toward
    ``azimuth`` (rad about z from +x, right, through +y, up); arrays of one shape."""
    st = np.sin(tilt)
    return np.stack([st * np.cos(azimuth), st * np.sin(azimuth), np.cos(tilt)], axis=-1)


def sample_workspace(robot: Robot, n: int = 41) -> np.ndarray:
    """Tip positions (n, n, 3) m in frame {2} on a polar grid of the active half cone
    (tilt 0..q_max, azimuth 0..pi: right, up, left)."""
    if n < 2:
        raise InvalidInputError("n", n, "an integer >= 2")
    tilt, azimuth = np.meshgrid(np.linspace(0.0, robot.joint_limit, n), np.linspace(0.0, math.pi, n),
                                indexing="ij")
    return cone_directions(tilt, azimuth) * robot.r_eff


def workspace_boundary(robot: Robot, n: int = 50) -> np.ndarray:
    """Closed boundary curve of the active workspace, (2 n + 1, 3) tip positions (m): the
    cone's edge from right over up to left, then back along the level plane."""
    q = robot.joint_limit
    s = np.linspace(0.0, 1.0, n, endpoint=False)
    edge = cone_directions(np.full(n, q), math.pi * s)
    level = cone_directions(q * np.abs(1.0 - 2.0 * s), np.where(s < 0.5, math.pi, 0.0))
    curve = np.concatenate([edge, level, edge[:1]])
    return curve * robot.r_eff


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (n, 3) on the sphere (golden-angle spiral)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def sample_cap(half_angle: float, n: int, seed: int) -> np.ndarray:
    """``n`` uniformly random unit vectors (n, 3) in the cap within ``half_angle`` (rad) of
    +z, from a generator seeded with ``seed`` (uniform in cos(tilt) and azimuth)."""
    rng = np.random.default_rng(seed)
    cos_tilt = 1.0 - rng.random(n) * (1.0 - math.cos(half_angle))
    azimuth = rng.random(n) * 2.0 * math.pi
    return cone_directions(np.arccos(cos_tilt), azimuth)


@dataclass(frozen=True)
class WorkspaceSummary:
    """Figures of the active workspace. Angles in rad, lengths in m, solid angles in sr.

    ``solid_angle_sampled`` is what the IK reaches of ``samples`` random directions with
    the device vertical (:data:`VERTICAL_GRAVITY`), ``backend`` the IK backend used.
    """

    max_steer_right: float
    max_steer_left: float
    max_steer_up: float
    max_off_axis: float
    sphere_radius: float
    solid_angle_analytic: float
    solid_angle_sampled: float
    area_analytic: float
    samples: int
    backend: str = "fast"

    def to_dict(self) -> dict[str, float]:
        out = asdict(self)
        for key in ("max_steer_right", "max_steer_left", "max_steer_up", "max_off_axis"):
            out[key + "_deg"] = math.degrees(out[key])
        return out


def workspace_summary(robot: Robot, samples: int = WORKSPACE_SAMPLES, *, backend: str = "fast",
                      seed: int = WORKSPACE_SEED) -> WorkspaceSummary:
    """Analytic workspace figures, and the solid angle re-measured through the IK.

    ``samples`` random directions (fixed ``seed``) in a cap :data:`SAMPLE_MARGIN` wider
    than the cone are solved by :func:`vineplan.solve_ik` (``backend``, device vertical);
    the reached fraction times the cap's solid angle, counting only the active side
    (up or level, y >= 0), is the sampled solid angle.
    """
    from vineplan.ik import solve_ik

    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InvalidInputError("samples", samples, "an integer >= 1")
    q = robot.joint_limit
    omega = math.pi * (1.0 - math.cos(q))
    cap = min(q + SAMPLE_MARGIN, math.pi)
    dirs = sample_cap(cap, samples, seed)
    reached = sum(solve_ik(robot, d, gravity=VERTICAL_GRAVITY, backend=backend).reachable
                  for d in dirs if d[1] >= 0.0)
    return WorkspaceSummary(
        max_steer_right=q,
        max_steer_left=q,
        max_steer_up=q,
        max_off_axis=q,
        sphere_radius=robot.r_eff,
        solid_angle_analytic=omega,
        solid_angle_sampled=2.0 * math.pi * (1.0 - math.cos(cap)) * reached / samples,
        area_analytic=omega * robot.r_eff**2,
        samples=samples,
        backend=backend,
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
    # the joint cone: its whole edge (the down half is reached only passively) and a few
    # of its generating lines from the joint centre
    ring = cone_directions(np.full(121, robot.joint_limit), np.linspace(0, 2 * math.pi, 121)) * robot.r_eff * 1e3
    ax.plot(ring[:, 0], ring[:, 2], ring[:, 1], color="tab:gray", lw=1, ls=":",
            label=f"joint cone, tilt {math.degrees(robot.joint_limit):.1f} deg (down half passive)")
    for a in np.linspace(0, 2 * math.pi, 8, endpoint=False):
        tip = cone_directions(robot.joint_limit, a) * robot.r_eff * 1e3
        ax.plot([0, tip[0]], [0, tip[2]], [0, tip[1]], color="tab:gray", lw=0.6, alpha=0.6)
    ax.scatter([0], [0], [0], color="k", s=20)
    ax.set_xlabel("x, right (mm)")
    ax.set_ylabel("z, forward (mm)")
    ax.set_zlabel("y, up (mm)")
    ax.set_title(
        f"Active workspace in frame {{2}}: the up half of the joint cone, r_eff = "
        f"{robot.r_eff * 1e3:.1f} mm, tilt <= {math.degrees(robot.joint_limit):.1f} deg"
    )
    ax.set_box_aspect((1, 1, 0.6))
    ax.view_init(elev=20, azim=-60)
    ax.legend(loc="upper left")
    path = Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


__all__ = [
    "VERTICAL_GRAVITY",
    "WorkspaceSummary",
    "cone_directions",
    "fibonacci_sphere",
    "in_active_workspace",
    "plot_workspace",
    "sample_cap",
    "sample_workspace",
    "workspace_boundary",
    "workspace_summary",
]
