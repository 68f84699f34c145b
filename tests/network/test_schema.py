"""The fast schema pre-check never vouches for a document the JSON Schema rejects."""

from __future__ import annotations

import copy

import jsonschema
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import examples
from vineplan.network.io import fits_schema_fast, network_schema

number = st.one_of(st.integers(-3, 3), st.floats(-2, 2), st.floats(allow_nan=True), st.booleans())
anything = st.one_of(st.none(), number, st.text(max_size=3), st.lists(number, max_size=4))
ident = st.one_of(st.text(max_size=3), st.integers(0, 9), st.booleans(), st.none())
point = st.one_of(st.lists(number, min_size=3, max_size=3), st.lists(number, max_size=5), anything)


def optional(strategy):
    return st.one_of(st.just(None), strategy)


@st.composite
def documents(draw):
    def item(fields):
        out = {}
        for key, strat in fields.items():
            value = draw(optional(strat))
            if value is not None:
                out[key] = value
        if draw(st.booleans()) and draw(st.booleans()):
            out[draw(st.sampled_from(["extra", "diamter", "Id"]))] = 1
        return out

    nodes = [item({"id": ident, "position": point,
                   "kind": st.sampled_from(["junction", "entry", "tank", "reservoir", "door", 3])})
             for _ in range(draw(st.integers(0, 3)))]
    pipes = [item({"id": ident, "start": ident, "end": ident, "diameter": number, "length": number,
                   "friction": number, "vertices": st.lists(point, max_size=2),
                   "kind": st.sampled_from(["pipe", "pump", "valve", "hose"])})
             for _ in range(draw(st.integers(0, 3)))]
    doc = item({"format": st.sampled_from(["vineplan-network", "other"]),
                "version": st.sampled_from([1, 2, 1.0, True]),
                "name": st.one_of(st.text(max_size=3), st.integers()),
                "length_unit": st.sampled_from(["m", "cm", "mm", "in", 1])})
    if draw(st.integers(0, 9)):
        doc["nodes"] = nodes
    if draw(st.integers(0, 9)):
        doc["pipes"] = pipes
    return doc


VALIDATOR = jsonschema.validators.validator_for(network_schema())(network_schema())


@settings(max_examples=examples(250), deadline=None)
@given(documents())
def test_fast_check_implies_schema_valid(doc):
    if fits_schema_fast(copy.deepcopy(doc)):
        assert VALIDATOR.is_valid(doc), doc


def test_fast_check_accepts_the_bundled_files(bundled):
    for net in bundled.values():
        assert fits_schema_fast(net.to_dict())
