"""Generated grid networks."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vineplan.errors import InvalidInputError
from vineplan.network.generators import grid_network, grid_network_size, grid_network_with_pipes


def grid_pipes(rows: int, cols: int) -> int:
    return rows * (cols - 1) + cols * (rows - 1)


def test_grid_layout():
    net = grid_network(3, 4, spacing=0.2, diameter=0.05)
    assert (len(net.nodes), len(net.pipes)) == (12, grid_pipes(3, 4))
    assert net.degree("n1_1") == 4 and net.degree("n0_0") == 2 and net.degree("n0_1") == 3
    assert net.nodes["n0_0"].kind == "entry"
    assert net.nodes["n2_3"].position.tolist() == pytest.approx([0.6, 0.4, 0.0])
    assert net.other_end("h1_2", "n1_2") == "n1_3" and net.other_end("v1_2", "n1_2") == "n2_2"
    assert net.total_length == pytest.approx(0.2 * len(net.pipes))
    assert net.summary()["diameter_min_m"] == 0.05


@given(st.integers(1, 20_000))
def test_grid_size_is_the_smallest_square_ish_grid(pipes):
    rows, cols = grid_network_size(pipes)
    assert cols - rows in (0, 1)
    assert grid_pipes(rows, cols) >= pipes
    smaller = (rows - 1, rows) if cols == rows else (rows, rows)
    assert grid_pipes(*smaller) < pipes


def test_grid_with_pipes():
    assert len(grid_network_with_pipes(1000).pipes) == 1012


@pytest.mark.parametrize("kwargs, name", [
    ({"rows": 0, "cols": 3}, "rows"), ({"rows": 2, "cols": 2.5}, "cols"),
    ({"rows": 1, "cols": 1}, "rows * cols"), ({"rows": 2, "cols": 2, "spacing": 0}, "spacing"),
    ({"rows": 2, "cols": 2, "diameter": -1.0}, "diameter"),
])
def test_bad_grid_arguments(kwargs, name):
    with pytest.raises(InvalidInputError) as err:
        grid_network(**kwargs)
    assert err.value.name == name


def test_bad_pipe_count():
    with pytest.raises(InvalidInputError, match="pipes"):
        grid_network_size(0)
