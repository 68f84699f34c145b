"""The "fast" backend's compiled solver: built once, cached on disk, never at import."""

from __future__ import annotations

import subprocess
import sys

import pytest

import vineplan
from vineplan import ik, ik_backends
from vineplan.errors import SolverError


def test_library_is_cached_by_hash_and_reused(robot):
    ik.solve_ik(robot, [0, 0, 1], backend="fast")
    libs = sorted(ik.cache_dir().glob("vineplan_ik_fast_*.so"))
    assert len(libs) == 1
    before = libs[0].stat().st_mtime_ns
    ik_backends.compiled_sqp(ik.ik_problem(robot))  # a second build loads, does not recompile
    assert libs[0].stat().st_mtime_ns == before


def test_another_robot_gets_its_own_library(robot):
    other = robot.with_(tip_mass=0.05)
    ik.solve_ik(other, [0, 0, 1], backend="fast")
    assert len(list(ik.cache_dir().glob("vineplan_ik_fast_*.so"))) == 2


def test_missing_compiler_is_a_clear_error(robot, tmp_path, monkeypatch):
    monkeypatch.setenv("VINEPLAN_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler-vineplan")
    with pytest.raises(SolverError, match="no-such-compiler-vineplan"):
        ik_backends.compiled_sqp(ik.ik_problem(robot.with_(tip_mass=0.07)))


def test_import_builds_nothing(tmp_path):
    code = ("import os, vineplan, vineplan.ik; "
            "print(len(os.listdir(os.environ['VINEPLAN_CACHE_DIR'])), 'casadi' in __import__('sys').modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"VINEPLAN_CACHE_DIR": str(tmp_path), "PATH": ""}).stdout.split()
    assert out == ["0", "False"]
    assert vineplan.solve_ik is ik.solve_ik
