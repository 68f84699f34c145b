"""Generated pipe networks (for tests and benchmarks).

>>> net = grid_network(3, 4)
>>> len(net.nodes), len(net.pipes)
(12, 17)
>>> grid_network_size(100_000)
(224, 225)
"""

from __future__ import annotations

import math

import numpy as np

from vineplan.errors import InvalidInputError
from vineplan.network.model import PipeNetwork


def grid_network(rows: int, cols: int, spacing: float = 0.15, diameter: float = 0.053,
                 *, name: str | None = None) -> PipeNetwork:
    """A planar ``rows`` x ``cols`` grid of nodes in the x-y plane (z = 0).

    Nodes ``n{r}_{c}`` at (c * spacing, r * spacing, 0) m, node ``n0_0`` is the entry;
    pipes ``h{r}_{c}`` (to the right) and ``v{r}_{c}`` (upward), each ``spacing`` m long
    with inner ``diameter`` m: ``rows * (cols - 1) + cols * (rows - 1)`` pipes.
    """
    for label, v in (("rows", rows), ("cols", cols)):
        if not isinstance(v, int | np.integer) or v < 1:
            raise InvalidInputError(label, v, "an integer >= 1")
    if not rows * cols >= 2:
        raise InvalidInputError("rows * cols", rows * cols, "at least 2 nodes")
    for label, v in (("spacing", spacing), ("diameter", diameter)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InvalidInputError(label, v, "a positive number (m)")
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    r, c = r.ravel(), c.ravel()
    node_ids = [f"n{i}_{j}" for i, j in zip(r.tolist(), c.tolist())]
    positions = np.column_stack((c * spacing, r * spacing, np.zeros(len(r))))
    index = (r * cols + c).reshape(rows, cols)
    h_start, h_end = index[:, :-1].ravel(), index[:, 1:].ravel()
    v_start, v_end = index[:-1, :].ravel(), index[1:, :].ravel()
    pipe_ids = ([f"h{node_ids[k][1:]}" for k in h_start.tolist()]
                + [f"v{node_ids[k][1:]}" for k in v_start.tolist()])
    start = np.concatenate((h_start, v_start))
    end = np.concatenate((h_end, v_end))
    kinds = ["junction"] * len(node_ids)
    kinds[0] = "entry"
    return PipeNetwork.from_arrays(
        name or f"grid{rows}x{cols}", node_ids, positions, pipe_ids,
        [node_ids[k] for k in start.tolist()], [node_ids[k] for k in end.tolist()],
        np.full(len(pipe_ids), float(diameter)), length=np.full(len(pipe_ids), float(spacing)),
        node_kinds=kinds, description=f"generated {rows} x {cols} grid, spacing {spacing} m")


def grid_network_size(pipes: int) -> tuple[int, int]:
    """(rows, cols) of the smallest square-ish grid with at least ``pipes`` pipes."""
    if not isinstance(pipes, int | np.integer) or pipes < 1:
        raise InvalidInputError("pipes", pipes, "an integer >= 1")
    n = 1  # candidates in size order: n x n (2n(n-1) pipes), n x (n+1) (2n^2 - 1 pipes)
    while True:
        if 2 * n * (n - 1) >= pipes:
            return n, n
        if 2 * n * n - 1 >= pipes:
            return n, n + 1
        n += 1


def grid_network_with_pipes(pipes: int, spacing: float = 0.15, diameter: float = 0.053) -> PipeNetwork:
    """A grid (see :func:`grid_network`) with at least ``pipes`` pipes, as few extra as a grid allows."""
    rows, cols = grid_network_size(pipes)
    return grid_network(rows, cols, spacing, diameter)


__all__ = ["grid_network", "grid_network_size", "grid_network_with_pipes"]
