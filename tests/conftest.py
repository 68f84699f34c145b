"""Shared fixtures."""

from __future__ import annotations

import os

import pytest

import vineplan


@pytest.fixture(scope="session")
def robot() -> vineplan.Robot:
    """The bundled default robot (the paper's device)."""
    return vineplan.load_robot()


@pytest.fixture(scope="session", autouse=True)
def _private_solver_cache(tmp_path_factory):
    """Compile the "fast" IK backend into a temporary cache, not the user's: the IK,
    the workspace's sampled figure and the planner's IK check all build it."""
    old = os.environ.get("VINEPLAN_CACHE_DIR")
    os.environ["VINEPLAN_CACHE_DIR"] = str(tmp_path_factory.mktemp("ik-cache"))
    yield
    if old is None:
        os.environ.pop("VINEPLAN_CACHE_DIR", None)
    else:
        os.environ["VINEPLAN_CACHE_DIR"] = old
