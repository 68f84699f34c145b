"""The "fast" backend's compiled solver: built once, cached on disk, never at import."""

from __future__ import annotations

import subprocess
import sys

import pytest

import vineplan
from vineplan import ik, ik_backends
from vineplan.errors import SolverError


def libraries(folder):
    return sorted(folder.glob("vineplan_ik_fast_*.so"))


# compiled_sqp is what the fast engine is built with; solve_ik builds each engine once per
# process, so a solve would not reach this test's folder if an earlier test had used the robot
def test_library_is_cached_by_hash_and_reused(robot, empty_cache, monkeypatch):
    ik_backends.compiled_sqp(ik.ik_problem(robot))
    libs = libraries(empty_cache)
    assert len(libs) == 1
    before = libs[0].stat().st_mtime_ns
    monkeypatch.setenv("CC", "no-such-compiler-vineplan")  # a recompile would raise
    ik_backends.compiled_sqp(ik.ik_problem(robot))         # a second build loads the library
    assert libraries(empty_cache) == libs and libs[0].stat().st_mtime_ns == before


def test_another_robot_gets_its_own_library(robot, empty_cache):
    ik_backends.compiled_sqp(ik.ik_problem(robot))
    ik_backends.compiled_sqp(ik.ik_problem(robot.with_(tip_mass=0.05)))
    assert len(libraries(empty_cache)) == 2


def test_a_fresh_robot_solves_through_its_new_library(robot, empty_cache):
    """solve_ik's first fast solve for a robot compiles into the cache folder, and the
    compiled SQP answers like IPOPT (a robot no other test uses: its engine is built here;
    a target beyond the cone: no closed form, the solvers run)."""
    other = robot.with_(tip_mass=0.0525)
    sol = ik.solve_ik(other, [1.0, 1.0, 0.2], backend="fast")
    assert len(libraries(empty_cache)) == 1
    reference = ik.solve_ik(other, [1.0, 1.0, 0.2], backend="ipopt")
    assert sol.converged and not sol.reachable and "joint" in sol.limiting
    assert sol.error == pytest.approx(reference.error, abs=1e-7)


def test_missing_compiler_is_a_clear_error(robot, empty_cache, monkeypatch):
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
