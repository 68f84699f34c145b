"""The planner's shortcuts give the same answers as the plain computations (no timing here:
the speed is benchmarks/bench_plan.py's business).

* the steering rules solved once per class of identical nodes and copied
  (``transition_table(by_class=True)``) equal every node solved on its own, bit for bit;
* the graph's goal edges inserted into the src-sorted transitions equal a stable sort;
* an OMPL state made at a site maps back to its own graph state without a k-d tree query,
  and a site two states share is left to the query.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.planner.planner_helpers import BUNDLED, load_epanet_network
from vineplan.bends import split_at_vertices
from vineplan.feasibility import pipe_table, transition_table
from vineplan.network import Node, Pipe, PipeNetwork
from vineplan.network.generators import grid_network_with_pipes
from vineplan.network.io import load_network
from vineplan.planner import OmplRouteProblem
from vineplan.route_search import COSTS, RouteSearch, build_graph


def assert_tables_equal(a, b) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            # bit patterns: -0.0 and 0.0, or two NaNs, must match as they are
            assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), f.name
        else:
            assert x == y, f.name


def repeated_geometry() -> PipeNetwork:
    """Junctions that repeat (a ladder of identical T's and crosses, some pipes rising,
    two diameters, one narrower than the device) and a few that differ only in the sign
    of a zero or in one diameter: classes that must be told apart."""
    nodes, pipes = [], []
    for i in range(6):
        nodes += [Node(f"L{i}", [0.3 * i, 0.0, 0.0]), Node(f"R{i}", [0.3 * i, 0.3, 0.1 * (i % 2)])]
    for i in range(5):
        d = 0.053 if i != 3 else 0.1
        pipes += [Pipe(f"a{i}", f"L{i}", f"L{i + 1}", (), d), Pipe(f"b{i}", f"R{i}", f"R{i + 1}", (), 0.053)]
    for i in range(6):
        pipes.append(Pipe(f"r{i}", f"L{i}", f"R{i}", (), 0.053 if i != 2 else 0.04))
    nodes += [Node("U", [0.0, -0.3, 0.3]), Node("D", [0.3, -0.3, -0.0])]
    pipes += [Pipe("u", "L0", "U", (), 0.053), Pipe("d", "L1", "D", (), 0.053)]
    # two T's, mirror images (a branch to +y, one to -y), their pipes in the same order:
    # the same turns, steered to opposite sides
    for k, side in enumerate((1.0, -1.0)):
        c = [5.0, 5.0 * k, 0.0]
        nodes += [Node(f"M{k}", c), Node(f"E{k}", [c[0] + 0.3, c[1], 0.0]),
                  Node(f"W{k}", [c[0] - 0.3, c[1], 0.0]), Node(f"B{k}", [c[0], c[1] + 0.3 * side, 0.0])]
        pipes += [Pipe(f"e{k}", f"M{k}", f"E{k}", (), 0.1), Pipe(f"w{k}", f"M{k}", f"W{k}", (), 0.1),
                  Pipe(f"t{k}", f"M{k}", f"B{k}", (), 0.1)]
    return PipeNetwork("ladder", nodes, pipes)


NETWORKS = {
    "grid": lambda: grid_network_with_pipes(2_000, diameter=0.1),
    "grid53": lambda: grid_network_with_pipes(500, diameter=0.053),
    "ladder": repeated_geometry,
    "ky4": lambda: load_epanet_network("ky4"),
    "ky10": lambda: load_epanet_network("ky10"),
    **{name: (lambda name=name: load_network(name)) for name in BUNDLED},
}


@pytest.mark.parametrize("name", sorted(NETWORKS))
@pytest.mark.parametrize("which", ["robot", "long_reach", "soft_joint"])
def test_rules_solved_per_node_class_equal_every_node_solved_alone(name, which, request):
    robot = request.getfixturevalue(which)
    net = split_at_vertices(NETWORKS[name]()).network
    pipes = pipe_table(net, robot)
    shared = transition_table(net, robot, pipes)
    alone = transition_table(net, robot, pipes, by_class=False)
    assert len(shared) > 0
    assert_tables_equal(shared, alone)
    assert np.all(np.diff(shared.src) >= 0)  # the table's order: sorted by src


def test_node_classes_keep_corners_and_crossings_apart(long_reach):
    # the sharing must not flatten the answers: the same 90 deg turn is passive at a
    # grid's corner (an elbow: the wall guides the tip) and a steer at a crossing
    net = grid_network_with_pipes(2_000, diameter=0.1)
    table = transition_table(net, long_reach)
    square = np.abs(table.turn - np.pi / 2) < 1e-9
    degree = net.arrays.degree[table.node]
    assert np.all(table.kind[square & (degree == 2)] == 0)
    assert np.all(table.kind[square & (degree == 4)] != 0)
    assert np.all(table.kind[(table.turn < 1e-9) & (degree == 4)] == 0)   # straight on


@pytest.mark.parametrize("name", ["ladder", "maze2d", "ky4"])
def test_graph_rows_are_the_stable_sort_by_source(name, robot, long_reach):
    net = split_at_vertices(NETWORKS[name]()).network
    rob = long_reach if name == "ky4" else robot
    n = len(net.nodes)
    for start, goal in ((0, n - 1), (n // 2, 1)):
        g = build_graph(net, rob, start, goal, COSTS["default"])
        table = g.table
        ok = np.flatnonzero(table.blocked == 0)
        assert np.all(np.diff(g.src) >= 0)
        assert np.array_equal(g.offsets, np.searchsorted(g.src, np.arange(g.n_states + 1)))
        # the transition rows keep the table's order; virtual edges come after them
        real = g.transition >= 0
        rows = g.transition[real]
        assert set(rows.tolist()) <= set(ok.tolist())
        assert np.all(np.diff(rows) > 0)
        goal_edges = g.dst == g.goal_state
        for e in np.flatnonzero(goal_edges):
            same = np.flatnonzero(g.src == g.src[e])
            assert e == same[-1]  # after the transitions out of its source state
        assert np.all(g.src[g.src == g.start_state] == g.start_state)
        assert np.all(np.flatnonzero(g.src == g.start_state) >= np.flatnonzero(g.src < g.start_state).max())


def no_tree(*args, **kwargs):
    raise AssertionError("a k-d tree was built")


def test_states_made_at_sites_map_back_without_a_tree(robot, monkeypatch):
    net = load_network("maze2d")
    graph = build_graph(net, robot, net.nodes.index("IN"), net.nodes.index("GOAL"), COSTS["default"])
    problem = OmplRouteProblem(graph, RouteSearch(graph, robot, None), net)
    with monkeypatch.context() as patch:
        patch.setattr("scipy.spatial.cKDTree", no_tree)
        for k in range(graph.n_states):
            assert problem.cell(problem.state(k)) == k
    # a point between sites still goes to the nearest one (the k-d tree)
    st = problem.space.allocState()
    site = problem.sites[3] + 1e-6
    for i in range(3):
        st[i] = float(site[i])
    assert problem.cell(st) == 3


def test_a_site_two_states_share_is_left_to_the_query(robot, monkeypatch):
    import scipy.spatial

    net = load_network("maze2d")
    graph = build_graph(net, robot, net.nodes.index("IN"), net.nodes.index("GOAL"), COSTS["default"])
    problem = OmplRouteProblem(graph, RouteSearch(graph, robot, None), net)
    problem.sites[5] = problem.sites[4]          # two states at one point (twin pipes)
    problem.state(5)
    st = problem.state(4)
    asked = []
    tree = scipy.spatial.cKDTree

    def spy(*args, **kwargs):
        asked.append(True)
        return tree(*args, **kwargs)

    monkeypatch.setattr("scipy.spatial.cKDTree", spy)
    assert problem.cell(st) in (4, 5)
    assert asked  # the ambiguous point went to the nearest-site query
