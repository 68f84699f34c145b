"""Fixtures of the IK tests: a private cache for the compiled solver, both backends."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_solver_cache(tmp_path_factory):
    """Compile the "fast" backend into a temporary cache, not the user's."""
    old = os.environ.get("VINEPLAN_CACHE_DIR")
    os.environ["VINEPLAN_CACHE_DIR"] = str(tmp_path_factory.mktemp("ik-cache"))
    yield
    if old is None:
        os.environ.pop("VINEPLAN_CACHE_DIR", None)
    else:
        os.environ["VINEPLAN_CACHE_DIR"] = old


@pytest.fixture(params=["ipopt", "fast"])
def backend(request) -> str:
    return request.param
