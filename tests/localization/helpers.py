"""Helpers shared by the localization tests."""

from __future__ import annotations

import numpy as np

from vineplan.network import Node, Pipe, PipeNetwork


def straight_network(length: float, direction) -> PipeNetwork:
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return PipeNetwork("straight", [Node("A", [0, 0, 0], "entry"), Node("B", d * length)],
                       [Pipe("P", "A", "B", (), 0.05)])


def truth_positions(stream) -> np.ndarray:
    return np.array([r["tip_position"] for r in stream.truth])


def positions(estimates) -> np.ndarray:
    return np.array([e.position for e in estimates])
