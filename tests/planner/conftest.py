"""Fixtures for the planner tests."""

from __future__ import annotations

import pytest

from vineplan.robot import Robot, bundled_robot_path, load_robot


@pytest.fixture(scope="session")
def long_reach() -> Robot:
    """The documented long-reach variant (models/robots/long_reach.yaml) for water mains."""
    return load_robot(bundled_robot_path("long_reach"))


@pytest.fixture(scope="session")
def soft_joint(robot) -> Robot:
    """The default robot with the former joint-stiffness estimate, 0.012 N*m/rad: a joint
    soft enough that the horizontal tip droops 41 deg, for the tests of what a large
    passive droop does (the re-estimated 0.03 N*m/rad droops 20.6 deg)."""
    return robot.with_(joint_stiffness=0.012)


@pytest.fixture(scope="session")
def soft_roll(robot) -> Robot:
    """The default robot on a body too soft in torsion to hold a 45 deg up steer upright
    unbraced (roll_stiffness 0.004 < m c g sin 45 = 0.0081 N*m/rad: the tip falls over
    sideways), so an up steer needs the brace (statics.unbraced_steer_ok). The default
    body (0.2 N*m/rad) holds it: there the brace follows from the roll, not the direction."""
    return robot.with_(roll_stiffness=0.004)
