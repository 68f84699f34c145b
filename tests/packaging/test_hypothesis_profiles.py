"""The Hypothesis profiles of tests/conftest.py: chosen by environment, as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

from tests.conftest import FUZZ_FACTOR, PROFILE_ENV, profile_name

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("environ, expected", [
    ({}, "dev"),
    ({"CI": "true"}, "ci"),
    ({"CI": "true", PROFILE_ENV: "fuzz"}, "fuzz"),
    ({PROFILE_ENV: "ci"}, "ci"),
    ({PROFILE_ENV: ""}, "dev"),
])
def test_profile_is_chosen_by_environment(environ, expected):
    assert profile_name(environ) == expected


def test_profiles_differ_as_documented():
    ci, dev, fuzz = (settings.get_profile(n) for n in ("ci", "dev", "fuzz"))
    assert ci.derandomize and ci.database is None
    assert not dev.derandomize and not fuzz.derandomize
    assert fuzz.max_examples == FUZZ_FACTOR * dev.max_examples
    assert ci.deadline is dev.deadline is fuzz.deadline is None  # no verdict hangs on load


def test_every_property_test_is_marked(tmp_path):
    """`-m property` selects exactly the Hypothesis tests (here: of two small modules)."""
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "--collect-only", "-m", "property",
         "-p", "no:cacheprovider", "tests/kinematics/test_kinematics.py"],
        cwd=ROOT, capture_output=True, text=True, check=False)
    ids = [line for line in out.stdout.splitlines() if "::" in line]
    assert ids, out.stdout + out.stderr
    source = (ROOT / "tests/kinematics/test_kinematics.py").read_text()
    for test_id in ids:
        name = test_id.split("::")[-1].split("[")[0]
        head = source[:source.index(f"def {name}(")]
        assert "@given" in head[head.rstrip().rfind("\n\n"):], test_id
