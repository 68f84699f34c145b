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


@pytest.fixture
def fresh_caches():
    """The planner's remembered tables and IK answers forgotten before and after the test
    (a replan reuses IK answers: a test of them starts and ends clean)."""
    from vineplan.planner import clear_caches

    clear_caches()
    yield
    clear_caches()
