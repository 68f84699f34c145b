"""Bend radii at nodes and vertices: as the file gives them, else a default by kind.

The junction fit (:mod:`vineplan.manoeuvre`, :mod:`vineplan.bend_fit`) needs, at every
change of heading, the centreline radius of the bend the pipes make there. The own
format may give it (``bend_radius`` on a node or a vertex, docs/networks.md); EPANET
files never do. Where none is given:

==========================================  ===========================  =====================
where                                        default                      source
==========================================  ===========================  =====================
node joining two pipes (an elbow)            1.5 x the narrower pipe's    ASME B16.9 long-radius
                                             inner diameter               elbow (centreline
                                                                          radius 1.5 x nominal
                                                                          size)
interior vertex of a pipe (a bend inside     1.5 x the pipe's inner       as an elbow: a drawn
it)                                          diameter                     bend is an elbow
node of three or more pipes (tee, cross,     0 (sharp)                    ASME B16.9 tees: the
junction)                                                                 branch meets the run at
                                                                          a sharp intersection
end node (one pipe)                          0                            no turn there
==========================================  ===========================  =====================

The inner diameter stands for the nominal size (they differ by the wall: the default is
slightly smaller, i.e. conservative, since a smaller radius never fits better).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: ASME B16.9 long-radius elbow: centreline radius = 1.5 x nominal pipe size
LONG_RADIUS_FACTOR = 1.5


def node_bend_radii(network: Any) -> np.ndarray:
    """(N,) m: the bend radius at every node of ``network`` (a
    :class:`~vineplan.network.PipeNetwork`): the file's, else the default by kind
    (module docstring). A vertex node of :func:`vineplan.bends.split_at_vertices` joins
    two segments and carries its vertex's radius, so it gets the vertex default."""
    a = network.arrays
    n = len(a.node_ids)
    degree = a.degree
    radius = np.zeros(n)
    two = np.flatnonzero(degree == 2)
    if len(two):
        first = a.adjacency[a.adjacency_offsets[two]]
        second = a.adjacency[a.adjacency_offsets[two] + 1]
        radius[two] = LONG_RADIUS_FACTOR * np.minimum(a.diameter[first], a.diameter[second])
    given = ~np.isnan(a.node_bend_radius)
    radius[given] = a.node_bend_radius[given]
    return radius


def vertex_bend_radii(network: Any) -> np.ndarray:
    """(V,) m: the bend radius at every interior vertex (rows of ``arrays.vertices``):
    the file's, else 1.5 x the pipe's inner diameter (module docstring)."""
    a = network.arrays
    owner = np.repeat(np.arange(len(a.pipe_ids)), np.diff(a.vertex_offsets))
    radius = LONG_RADIUS_FACTOR * a.diameter[owner]
    given = ~np.isnan(a.vertex_bend_radius)
    radius[given] = a.vertex_bend_radius[given]
    return radius


__all__ = ["LONG_RADIUS_FACTOR", "node_bend_radii", "vertex_bend_radii"]
