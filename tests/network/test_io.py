"""The project's own YAML/JSON format: round trips, units, and one test per bad-input kind."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.network.conftest import BUNDLED
from vineplan.errors import InvalidInputError, NetworkFileError, NetworkValidationError
from vineplan.network.io import (
    InvalidNetworkFileError,
    bundled_network_path,
    bundled_networks,
    load_network,
    save_network,
    schema_path,
)

GOOD = """\
name: tiny
length_unit: cm
nodes:
  - {id: a, position: [0, 0, 0], kind: entry}
  - {id: b, position: [10, 0, 0]}
  - {id: 7, position: [10, 10, 0]}
pipes:
  - {id: p, start: a, end: b, diameter: 5}
  - id: q
    start: b
    end: 7
    diameter: 5.3
    length: 20
    vertices: [[15, 5, 0]]
    friction: 0.25
"""


def test_bundled_names_and_paths():
    assert set(BUNDLED) <= set(bundled_networks())
    for name in BUNDLED:
        path = bundled_network_path(name)
        assert path.is_file() and path.name == f"{name}.yaml"
        assert load_network(path) == load_network(name)


def test_unknown_bundled_name_suggests():
    with pytest.raises(NetworkFileError, match="no bundled network 'maze' .*did you mean: maze2d"):
        bundled_network_path("maze")


def test_length_unit_and_integer_ids(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(GOOD)
    net = load_network(path)
    assert net.pipes["p"].diameter == pytest.approx(0.05)
    assert net.pipes["p"].length == pytest.approx(0.10)  # drawn length, in metres
    assert net.pipes["q"].length == pytest.approx(0.20)  # the file's real length
    assert net.pipes["q"].end == "7" and "7" in net.nodes  # ids are strings
    assert net.pipes["q"].friction == 0.25
    assert net.nodes["b"].position.tolist() == pytest.approx([0.1, 0.0, 0.0])


@pytest.mark.parametrize("name", BUNDLED)
@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json"])
def test_round_trip_bundled(bundled, tmp_path, name, suffix):
    net = bundled[name]
    path = save_network(net, tmp_path / f"{name}{suffix}")
    again = load_network(path)
    assert again == net
    assert save_network(again, tmp_path / f"again{suffix}").read_text() == path.read_text()


def test_missing_file(tmp_path):
    with pytest.raises(NetworkFileError, match="file not found") as err:
        load_network(tmp_path / "nowhere.yaml")
    assert err.value.path == tmp_path / "nowhere.yaml"


@pytest.mark.parametrize("name", ["net.txt", "net", "net.yaml.bak"])  # "net" exists: a file
def test_unknown_extension(tmp_path, name):
    path = tmp_path / name
    path.write_text(GOOD)
    with pytest.raises(NetworkFileError, match="unknown file type .*expected one of: .yaml"):
        load_network(path)


def test_unknown_reader_option():
    with pytest.raises(InvalidInputError, match="xy_scale=2: expected an option of the .yaml reader: name"):
        load_network("maze2d", xy_scale=2)


def test_empty_file(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    with pytest.raises(NetworkFileError, match="top level: None is not of type object"):
        load_network(path)


def test_save_unknown_extension(bundled, tmp_path):
    with pytest.raises(NetworkFileError, match="cannot save as '.inp'"):
        save_network(bundled["maze2d"], tmp_path / "maze.inp")


@pytest.mark.parametrize("old, new, line, where, expected", [
    ("diameter: 5.3", "diameter: -5.3", 12, "pipes[1] (id 'q').diameter", "expected a number > 0"),
    ("diameter: 5.3", "diamter: 5.3", 9, "pipes[1] (id 'q')", "'diamter' was unexpected"),
    ("[10, 10, 0]", "[10, 10]", 6, "nodes[2] (id 7).position", "expected 3 numbers"),
    ("kind: entry", "kind: door", 4, "nodes[0] (id 'a').kind", "expected one of: junction"),
    ("length_unit: cm", "length_unit: inch", 2, "length_unit", "expected one of: m, cm, mm"),
    ("friction: 0.25", "friction: high", 15, "pipes[1] (id 'q').friction", "expected number"),
])
def test_yaml_that_breaks_the_schema(tmp_path, old, new, line, where, expected):
    path = tmp_path / "bad.yaml"
    assert old in GOOD
    path.write_text(GOOD.replace(old, new))
    with pytest.raises(NetworkFileError) as err:
        load_network(path)
    assert err.value.path == path
    assert err.value.where == f"line {line}, {where}"
    assert expected in err.value.expected


def test_json_that_breaks_the_schema(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"nodes": [{"id": "a", "position": [0, 0, 0]}], "pipes": "none"}))
    with pytest.raises(NetworkFileError, match=r"bad.json: pipes: 'none' is not of type array"):
        load_network(path)


def test_schema_errors_cite_the_schema_the_package_ships(tmp_path):
    """Not docs/networks.md, which an installed wheel does not have."""
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"nodes": [], "pipes": "none"}))
    with pytest.raises(NetworkFileError) as err:
        load_network(path)
    assert "docs/" not in str(err.value)
    cited = Path(str(err.value).rsplit("JSON Schema: ", 1)[1].rstrip(")"))
    assert cited == schema_path() and cited.is_file()


def test_missing_sections(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("name: nothing\n")
    with pytest.raises(NetworkFileError, match="top level: 'nodes' is a required property"):
        load_network(path)


@pytest.mark.parametrize("suffix, text, where", [
    (".yaml", "nodes: [\n  {id: a\n", "line 3"),
    (".json", '{"nodes": [}', "line 1"),
])
def test_not_parseable(tmp_path, suffix, text, where):
    path = tmp_path / f"broken{suffix}"
    path.write_text(text)
    with pytest.raises(NetworkFileError, match="not valid (YAML|JSON)") as err:
        load_network(path)
    assert err.value.where == where


def test_not_utf8(tmp_path):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(NetworkFileError, match="not a UTF-8 text file"):
        load_network(path)


@pytest.mark.parametrize("old, new, element, line, problem", [
    ("end: 7", "end: 8", "q", 9, "end node '8' does not exist"),
    ("{id: b, position: [10, 0, 0]}", "{id: a, position: [10, 0, 0]}", "a", 5, "duplicate node id"),
    ("end: b, diameter: 5}", "end: a, diameter: 5}", "p", 8, "self-loops are not allowed"),
    ("[10, 0, 0]", "[0, 0, 0]", "p", 8, "zero length"),
])
def test_validation_errors_in_a_file(tmp_path, old, new, element, line, problem):
    path = tmp_path / "invalid.yaml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(InvalidNetworkFileError) as err:
        load_network(path)
    assert isinstance(err.value, NetworkFileError) and isinstance(err.value, NetworkValidationError)
    assert err.value.element == element and problem in err.value.problem
    assert err.value.where.startswith(f"line {line}, ")
    assert str(err.value).startswith(str(path))


def test_wntr_is_imported_only_to_read_an_epanet_file():
    """wntr costs ~2 s to import: the own format, and the CLI on it, never pay for it."""
    import subprocess
    import sys

    code = ("import sys, vineplan.network, vineplan.cli;"
            "vineplan.network.load_network('maze2d');"
            "vineplan.cli.main(['network', 'lab3d', '--json']);"
            "print('wntr' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-1] == "False"
