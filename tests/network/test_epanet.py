"""EPANET files through wntr: the six networks wntr ships, units, ids, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from tests.network.conftest import EPANET, epanet_path
from vineplan.errors import NetworkFileError, NetworkValidationError
from vineplan.network.io import InvalidNetworkFileError, load_network, save_network


@pytest.fixture(scope="module")
def loaded():
    import wntr

    # ky10 and Net6 hold pipes shorter than their ends' elevation difference (data errors)
    return {name: (load_network(epanet_path(name), check_lengths=name not in ("ky10", "Net6")),
                   wntr.network.WaterNetworkModel(str(epanet_path(name))))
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
        x, y = node.coordinates
        np.testing.assert_allclose(net.nodes[nid].position,
                                   [x * net.xy_scale, y * net.xy_scale, node.elevation], rtol=1e-12)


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


def test_the_default_scale_matches_drawn_to_real_lengths(loaded):
    net, _ = loaded["Net1"]
    assert net.xy_scale == pytest.approx(load_network(epanet_path("Net1"), xy_scale="auto").xy_scale)
    assert net.xy_scale > 50        # Net1 is drawn in units of ~67 m
    assert load_network(epanet_path("Net1"), xy_scale=1.0).xy_scale == 1.0


def test_a_reservoir_sits_at_the_elevation_of_the_node_it_feeds(loaded):
    net, wn = loaded["Net1"]
    (pump,) = [p for p in net.pipes.values() if p.start == "9" or p.end == "9"]
    other = pump.end if pump.start == "9" else pump.start
    assert net.nodes["9"].position[2] == net.nodes[other].position[2]
    assert wn.get_node("9").base_head != net.nodes["9"].position[2]   # not its head


def test_a_pipe_shorter_than_its_drop_is_refused(net1_text, tmp_path):
    bad = tmp_path / "drop.inp"
    # pipe 12 joins 12 (700 ft) and 13 (695 ft): 1 ft of pipe cannot drop 5 ft
    old = " 12              \t12              \t13              \t5280 "
    assert old in net1_text
    bad.write_text(net1_text.replace(old, " 12              \t12              \t13              \t1 "))
    with pytest.raises(InvalidNetworkFileError, match="pipe '12': length 0.3048 m is shorter than"):
        load_network(bad)
    assert load_network(bad, check_lengths=False).pipes["12"].length == pytest.approx(0.3048)


@pytest.mark.parametrize(("content", "expected"), [
    (b"", "no network in it (expected an EPANET input file with [JUNCTIONS] and [PIPES]"),
    (b"[OPTIONS]\n Units GPM\n[END]\n", "no network in it"),
    (b"[JUNCTIONS]\n J1 10 0\n J2 10 0\n[PIPES]\n P1 J1 J2 100 12 100 0 Open\n[END]\n",
     "no [OPTIONS] section"),
    (b"[OPTIONS]\n Units GPM\n[JUNCTIONS]\n J1 10 0\n[PIPES]\n[FOO]\n x\n[END]\n",
     "line 6: unknown section '[FOO]' (expected one of the EPANET sections: TITLE"),
    (bytes(range(256)), "not a text file (expected an EPANET .inp text file)"),
])
def test_malformed_inp_files_get_one_clear_line(tmp_path, content, expected):
    bad = tmp_path / "bad.inp"
    bad.write_bytes(content)
    with pytest.raises(NetworkFileError) as err:
        load_network(bad)
    assert expected in str(err.value) and str(bad) in str(err.value)
    assert "\n" not in str(err.value)


def test_a_directory_is_not_a_network_file(tmp_path):
    folder = tmp_path / "net.inp"
    folder.mkdir()
    with pytest.raises(NetworkFileError, match="is a directory"):
        load_network(folder)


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
    bad.write_text("[OPTIONS]\n Units GPM\n[JUNCTIONS]\n J1 10 0\n[PIPES]\n this is not a pipe line\n")
    with pytest.raises(NetworkFileError, match="expected a valid EPANET input file|expected a number"):
        load_network(bad)
