"""Shared fixtures, and the Hypothesis profiles every property test runs under.

Profiles (pick one with ``VINEPLAN_HYPOTHESIS_PROFILE``; default ``ci`` when the ``CI``
environment variable is set, else ``dev``):

- ``ci``: derandomized (the same examples every run, as Hypothesis does by itself under
  ``CI=true``), no example database, no deadline;
- ``dev``: random examples, a new set each run (the local default), no deadline;
- ``fuzz``: random and :data:`FUZZ_FACTOR` times as many examples (``make fuzz``).

No profile has a deadline: a test's verdict must not depend on machine load. Tests
that fix their own budget write ``@settings(max_examples=examples(60))`` so that the
fuzz profile scales it too. Every Hypothesis test gets the ``property`` marker
(``pytest -m property`` selects them all).
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import pytest
from hypothesis import HealthCheck, is_hypothesis_test, settings

import vineplan

#: environment variable naming the Hypothesis profile
PROFILE_ENV = "VINEPLAN_HYPOTHESIS_PROFILE"
#: how many times more examples the fuzz profile runs
FUZZ_FACTOR = 20

settings.register_profile("ci", derandomize=True, database=None, deadline=None,
                          print_blob=True, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", derandomize=False, deadline=None)
settings.register_profile("fuzz", derandomize=False, deadline=None,
                          max_examples=FUZZ_FACTOR * settings.get_profile("default").max_examples,
                          suppress_health_check=[HealthCheck.too_slow])


def profile_name(environ: Mapping[str, str] = os.environ) -> str:
    """The profile to load: ``$VINEPLAN_HYPOTHESIS_PROFILE``, else ci under CI, else dev."""
    name = environ.get(PROFILE_ENV)
    if name:
        return name
    return "ci" if environ.get("CI") else "dev"


PROFILE = profile_name()
settings.load_profile(PROFILE)  # an unknown name raises InvalidArgument, naming the profiles


def examples(n: int) -> int:
    """A test's own example budget ``n``, times :data:`FUZZ_FACTOR` under the fuzz profile."""
    return n * FUZZ_FACTOR if PROFILE == "fuzz" else n


#: set (to anything but "" or "0") to run the seeded sweeps at their full size (`make test-all`)
FULL_SWEEPS_ENV = "VINEPLAN_FULL_SWEEPS"
FULL_SWEEPS = os.environ.get(FULL_SWEEPS_ENV, "") not in ("", "0") or PROFILE == "fuzz"


def sweep_size(n: int) -> int:
    """A seeded sweep's size: ``n`` under `make test-all` (``VINEPLAN_FULL_SWEEPS=1``) or
    the fuzz profile, else its first quarter (the same seed, the same first draws), so
    that `make test` stays well inside CI's 15 minutes on 2 cores."""
    return n if FULL_SWEEPS else max(1, n // 4)


def pytest_report_header(config: pytest.Config) -> str:
    return (f"hypothesis profile: {PROFILE} (set {PROFILE_ENV} to change); seeded sweeps "
            f"{'full' if FULL_SWEEPS else 'a quarter'} (set {FULL_SWEEPS_ENV}=1 for full)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if is_hypothesis_test(getattr(item, "obj", None)):
            item.add_marker(pytest.mark.property)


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
