"""Helpers shared by the localization tests."""

from __future__ import annotations

import numpy as np

from vineplan.network import Node, Pipe, PipeNetwork

#: the simulator's seeds the burrow's mapping tests run on: all of 0..7, none left out
BURROW_SEEDS = tuple(range(8))


def straight_network(length: float, direction) -> PipeNetwork:
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return PipeNetwork("straight", [Node("A", [0, 0, 0], "entry"), Node("B", d * length)],
                       [Pipe("P", "A", "B", (), 0.05)])


def truth_positions(stream) -> np.ndarray:
    return np.array([r["tip_position"] for r in stream.truth])


def positions(estimates) -> np.ndarray:
    return np.array([e.position for e in estimates])


def initial_frame(points: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Points (n, 3) m in the initial pose frame: origin at the first, the horizontal of
    ``heading`` (3,) along +y, z up."""
    az = np.arctan2(heading[1], heading[0])
    c, s = np.cos(np.pi / 2 - az), np.sin(np.pi / 2 - az)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (points - points[0]) @ rz.T
