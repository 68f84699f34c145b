"""Fixtures for the planner tests."""

from __future__ import annotations

import pytest

from vineplan.robot import Robot, bundled_robot_path, load_robot


@pytest.fixture(scope="session")
def long_reach() -> Robot:
    """The documented long-reach variant (models/robots/long_reach.yaml) for water mains."""
    return load_robot(bundled_robot_path("long_reach"))
