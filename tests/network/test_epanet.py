"""EPANET files through wntr: the six networks wntr ships, units, ids, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from tests.network.conftest import EPANET, epanet_path
from vineplan.errors import NetworkFileError, NetworkValidationError
from vineplan.network.io import load_network, save_network


@pytest.fixture(scope="module")
def loaded():
    import wntr

    return {name: (load_network(epanet_path(name)), wntr.network.WaterNetworkModel(str(epanet_path(name))))
            for name in EPANET}


@pytest.mark.parametrize("name", EPANET)
def test_counts_match_wntr(loaded, name):
    net, wn = loaded[name]
    assert len(net.nodes) == wn.num_nodes
    assert len(net.pipes) == wn.num_links  # pumps and valves are kept, as pipes of their kind
    kinds = net.summary()["pipe_kinds"]
    assert kinds.get("pipe", 0) == wn.num_pipes
    assert kinds.get("pump", 0) == wn.num_pumps and kinds.get("valve", 0) == wn.num_valves
    assert sum(1 for n in net.nodes.values() if n.kind == "tank") == wn.num_tanks
    assert sum(1 for n in net.nodes.values() if n.kind == "reservoir") == wn.num_reservoirs


@pytest.mark.parametrize("name", EPANET)
def test_ids_lengths_and_diameters_as_wntr_reads_them(loaded, name):
    net, wn = loaded[name]
    assert list(net.nodes) == list(wn.node_name_list)  # ids exactly as written
    assert list(net.pipes) == list(wn.link_name_list)
    for pid in wn.pipe_name_list:
        link, pipe = wn.get_link(pid), net.pipes[pid]
        assert pipe.length == link.length  # the Length column (SI), not the drawing
        assert pipe.diameter == link.diameter
        assert (pipe.start, pipe.end) == (link.start_node_name, link.end_node_name)
    for nid in wn.junction_name_list:
        node = wn.get_node(nid)
        np.testing.assert_array_equal(net.nodes[nid].position, [*node.coordinates, node.elevation])


def test_net1_units_are_si(loaded):
    net, _ = loaded["Net1"]
    assert net.pipes["10"].length == pytest.approx(10530 * 0.3048)  # ft -> m
    assert net.pipes["10"].diameter == pytest.approx(18 * 0.0254)  # in -> m
    assert net.nodes["10"].position[2] == pytest.approx(710 * 0.3048)  # elevation as z
    assert net.nodes["9"].kind == "reservoir" and net.pipes["9"].kind == "pump"
    # the pump takes the largest diameter of the pipes at its ends
    assert net.pipes["9"].diameter == pytest.approx(18 * 0.0254)


def test_vertices_get_interpolated_elevations(loaded):
    net, wn = loaded["ky4"]
    pid = next(p for p in wn.pipe_name_list if wn.get_link(p).vertices)
    line = net.centreline(pid)
    z0, z1 = line[0, 2], line[-1, 2]
    assert len(line) == len(wn.get_link(pid).vertices) + 2
    assert (line[:, 2] >= min(z0, z1) - 1e-9).all() and (line[:, 2] <= max(z0, z1) + 1e-9).all()


def test_fittings_drawn_as_points_have_no_heading(loaded):
    net, _ = loaded["ky10"]
    pump = net.pipes["~@Pump-1"]
    assert pump.kind == "pump" and pump.length == pytest.approx(pump.diameter)
    with pytest.raises(NetworkValidationError, match="no drawn extent"):
        net.heading_leaving("~@Pump-1", pump.start)


def test_auto_xy_scale_fits_the_drawing_to_real_lengths():
    net = load_network(epanet_path("Net3"), xy_scale="auto")
    pipes = [p for p, pipe in net.pipes.items() if pipe.kind == "pipe"]
    plan = []
    for p in pipes:
        line = net.centreline(p)[:, :2]
        plan.append(np.linalg.norm(np.diff(line, axis=0), axis=1).sum() / net.pipes[p].length)
    assert np.median(plan) == pytest.approx(1.0)


def test_bad_xy_scale():
    with pytest.raises(NetworkFileError, match="xy_scale"):
        load_network(epanet_path("Net1"), xy_scale=-2.0)


def test_round_trip_through_save(loaded, tmp_path):
    net, _ = loaded["ky10"]
    for suffix in (".yaml", ".json"):
        again = load_network(save_network(net, tmp_path / f"ky10{suffix}"))
        assert again == net


def test_pipe_to_an_undefined_node(net1_text, tmp_path):
    bad = tmp_path / "undefined.inp"
    bad.write_text(net1_text.replace(" 122             \t22              \t32 ",
                                     " 122             \t22              \t99 "))
    with pytest.raises(NetworkFileError) as err:
        load_network(bad)
    line = bad.read_text().splitlines()[int(err.value.where.split()[1]) - 1]
    assert line.split()[0] == "122"  # the line named is the offending pipe
    assert err.value.path == bad and "undefined node '99'" in str(err.value)


@pytest.mark.parametrize("old, new, token", [
    (" 11              \t11              \t12              \t5280 ",
     " 11              \t11              \t12              \tabc ", "abc"),   # pipe length
    (" 13              \t695 ", " 13              \txyz ", "xyz"),             # junction elevation
])
def test_non_numeric_field(net1_text, tmp_path, old, new, token):
    assert old in net1_text
    bad = tmp_path / "nonnumeric.inp"
    bad.write_text(net1_text.replace(old, new))
    with pytest.raises(NetworkFileError, match=f"expected a number, got '{token}'") as err:
        load_network(bad)
    line = bad.read_text().splitlines()[int(err.value.where.split()[1]) - 1]
    assert token in line.split()


def test_not_an_epanet_file(tmp_path):
    bad = tmp_path / "junk.inp"
    bad.write_text("[PIPES]\n this is not a pipe line\n")
    with pytest.raises(NetworkFileError, match="expected a valid EPANET input file|expected a number"):
        load_network(bad)
