"""The docstring examples of the network modules run (documentation cannot drift)."""

from __future__ import annotations

import doctest

import pytest

import vineplan.generators
import vineplan.network
import vineplan.network_io


@pytest.mark.parametrize("module", [vineplan.network, vineplan.network_io, vineplan.generators])
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
