"""PipeNetwork: construction, validation, lookups, headings, equality."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import examples
from vineplan.errors import InvalidInputError, NetworkValidationError, UnknownIdError
from vineplan.network import Node, Pipe, PipeNetwork, polyline_lengths, polyline_points


def three_nodes() -> list[Node]:
    return [Node("a", [0, 0, 0]), Node("b", [1, 0, 0]), Node("c", [1, 1, 0], kind="entry")]


def small() -> PipeNetwork:
    return PipeNetwork("small", three_nodes(), [
        Pipe("p", "a", "b", (), 0.05),
        Pipe("q", "b", "c", [[1.5, 0.5, 0.0]], 0.04, length=2.0, friction=0.3),
    ])


def test_lookups_and_topology():
    net = small()
    assert set(net.nodes) == {"a", "b", "c"} and list(net.pipes) == ["p", "q"]
    assert net.degree("b") == 2 and net.degree("a") == 1
    assert net.pipes_at("b") == ("p", "q")
    assert net.other_end("q", "b") == "c" and net.other_end("q", "c") == "b"
    assert net.nodes["c"].kind == "entry"
    q = net.pipes["q"]
    assert (q.start, q.end, q.diameter, q.length, q.friction) == ("b", "c", 0.04, 2.0, 0.3)
    assert net.pipes["p"].friction is None


def test_lengths_real_and_drawn():
    net = small()
    assert net.pipes["p"].length == pytest.approx(1.0)  # drawn length when none is given
    assert net.drawn_length("q") == pytest.approx(2 * math.sqrt(0.5))
    assert net.total_length == pytest.approx(3.0)  # real lengths count
    np.testing.assert_allclose(net.centreline("q"), [[1, 0, 0], [1.5, 0.5, 0], [1, 1, 0]])


def test_headings_leaving_and_entering():
    net = small()
    np.testing.assert_allclose(net.heading_leaving("p", "a"), [1, 0, 0])
    np.testing.assert_allclose(net.heading_leaving("p", "b"), [-1, 0, 0])
    np.testing.assert_allclose(net.heading_entering("q", "c"), [-math.sqrt(0.5), math.sqrt(0.5), 0])
    np.testing.assert_allclose(net.heading_leaving("q", "b"), [math.sqrt(0.5), math.sqrt(0.5), 0])


def test_heading_skips_repeated_vertices():
    net = PipeNetwork("r", three_nodes()[:2], [Pipe("p", "a", "b", [[0, 0, 0], [0.5, 0.5, 0]], 0.05)])
    np.testing.assert_allclose(net.heading_leaving("p", "a"), [math.sqrt(0.5), math.sqrt(0.5), 0])


def test_heading_at_a_node_that_is_not_an_end():
    with pytest.raises(InvalidInputError, match="an end of pipe 'p'"):
        small().heading_leaving("p", "c")


@pytest.mark.parametrize("lookup", [
    lambda n: n.nodes["bb"], lambda n: n.degree("bb"), lambda n: n.pipes_at("bb"),
])
def test_unknown_node_suggests_near_ids(lookup):
    with pytest.raises(UnknownIdError) as err:
        lookup(small())
    assert err.value.kind == "node" and err.value.suggestions == ("b",)
    assert "did you mean: b" in str(err.value)


def test_unknown_pipe_is_a_key_error():
    net = small()
    with pytest.raises(KeyError, match="unknown pipe 'pp'"):
        net.centreline("pp")
    assert net.pipes.get("pp") is None and "pp" not in net.pipes


def test_mappings_are_read_only():
    net = small()
    with pytest.raises(TypeError):
        net.nodes["a"] = Node("a", [0, 0, 0])  # type: ignore[index]
    with pytest.raises(ValueError):
        net.nodes["a"].position[0] = 5.0


@pytest.mark.parametrize("nodes, pipes, element, problem", [
    (None, [Pipe("p", "a", "zz", (), 0.05)], "p", "end node 'zz' does not exist"),
    (None, [Pipe("p", "a", "a", (), 0.05)], "p", "self-loops are not allowed"),
    (None, [Pipe("p", "a", "b", (), 0.0)], "p", "diameter 0 m is not positive"),
    (None, [Pipe("p", "a", "b", (), -0.1)], "p", "diameter -0.1 m is not positive"),
    (None, [Pipe("p", "a", "b", (), 0.1), Pipe("p", "b", "c", (), 0.1)], "p", "duplicate pipe id"),
    ([Node("a", [0, 0, 0]), Node("a", [1, 0, 0])], [], "a", "duplicate node id"),
    ([Node("a", [0, 0, 0]), Node("b", [0, 0, 0])], [Pipe("p", "a", "b", (), 0.1)], "p", "zero length"),
    (None, [Pipe("p", "a", "b", (), 0.1, length=0.0)], "p", "length 0 m is not positive"),
    (None, [Pipe("p", "a", "b", (), 0.1, friction=-1.0)], "p", "friction -1 is invalid"),
    (None, [Pipe("p", "a", "b", (), 0.1, kind="hose")], "p", "pipe kind 'hose' is unknown"),
    ([Node("a", [0, 0, math.nan])], [], "a", "is not finite"),
    (None, [Pipe("p", "a", "b", [[0, math.inf, 0]], 0.1)], "p", "vertex is not finite"),
])
def test_validation_errors_name_the_element(nodes, pipes, element, problem):
    with pytest.raises(NetworkValidationError) as err:
        PipeNetwork("bad", three_nodes() if nodes is None else nodes, pipes)
    assert err.value.element == element and problem in err.value.problem


def test_bad_node_position_shape():
    with pytest.raises(InvalidInputError, match="position"):
        Node("a", [0, 0])


def test_equality_compares_content_in_any_order():
    net = small()
    shuffled = PipeNetwork("small", three_nodes()[::-1], [
        Pipe("q", "b", "c", [[1.5, 0.5, 0.0]], 0.04, length=2.0, friction=0.3),
        Pipe("p", "a", "b", (), 0.05)])
    assert net == shuffled
    moved = PipeNetwork("small", three_nodes(), [
        Pipe("p", "a", "b", (), 0.05), Pipe("q", "b", "c", [[1.5, 0.6, 0.0]], 0.04, length=2.0,
                                            friction=0.3)])
    assert net != moved
    assert net != PipeNetwork("other", three_nodes(), [Pipe("p", "a", "b", (), 0.05),
                              Pipe("q", "b", "c", [[1.5, 0.5, 0.0]], 0.04, 2.0, 0.3)])
    assert net.pipes["q"] == Pipe("q", "b", "c", [[1.5, 0.5, 0.0]], 0.04, 2.0, 0.3)


def test_summary_counts_and_extent():
    s = small().summary()
    assert (s["nodes"], s["pipes"], s["end_points"], s["junctions"]) == (3, 2, 2, 0)
    assert (s["diameter_min_m"], s["diameter_max_m"]) == (0.04, 0.05)
    assert s["bounds_m"] == [[0.0, 0.0, 0.0], [1.5, 1.0, 0.0]]
    assert s["total_length_m"] == pytest.approx(3.0)


def test_from_arrays_matches_objects():
    net = PipeNetwork.from_arrays("small", ["a", "b", "c"], [[0, 0, 0], [1, 0, 0], [1, 1, 0]],
                                  ["p", "q"], ["a", "b"], ["b", "c"], [0.05, 0.04],
                                  length=[None, 2.0], friction=[None, 0.3],
                                  vertices=[None, [[1.5, 0.5, 0.0]]],
                                  node_kinds=["junction", "junction", "entry"])
    assert net == small()


def test_from_arrays_rejects_a_short_column():
    with pytest.raises(InvalidInputError, match="diameter"):
        PipeNetwork.from_arrays("x", ["a", "b"], [[0, 0, 0], [1, 0, 0]], ["p"], ["a"], ["b"], [0.1, 0.2])


# --- properties -----------------------------------------------------------------------
coord = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord, coord)


@st.composite
def polyline_networks(draw):
    """A chain of nodes with random polyline pipes between them."""
    k = draw(st.integers(2, 6))
    positions = draw(st.lists(point, min_size=k, max_size=k, unique=True))
    nodes = [Node(f"n{i}", p) for i, p in enumerate(positions)]
    pipes = []
    for i in range(k - 1):
        verts = draw(st.lists(point, max_size=4))
        line = np.array([positions[i], *verts, positions[i + 1]])
        if np.linalg.norm(np.diff(line, axis=0), axis=1).sum() < 1e-3:
            verts = []
            line = np.array([positions[i], positions[i + 1]])
            if np.linalg.norm(line[1] - line[0]) < 1e-3:
                continue
        pipes.append(Pipe(f"p{i}", f"n{i}", f"n{i + 1}", verts, draw(st.floats(0.01, 1.0))))
    return PipeNetwork("chain", nodes, pipes)


@settings(max_examples=examples(60), deadline=None)
@given(polyline_networks())
def test_centreline_geometry_properties(net):
    for pid, pipe in net.pipes.items():
        line = net.centreline(pid)
        np.testing.assert_array_equal(line[0], net.nodes[pipe.start].position)
        np.testing.assert_array_equal(line[-1], net.nodes[pipe.end].position)
        assert pipe.length == pytest.approx(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
        for node in (pipe.start, pipe.end):
            h = net.heading_leaving(pid, node)
            assert np.linalg.norm(h) == pytest.approx(1.0)
            np.testing.assert_allclose(net.heading_entering(pid, node), -h)
            assert net.other_end(pid, net.other_end(pid, node)) == node
    lo, hi = net.bounds
    for pid in net.pipes:
        line = net.centreline(pid)
        assert (line >= lo - 1e-12).all() and (line <= hi + 1e-12).all()


@settings(max_examples=examples(40), deadline=None)
@given(polyline_networks())
def test_flattened_polylines_match_per_pipe(net):
    a = net.arrays
    points, off = polyline_points(a.positions, a.start, a.end, a.vertex_offsets, a.vertices)
    lengths = polyline_lengths(points, off)
    for i, pid in enumerate(net.pipes):
        np.testing.assert_array_equal(points[off[i]:off[i + 1]], net.centreline(pid))
        assert lengths[i] == pytest.approx(net.drawn_length(pid))


def test_arrays_view_matches_the_mappings():
    net = small()
    a = net.arrays
    assert a.node_ids == ("a", "b", "c") and a.pipe_ids == ("p", "q")
    assert net.node_index("c") == 2 and net.pipe_index("q") == 1
    assert a.start.tolist() == [0, 1] and a.end.tolist() == [1, 2]
    assert a.degree.tolist() == [1, 2, 1]
    assert a.adjacency[a.adjacency_offsets[1]:a.adjacency_offsets[2]].tolist() == [0, 1]
    assert a.length.tolist() == pytest.approx([1.0, 2.0]) and np.isnan(a.friction[0])
    points, off = a.centrelines()
    np.testing.assert_array_equal(points[off[1]:off[2]], net.centreline("q"))
    with pytest.raises(ValueError):
        a.diameter[0] = 1.0  # read-only
    with pytest.raises(UnknownIdError):
        net.pipe_index("z")


def test_one_store_of_arrays(bundled):
    """The network keeps one NetworkArrays and hands out that very object, never a rebuild."""
    net = bundled["lab3d"]
    assert net.arrays is net.arrays
    assert {k for k, v in vars(net).items() if isinstance(v, np.ndarray)} == set()
    assert [type(v).__name__ for k, v in vars(net).items() if k.startswith("_")] == ["NetworkArrays"]
    with pytest.raises(ValueError):
        net.arrays.diameter[0] = 1.0  # read-only: one store nobody can change under the model
