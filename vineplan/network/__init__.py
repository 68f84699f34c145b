"""Pipe networks: one neutral model and everything that reads, writes, meshes or draws it.

- ``arrays``: the one store of flat, read-only arrays behind a network (``NetworkArrays``),
  built and validated vectorised, and the pure polyline functions on it;
- ``model``: the immutable :class:`PipeNetwork` (nodes, pipes as views of the store);
- ``io``: loaders (own YAML/JSON with a JSON Schema, EPANET ``.inp`` through wntr),
  ``save_network``, the bundled networks;
- ``mesh``: wall meshes (trimesh); ``plot``: 3D pictures; ``generators``: grids.

The group does not depend on the robot model.
"""

from __future__ import annotations

from vineplan.network.io import (
    bundled_network_path,
    bundled_networks,
    load_network,
    save_network,
)
from vineplan.network.model import (
    NODE_KINDS,
    PIPE_KINDS,
    NetworkArrays,
    Node,
    Pipe,
    PipeNetwork,
    first_direction,
    near_ids,
    polyline_lengths,
    polyline_points,
)

__all__ = [
    "NODE_KINDS",
    "PIPE_KINDS",
    "NetworkArrays",
    "Node",
    "Pipe",
    "PipeNetwork",
    "bundled_network_path",
    "bundled_networks",
    "first_direction",
    "load_network",
    "near_ids",
    "polyline_lengths",
    "polyline_points",
    "save_network",
]
