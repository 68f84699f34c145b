"""solve_ik is thread-safe: threads solving at once get the answers of a serial run."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import vineplan
from vineplan.ik import solve_ik
from vineplan.kinematics import tip_direction

ROBOT = vineplan.load_robot()


def sweep(phase: float, n: int = 25) -> np.ndarray:
    """(n, 3) targets along a smooth path, partly outside the workspace."""
    s = np.linspace(0.0, 2.0 * np.pi, n) + phase
    return tip_direction(0.8 * np.sin(2 * s), 1.0 * np.cos(3 * s)).T


def solve_sweep(targets: np.ndarray, backend: str) -> list[tuple]:
    """Warm-started solves along ``targets``, as the supervisor runs them."""
    out, sol = [], None
    for d in targets:
        sol = solve_ik(ROBOT, d, backend=backend, warm_start=sol)
        out.append((sol.theta, sol.beta, *sol.tendon_tensions, sol.reachable, sol.status))
    return out


@pytest.mark.parametrize("backend", ["ipopt", "fast", "mixed"])
def test_concurrent_warm_started_sweeps_equal_serial_ones(backend):
    n_threads = 4
    backends = ["ipopt", "fast"] * 2 if backend == "mixed" else [backend] * n_threads
    work = [sweep(0.4 * i) for i in range(n_threads)]
    serial = [solve_sweep(w, b) for w, b in zip(work, backends, strict=True)]
    results: list = [None] * n_threads
    errors: list = []
    start = threading.Barrier(n_threads)

    def worker(i: int) -> None:
        try:
            start.wait(timeout=60)
            results[i] = solve_sweep(work[i], backends[i])
        except Exception as exc:  # noqa: BLE001 -- any failure in a thread is reported below
            errors.append((i, exc))

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert not any(t.is_alive() for t in threads), "a solving thread did not finish"
    assert not errors, errors
    for i in range(n_threads):
        assert results[i] == serial[i], f"thread {i} ({backends[i]}) differs from the serial run"
