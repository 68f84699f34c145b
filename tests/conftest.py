"""Shared fixtures."""

from __future__ import annotations

import pytest

import vineplan


@pytest.fixture(scope="session")
def robot() -> vineplan.Robot:
    """The bundled default robot (the paper's device)."""
    return vineplan.load_robot()
