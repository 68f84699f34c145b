"""Fixtures for the pipe-network tests: bundled networks and wntr's example networks."""

from __future__ import annotations

from pathlib import Path

import pytest

from vineplan.network import PipeNetwork
from vineplan.network.io import load_network

BUNDLED = ("lab3d", "maze2d", "antigravity", "burrow")
EPANET = ("Net1", "Net2", "Net3", "ky4", "ky10", "Net6")


def epanet_path(name: str) -> Path:
    """A network shipped inside the installed wntr package (never downloaded)."""
    import wntr

    return Path(wntr.__file__).parent / "library" / "networks" / f"{name}.inp"


@pytest.fixture(scope="session")
def bundled() -> dict[str, PipeNetwork]:
    return {name: load_network(name) for name in BUNDLED}


@pytest.fixture(scope="session")
def net1_text() -> str:
    return epanet_path("Net1").read_text(encoding="utf-8")
