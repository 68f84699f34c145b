"""Bend radii in the network format: read, written, validated, and the defaults by kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vineplan.bends import split_at_vertices
from vineplan.errors import NetworkFileError, NetworkValidationError
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.network.bend_radius import LONG_RADIUS_FACTOR, node_bend_radii, vertex_bend_radii
from vineplan.network.io import load_network, network_from_dict, save_network

TEXT = """\
name: bends
length_unit: mm
nodes:
  - {id: a, position: [0, 0, 0], kind: entry}
  - {id: b, position: [300, 0, 0], bend_radius: 80}
  - {id: c, position: [300, 300, 0]}
  - {id: t, position: [600, 300, 0]}
  - {id: u, position: [900, 300, 0]}
  - {id: v, position: [600, 600, 0]}
pipes:
  - {id: p, start: a, end: b, diameter: 53}
  - id: q
    start: b
    end: c
    diameter: 50
    vertices: [{position: [350, 100, 0], bend_radius: 120}, [320, 200, 0]]
  - {id: r, start: c, end: t, diameter: 60}
  - {id: s, start: t, end: u, diameter: 60}
  - {id: w, start: t, end: v, diameter: 60}
"""


@pytest.fixture()
def net(tmp_path):
    path = tmp_path / "bends.yaml"
    path.write_text(TEXT)
    return load_network(path)


def test_given_radii_are_read_in_the_file_unit(net):
    a = net.arrays
    assert a.node_bend_radius[net.node_index("b")] == pytest.approx(0.08)
    assert math.isnan(a.node_bend_radius[net.node_index("c")])
    assert net.nodes["b"].bend_radius == pytest.approx(0.08) and net.nodes["c"].bend_radius is None
    q = net.pipes["q"]
    assert q.bend_radii[0] == pytest.approx(0.12) and math.isnan(q.bend_radii[1])


def test_defaults_by_kind(net):
    r = dict(zip(net.arrays.node_ids, node_bend_radii(net)))
    assert r["b"] == pytest.approx(0.08)                              # the file's
    assert r["c"] == pytest.approx(LONG_RADIUS_FACTOR * 0.050)        # elbow: 1.5 x narrower pipe
    assert r["t"] == 0.0 and r["a"] == 0.0 and r["u"] == 0.0          # tee: sharp; ends
    assert vertex_bend_radii(net) == pytest.approx([0.12, LONG_RADIUS_FACTOR * 0.050])


def test_vertex_nodes_of_the_split_carry_the_vertex_radius(net):
    split = split_at_vertices(net)
    r = dict(zip(split.network.arrays.node_ids, node_bend_radii(split.network)))
    assert r["q@1"] == pytest.approx(0.12)                            # given on the vertex
    assert r["q@2"] == pytest.approx(LONG_RADIUS_FACTOR * 0.050)      # the vertex default
    assert r["b"] == pytest.approx(0.08)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_round_trip_keeps_the_radii(net, tmp_path, suffix):
    back = load_network(save_network(net, tmp_path / f"out{suffix}"))
    assert back == net
    assert np.array_equal(back.arrays.vertex_bend_radius, net.arrays.vertex_bend_radius, equal_nan=True)
    data = net.to_dict()
    first, second = data["pipes"][1]["vertices"]
    assert set(first) == {"position", "bend_radius"} and first["bend_radius"] == pytest.approx(0.12)
    assert first["position"] == pytest.approx([0.35, 0.1, 0.0])
    assert second == pytest.approx([0.32, 0.2, 0.0])                 # no radius: a plain point


def test_a_different_radius_is_a_different_network(net):
    data = net.to_dict()
    data["nodes"][1]["bend_radius"] = 0.09
    assert network_from_dict(data) != net


@pytest.mark.parametrize("old, new, message", [
    ("bend_radius: 80}", "bend_radius: -5}", "expected a number >= 0"),
    ("bend_radius: 80}", "bend_radius: big}", "is not of type number"),
    ("bend_radius: 120}", "radius: 120}", "'radius' was unexpected"),
])
def test_bad_radius_in_a_file_is_refused_with_its_place(tmp_path, old, new, message):
    path = tmp_path / "bad.yaml"
    path.write_text(TEXT.replace(old, new, 1))
    with pytest.raises(NetworkFileError) as err:
        load_network(path)
    assert str(err.value).startswith(str(path)) and message in str(err.value)


@pytest.mark.parametrize("radius", [-0.01, math.inf])
def test_bad_radius_in_the_model_names_the_element(radius):
    with pytest.raises(NetworkValidationError, match="bend radius .* is invalid"):
        PipeNetwork("x", [Node("a", [0, 0, 0]), Node("b", [1, 0, 0], bend_radius=radius)],
                    [Pipe("p", "a", "b", (), 0.05)])
    with pytest.raises(NetworkValidationError, match="'p'.*bend radius|bend radius"):
        PipeNetwork("x", [Node("a", [0, 0, 0]), Node("b", [1, 0, 0])],
                    [Pipe("p", "a", "b", [[0.5, 0.2, 0]], 0.05, bend_radii=[radius])])


def test_epanet_networks_get_the_defaults():
    from tests.planner.planner_helpers import load_epanet_network

    net = load_epanet_network("Net1")
    a = net.arrays
    assert np.isnan(a.node_bend_radius).all()                        # EPANET gives none
    r = node_bend_radii(net)
    deg = a.degree
    assert (r[deg >= 3] == 0).all() and (deg >= 3).any()
    two = np.flatnonzero(deg == 2)
    for k in two:
        pipes = a.adjacency[a.adjacency_offsets[k]:a.adjacency_offsets[k + 1]]
        assert r[k] == pytest.approx(LONG_RADIUS_FACTOR * a.diameter[pipes].min())


@pytest.mark.parametrize("radius, valid", [(0.08, True), (0, True), (-1, False), ("x", False),
                                           (True, False)])
def test_fast_schema_check_agrees_with_jsonschema_on_radii(net, radius, valid):
    import jsonschema

    from vineplan.network.io import fits_schema_fast, network_schema

    data = net.to_dict()
    data["nodes"][2]["bend_radius"] = radius
    errors = list(jsonschema.Draft202012Validator(network_schema()).iter_errors(data))
    assert (not errors) is valid
    # a vertex object is left to jsonschema; with plain points the fast check decides
    assert not fits_schema_fast(data)
    for p in data["pipes"]:
        p["vertices"] = [v["position"] if isinstance(v, dict) else v for v in p.get("vertices", [])]
    assert fits_schema_fast(data) is valid
