"""Fixtures for the localization tests: bundled networks and synthetic sensor streams."""

from __future__ import annotations

import pytest

from vineplan.network import PipeNetwork, load_network
from vineplan.synthetic import SensorNoise, synthetic_stream


@pytest.fixture(scope="session")
def lab3d() -> PipeNetwork:
    return load_network("lab3d")


@pytest.fixture(scope="session")
def burrow() -> PipeNetwork:
    return load_network("burrow")


@pytest.fixture(scope="session")
def maze2d() -> PipeNetwork:
    return load_network("maze2d")


@pytest.fixture(scope="session")
def lab3d_clean(lab3d):
    """Noise-free stream through the lab system (exact odometry, no bias, the heading the
    centreline's tangent)."""
    return synthetic_stream(lab3d, noise=SensorNoise.none(), speed_m_s=0.05, tip_chord_m=0.0)


@pytest.fixture(scope="session")
def lab3d_noisy(lab3d):
    """BNO055-like noise, 0.21 mm encoder counts, 1.5 % odometry scale error, 100 Hz."""
    return synthetic_stream(lab3d, seed=7)
