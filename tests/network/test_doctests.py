"""The docstring examples of the network modules run (documentation cannot drift)."""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest

import vineplan.network.generators
import vineplan.network.io
import vineplan.network.model
from vineplan.network.io import load_network


@pytest.mark.parametrize("module", [vineplan.network.model, vineplan.network.io, vineplan.network.generators])
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


DOCS = Path(__file__).resolve().parents[2] / "docs" / "networks.md"


def test_docs_examples_run():
    result = doctest.testfile(str(DOCS), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_docs_yaml_example_loads(tmp_path):
    text = DOCS.read_text(encoding="utf-8")
    example = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "tee.yaml"
    path.write_text(example, encoding="utf-8")
    net = load_network(path)
    assert net.name == "tee" and net.degree("T") == 3
    assert net.pipes["P2"].length == pytest.approx(0.31) and net.pipes["P1"].length == pytest.approx(0.30)
