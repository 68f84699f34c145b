"""Fixtures of the IK tests: both backends (the private solver cache is in tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture(params=["ipopt", "fast"])
def backend(request) -> str:
    return request.param
