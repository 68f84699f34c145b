"""Fixtures of the IK tests: both backends, an empty solver cache (the session's private
solver cache is in tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture(params=["ipopt", "fast"])
def backend(request) -> str:
    return request.param


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    """A cache folder of the test's own: the session's (tests/conftest.py) already holds
    the libraries of every robot an earlier test solved for, in whatever order they ran."""
    monkeypatch.setenv("VINEPLAN_CACHE_DIR", str(tmp_path))
    return tmp_path
