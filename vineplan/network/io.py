"""Pipe-network files: the project's own YAML/JSON format and EPANET ``.inp``.

Every reader produces the same :class:`~vineplan.network.PipeNetwork`; a bad file raises a
:class:`~vineplan.errors.NetworkFileError` naming the file, the line or element and what
was expected, and nothing is half-loaded (the network is built only from fully checked
content). The own format is checked against ``vineplan/schemas/network.schema.json``;
EPANET files are read by wntr (never a hand parser). See docs/networks.md.

>>> net = load_network("maze2d")           # a bundled name or a path
>>> net.summary()["pipes"], round(net.pipes["M1"].length, 3)
(15, 0.15)
"""

from __future__ import annotations

import json
import logging
import math
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vineplan.errors import (  # InvalidNetworkFileError: importable from here too
    InvalidInputError,
    InvalidNetworkFileError,
    NetworkFileError,
    NetworkValidationError,
)
from vineplan.network.model import PipeNetwork, near_ids

#: own-format extensions and EPANET's
OWN_EXTENSIONS = (".yaml", ".yml", ".json")
EPANET_EXTENSIONS = (".inp",)
#: length units of the own format -> metres
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
#: the own format's JSON Schema, inside the installed package ``vineplan``
SCHEMA_RESOURCE = "schemas/network.schema.json"

_log = logging.getLogger(__name__)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


# --- public entry points -----------------------------------------------------------
def load_network(path: str | Path, **options: Any) -> PipeNetwork:
    """Load a network file, choosing the reader by extension.

    ``path``: a ``.yaml``/``.yml``/``.json`` file in the project's format, an EPANET
    ``.inp`` file, or the name of a bundled network (``"maze2d"``).
    ``options`` go to the reader: for EPANET ``xy_scale`` (float, metres per drawing
    unit, or ``"auto"``, the default), ``check_lengths`` and ``name``; for the own format
    ``name``.
    """
    path = Path(path)
    if not path.exists() and not path.suffix and path.name in bundled_networks():
        path = bundled_network_path(path.name)
    suffix = path.suffix.lower()
    if not suffix and not path.exists():
        near = near_ids(path.name, bundled_networks())
        hint = f"did you mean: {', '.join(near)}? " if near else ""
        raise NetworkFileError(path, None, f"no such file and no bundled network {path.name!r} "
                               f"({hint}expected a .yaml, .yml, .json or .inp file, or one of: "
                               f"{', '.join(bundled_networks())})")
    if suffix not in OWN_EXTENSIONS + EPANET_EXTENSIONS:
        raise NetworkFileError(path, None, f"unknown file type {path.suffix or '(no extension)'!r} "
                               f"(expected one of: {', '.join(OWN_EXTENSIONS + EPANET_EXTENSIONS)}, "
                               f"or a bundled network name: {', '.join(bundled_networks())})")
    allowed = ("xy_scale", "name", "check_lengths") if suffix in EPANET_EXTENSIONS else ("name",)
    for key, value in options.items():
        if key not in allowed:
            raise InvalidInputError(key, value, f"an option of the {suffix} reader: "
                                    f"{', '.join(allowed)}")
    if path.is_dir():
        raise NetworkFileError(path, None, "is a directory (expected a pipe-network file)")
    if not path.is_file():
        raise NetworkFileError(path, None, "file not found (expected a pipe-network file)")
    if suffix in EPANET_EXTENSIONS:
        return load_epanet(path, **options)
    return load_own(path, **options)


def save_network(network: PipeNetwork, path: str | Path) -> Path:
    """Write ``network`` in the project's own format (.yaml/.yml or .json, SI units)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in OWN_EXTENSIONS:
        raise NetworkFileError(path, None, f"cannot save as {path.suffix or '(no extension)'!r} "
                               f"(expected one of: {', '.join(OWN_EXTENSIONS)})")
    data = network.to_dict()
    if suffix == ".json":
        text = json.dumps(data, indent=1, allow_nan=False) + "\n"
    else:
        text = ("# vineplan pipe network (schema: vineplan/schemas/network.schema.json): SI units, "
                "z up, gravity -z\n"
                + yaml.dump(data, Dumper=_YAML_DUMPER, sort_keys=False, default_flow_style=None,
                            width=100, allow_unicode=True))
    path.write_text(text, encoding="utf-8")
    return path


def bundled_networks() -> tuple[str, ...]:
    """Names of the networks bundled in ``models/networks/``."""
    folder = resources.files("vineplan._bundled.networks")
    return tuple(sorted(p.name.removesuffix(".yaml") for p in folder.iterdir()
                        if p.name.endswith(".yaml")))


def bundled_network_path(name: str) -> Path:
    """Path of a bundled network by name, e.g. ``"maze2d"``."""
    path = Path(str(resources.files("vineplan._bundled.networks") / f"{name}.yaml"))
    if not path.is_file():
        names = bundled_networks()
        near = near_ids(str(name), names)
        hint = f"did you mean: {', '.join(near)}? " if near else ""
        raise NetworkFileError(path, None, f"no bundled network {name!r} ({hint}available: "
                               f"{', '.join(names)})")
    return path


# --- own format ----------------------------------------------------------------------
def load_own(path: str | Path, *, name: str | None = None) -> PipeNetwork:
    """Read the project's own YAML/JSON format (see docs/networks.md)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise NetworkFileError(path, None, "not a UTF-8 text file") from None
    is_json = path.suffix.lower() == ".json"
    try:
        data = json.loads(text) if is_json else yaml.load(text, Loader=_YAML_LOADER)
    except json.JSONDecodeError as exc:
        raise NetworkFileError(path, f"line {exc.lineno}", f"not valid JSON ({exc.msg})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise NetworkFileError(path, where, f"not valid YAML ({getattr(exc, 'problem', exc)})") from None
    return network_from_dict(data, path, text=None if is_json else text, name=name)


def network_from_dict(data: Any, path: str | Path | None = None, *, text: str | None = None,
                      name: str | None = None) -> PipeNetwork:
    """Build a network from parsed own-format data; ``text`` (YAML source) locates lines."""
    shown = Path(path) if path is not None else Path("<network>")
    errors = _schema_error(data)
    if errors:
        at = list(errors[0].absolute_path)
        where = _element_path(data, at)
        line = _yaml_line(text, at) if text is not None else None
        if line is not None:
            where = f"line {line}, {where}"
        messages = list(dict.fromkeys(_schema_message(e) for e in errors))
        raise NetworkFileError(shown, where, "; ".join(messages[:3])
                               + f" (the format's JSON Schema: {schema_path()})")
    scale = LENGTH_UNITS[data.get("length_unit", "m")]
    nodes, pipes = data["nodes"], data["pipes"]

    def scaled(values: list, key: str) -> list:
        return [None if v.get(key) is None else v[key] * scale for v in values]

    def vertex_points(p: dict) -> np.ndarray | None:
        v = p.get("vertices")
        if not v:
            return None
        return np.array([q["position"] if isinstance(q, dict) else q for q in v],
                        dtype=float) * scale

    def vertex_radii(p: dict) -> list | None:
        v = p.get("vertices")
        if not v or not any(isinstance(q, dict) for q in v):
            return None
        return [q["bend_radius"] * scale if isinstance(q, dict) and "bend_radius" in q else None
                for q in v]

    try:
        return PipeNetwork.from_arrays(
            name if name is not None else data.get("name", shown.stem),
            [str(n["id"]) for n in nodes],
            np.array([n["position"] for n in nodes], dtype=float).reshape(-1, 3) * scale,
            [str(p["id"]) for p in pipes],
            [str(p["start"]) for p in pipes],
            [str(p["end"]) for p in pipes],
            scaled(pipes, "diameter"),
            length=scaled(pipes, "length"),
            friction=[p.get("friction") for p in pipes],
            vertices=[vertex_points(p) for p in pipes],
            node_kinds=[n.get("kind", "junction") for n in nodes],
            pipe_kinds=[p.get("kind", "pipe") for p in pipes],
            description=data.get("description", ""),
            node_bend_radius=scaled(nodes, "bend_radius"),
            vertex_bend_radius=[vertex_radii(p) for p in pipes],
        )
    except NetworkValidationError as exc:
        section = "nodes" if getattr(exc, "section", "pipes") == "nodes" else "pipes"
        where, line = _locate_id(data, text, section, exc.element)
        raise InvalidNetworkFileError(shown, where if line is None else f"line {line}, {where}",
                                      exc.element, exc.problem) from None


def network_schema() -> dict[str, Any]:
    """The JSON Schema of the own format, as shipped in the package (:func:`schema_path`)."""
    return json.loads(resources.files("vineplan").joinpath(SCHEMA_RESOURCE).read_text(encoding="utf-8"))


def schema_path() -> Path:
    """Where the installed package keeps the own format's JSON Schema (what errors cite)."""
    return Path(str(resources.files("vineplan").joinpath(SCHEMA_RESOURCE)))


@lru_cache(maxsize=1)
def _validator() -> Any:
    import jsonschema

    schema = network_schema()
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def _schema_error(data: Any) -> list[Any] | None:
    """The JSON Schema violations at the most relevant place (best first), or None.

    :func:`fits_schema_fast` vouches for most files in a fraction of jsonschema's time
    (which needs ~30 s for 100,000 pipes); whatever it does not vouch for goes to
    jsonschema, the authority, which also words the error.
    """
    import jsonschema

    if fits_schema_fast(data):
        return None
    validator = _validator()
    errors = list(validator.iter_errors(data))
    if not errors:
        return None
    best = jsonschema.exceptions.best_match(errors)
    # every violation at the same place, best first (a misspelt key is missing and unexpected)
    return [best] + [e for e in errors if e.absolute_path == best.absolute_path and e is not best]


_TOP_KEYS = frozenset(("format", "version", "name", "description", "length_unit", "nodes", "pipes"))
_NODE_KEYS = frozenset(("id", "position", "kind", "bend_radius"))
_PIPE_KEYS = frozenset(("id", "start", "end", "diameter", "length", "vertices", "friction", "kind"))
_NODE_KIND_SET = frozenset(("junction", "entry", "tank", "reservoir"))
_PIPE_KIND_SET = frozenset(("pipe", "pump", "valve"))
_NUM = (int, float)


def fits_schema_fast(data: Any) -> bool:
    """True only if ``data`` certainly fits network.schema.json (a stricter, faster check).

    May say False for a valid document (then jsonschema decides), never True for an
    invalid one; tests/network/test_schema.py checks that against jsonschema.
    """
    if type(data) is not dict or not _TOP_KEYS.issuperset(data):
        return False
    nodes, pipes = data.get("nodes"), data.get("pipes")
    if type(nodes) is not list or type(pipes) is not list:
        return False
    if "format" in data and data["format"] != "vineplan-network":
        return False
    if "version" in data and not (type(data["version"]) is int and data["version"] == 1):
        return False
    for key in ("name", "description"):
        if key in data and type(data[key]) is not str:
            return False
    if "length_unit" in data and (type(data["length_unit"]) is not str
                                  or data["length_unit"] not in LENGTH_UNITS):
        return False

    def is_id(v: Any) -> bool:
        return (type(v) is str and v != "") or type(v) is int

    def is_point(v: Any) -> bool:
        return (type(v) is list and len(v) == 3 and type(v[0]) in _NUM and type(v[1]) in _NUM
                and type(v[2]) in _NUM)

    for n in nodes:
        if (type(n) is not dict or not _NODE_KEYS.issuperset(n) or not is_id(n.get("id", None))
                or not is_point(n.get("position"))):
            return False
        if "kind" in n and (type(n["kind"]) is not str or n["kind"] not in _NODE_KIND_SET):
            return False
        if "bend_radius" in n and (type(n["bend_radius"]) not in _NUM or not n["bend_radius"] >= 0):
            return False
    for p in pipes:
        if (type(p) is not dict or not _PIPE_KEYS.issuperset(p) or not is_id(p.get("id", None))
                or not is_id(p.get("start", None)) or not is_id(p.get("end", None))):
            return False
        d = p.get("diameter")
        if type(d) not in _NUM or not d > 0:
            return False
        if len(p) > 4:  # optional keys present
            if "length" in p and (type(p["length"]) not in _NUM or not p["length"] > 0):
                return False
            if "friction" in p and (type(p["friction"]) not in _NUM or not p["friction"] >= 0):
                return False
            if "kind" in p and (type(p["kind"]) is not str or p["kind"] not in _PIPE_KIND_SET):
                return False
            if "vertices" in p:
                v = p["vertices"]
                if type(v) is not list or not all(is_point(q) for q in v):
                    return False
    return True


def _schema_message(error: Any) -> str:
    if error.validator == "type":
        expected = error.validator_value
        expected = " or ".join(expected) if isinstance(expected, list) else expected
        return f"{error.instance!r} is not of type {expected} (expected {expected})"
    if error.validator in ("exclusiveMinimum", "minimum"):
        op = ">" if error.validator == "exclusiveMinimum" else ">="
        return f"{error.instance!r} is out of range (expected a number {op} {error.validator_value})"
    if error.validator == "enum":
        return f"{error.instance!r} is not allowed (expected one of: " \
               f"{', '.join(map(str, error.validator_value))})"
    if error.validator in ("minItems", "maxItems") and error.schema.get("minItems") == 3:
        return f"{error.instance!r} is not a point (expected 3 numbers x, y, z)"
    return str(error.message)


def _element_path(data: Any, path: list) -> str:
    """Readable location, e.g. ``pipes[3] (id 'P4').diameter``."""
    out, node = "", data
    for key in path:
        if isinstance(key, int):
            out += f"[{key}]"
            node = node[key] if isinstance(node, list) and key < len(node) else None
            if isinstance(node, dict) and "id" in node:
                out += f" (id {node['id']!r})"
        else:
            out += f".{key}" if out else str(key)
            node = node.get(key) if isinstance(node, dict) else None
    return out or "top level"


def _yaml_line(text: str, path: list) -> int | None:
    """1-based line of the YAML node at ``path`` (only used to report errors)."""
    try:
        node = yaml.compose(text, Loader=_YAML_LOADER)
    except yaml.YAMLError:
        return None
    for key in path:
        if isinstance(node, yaml.MappingNode):
            match = [v for k, v in node.value if k.value == key]
            if not match:
                break
            node = match[0]
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
        else:
            break
    return None if node is None else node.start_mark.line + 1


def _locate_id(data: dict, text: str | None, section: str, ident: str) -> tuple[str, int | None]:
    """Where the element ``ident`` of ``section`` is: (``pipes[3] (id 'P4')``, line)."""
    for sec in (section, "nodes" if section == "pipes" else "pipes"):
        hits = [i for i, item in enumerate(data.get(sec, ())) if str(item.get("id")) == ident]
        if hits:
            path = [sec, hits[-1]]  # the last: for a duplicate id, the second occurrence
            return _element_path(data, path), _yaml_line(text, path) if text else None
    return f"element {ident!r}", None


# --- EPANET ---------------------------------------------------------------------------
#: the sections of an EPANET input file (EPANET 2.2 manual, "Input File Format")
EPANET_SECTIONS = (
    "TITLE", "JUNCTIONS", "RESERVOIRS", "TANKS", "PIPES", "PUMPS", "VALVES", "EMITTERS",
    "CURVES", "PATTERNS", "ENERGY", "STATUS", "CONTROLS", "RULES", "DEMANDS", "QUALITY",
    "REACTIONS", "SOURCES", "MIXING", "OPTIONS", "TIMES", "REPORT", "COORDINATES",
    "VERTICES", "LABELS", "BACKDROP", "TAGS", "END", "LEAKAGE")
#: a pipe's real length may fall short of its ends' elevation difference by this (m, plus
#: 1 %) before it is physically impossible
LENGTH_TOLERANCE = 0.01


def _check_inp_text(path: Path) -> None:
    """The checks wntr does not word: a text file with known sections and [OPTIONS]."""
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = None
    if text is None or "\x00" in text:
        raise NetworkFileError(path, None, "not a text file (expected an EPANET .inp text file)")
    seen = set()
    for n, line in enumerate(text.splitlines(), 1):
        head = line.split(";", 1)[0].strip()
        if head.startswith("["):
            section = head.strip("[] ").upper()
            if section not in EPANET_SECTIONS:
                raise NetworkFileError(path, f"line {n}", f"unknown section {head!r} (expected "
                                       f"one of the EPANET sections: {', '.join(EPANET_SECTIONS)})")
            seen.add(section)
    if not seen & {"JUNCTIONS", "RESERVOIRS", "TANKS"} or not seen & {"PIPES", "PUMPS", "VALVES"}:
        raise NetworkFileError(path, None, "no network in it (expected an EPANET input file with "
                               "[JUNCTIONS] and [PIPES] sections)")
    if "OPTIONS" not in seen:
        raise NetworkFileError(path, None, "no [OPTIONS] section (expected one, e.g. "
                               "'[OPTIONS]' with 'Units LPS': wntr reads units from it)")


def load_epanet(path: str | Path, *, xy_scale: float | str = "auto",
                name: str | None = None, check_lengths: bool = True) -> PipeNetwork:
    """Read an EPANET ``.inp`` file through wntr.

    wntr converts EPANET's units to SI (elevations, lengths, diameters in m). Node
    positions are (x, y) from [COORDINATES] times ``xy_scale`` and z from the elevation
    ([VERTICES] get z interpolated along the drawn polyline). A reservoir has no elevation
    in EPANET (its head is hydraulic): it sits at the elevation of the first node a link
    connects it to; a tank at its own elevation (its bottom, which the file gives).
    Pipe ``length`` is EPANET's Length column; a pipe shorter than the elevation
    difference of its ends (beyond 1 % + :data:`LENGTH_TOLERANCE`) is physically
    impossible and refused, naming it, unless ``check_lengths=False`` (wntr's ky10 and
    Net6 hold such pipes: a junction with a missing elevation of 0 m, a 36.6 m pipe
    dropping 65.6 m). Pumps and valves become pipes of kind
    ``"pump"``/``"valve"``: a valve keeps its diameter, a pump takes the largest diameter
    of the pipes at its ends; their length is the drawn one, or one diameter where
    EPANET draws them as a point. ``xy_scale="auto"`` (the default) scales the drawing so
    the median pipe's drawn plan length equals its real length (EPANET's coordinates are
    drawing units, its elevations metres); the scale used is the network's ``xy_scale``.
    """
    path = Path(path)
    _check_inp_text(path)
    _log.info("reading EPANET file %s through wntr", path)
    import wntr  # only here: it takes ~2 s to import

    try:
        wn = wntr.network.WaterNetworkModel(str(path))
    except Exception as exc:  # noqa: BLE001 - wntr raises many types; all mean a bad file
        raise _epanet_error(path, exc) from None
    node_ids, xy, z, node_kinds = [], [], [], []
    for nid, node in wn.nodes():
        node_ids.append(nid)
        xy.append(node.coordinates if node.coordinates is not None else (0.0, 0.0))
        kind = node.node_type.lower()
        z.append(math.nan if kind == "reservoir" else node.elevation)
        node_kinds.append(kind)
    xy_arr = np.array(xy, dtype=float).reshape(-1, 2)
    z_arr = np.array(z, dtype=float)
    index = {nid: i for i, nid in enumerate(node_ids)}
    ids, start, end, diameter, length, kinds, verts = [], [], [], [], [], [], []
    for lid, link in wn.links():
        ids.append(lid)
        start.append(link.start_node_name)
        end.append(link.end_node_name)
        kind = link.link_type.lower()
        kinds.append(kind if kind in ("pump", "valve") else "pipe")
        diameter.append(getattr(link, "diameter", math.nan) if kind != "pump" else math.nan)
        length.append(link.length if kind == "pipe" else math.nan)
        verts.append(np.array(link.vertices, dtype=float).reshape(-1, 2) if link.vertices else None)
    diameter_arr = np.array(diameter, dtype=float)
    length_arr = np.array(length, dtype=float)
    si, ei = np.array([index[s] for s in start]), np.array([index[e] for e in end])
    _place_reservoirs(z_arr, si, ei, wn)
    if check_lengths:
        _check_lengths(path, ids, kinds, length_arr, z_arr, si, ei)
    scale = _auto_xy_scale(xy_arr, si, ei, verts, length_arr, kinds) if xy_scale == "auto" \
        else float(xy_scale)
    if not (math.isfinite(scale) and scale > 0):
        raise NetworkFileError(path, "option xy_scale", f"{xy_scale!r} is not a positive scale "
                               "(expected metres per drawing unit > 0, or 'auto')")
    positions = np.column_stack((xy_arr * scale, z_arr))
    vertices = [None if v is None else _lift_vertices(v * scale, positions[a], positions[b])
                for v, a, b in zip(verts, si, ei)]
    _fill_fittings(diameter_arr, length_arr, kinds, si, ei, positions, vertices)
    try:
        network = PipeNetwork.from_arrays(
            name if name is not None else path.stem, node_ids, positions, ids, start, end,
            diameter_arr, length=length_arr, vertices=vertices, node_kinds=node_kinds,
            pipe_kinds=kinds, description=" ".join(wn.title[:1]).strip())
        network.xy_scale = scale
        return network
    except NetworkValidationError as exc:
        line = _inp_line(path, exc.element)
        where = f"line {line}, element {exc.element!r}" if line else f"element {exc.element!r}"
        problem = exc.problem
        if problem.startswith("zero length"):  # wntr puts nodes missing from [COORDINATES] at 0, 0
            problem += "; is each of its nodes in [COORDINATES]?"
        raise InvalidNetworkFileError(path, where, exc.element, problem) from None


def _place_reservoirs(z: np.ndarray, si: np.ndarray, ei: np.ndarray, wn: Any) -> None:
    """A reservoir (z NaN) takes the elevation of the first node a link connects it to
    (its own head is hydraulic, not geometric); one connected to nothing, its head."""
    for i in np.flatnonzero(np.isnan(z)):
        other = [int(b) for a, b in zip(si, ei) if a == i] + [int(a) for a, b in zip(si, ei) if b == i]
        known = [k for k in other if not np.isnan(z[k])]
        if known:
            z[i] = z[known[0]]
    for i in np.flatnonzero(np.isnan(z)):
        z[i] = list(wn.nodes())[i][1].base_head


def _check_lengths(path: Path, ids: list, kinds: list, length: np.ndarray, z: np.ndarray,
                   si: np.ndarray, ei: np.ndarray) -> None:
    """Refuse a pipe shorter than the elevation difference of its ends: no drawing scale
    explains that (the plan distance depends on the scale, the elevations do not)."""
    rise = np.abs(z[ei] - z[si])
    bad = np.flatnonzero(np.array([k == "pipe" for k in kinds], dtype=bool)
                         & (length * 1.01 + LENGTH_TOLERANCE < rise))
    if len(bad):
        k = int(bad[0])
        line = _inp_line(path, ids[k])
        where = f"line {line}, pipe {ids[k]!r}" if line else f"pipe {ids[k]!r}"
        raise InvalidNetworkFileError(path, where, ids[k], (
            f"length {length[k]:.6g} m is shorter than the {rise[k]:.6g} m elevation difference "
            "of its ends (physically impossible; expected length >= |z_end - z_start|; "
            "load with check_lengths=False, --no-check-lengths, to accept the file as drawn)"))


def _epanet_error(path: Path, exc: BaseException) -> NetworkFileError:
    """Turn wntr's exception chain into one error naming the line and what was expected."""
    messages, cause = [], exc
    while cause is not None:
        messages.append(str(cause))
        cause = cause.__cause__
    detail = next((m for m in messages if "at line" in m), messages[-1])
    match = re.search(r"at line (\d+)", detail)
    where = f"line {match.group(1)}" if match else None
    token = re.search(r"could not convert string to float: '([^']*)'", " ".join(messages))
    if token:
        expected = f"expected a number, got {token.group(1)!r}"
        where = where or _inp_token_line(path, token.group(1))
    elif "undefined node" in detail:
        node = re.search(r"undefined node, '([^']*)'", detail)
        expected = (f"link refers to undefined node {node.group(1) if node else '?'!r} (expected "
                    "a node defined in [JUNCTIONS], [RESERVOIRS] or [TANKS])")
    else:
        reason = re.sub(r", at line \d+", "", detail)
        expected = f"{reason} (expected a valid EPANET input file)"
    return NetworkFileError(path, where, expected)


def _inp_token_line(path: Path, token: str) -> str | None:
    """Line of the first data line holding ``token`` (only used to report errors)."""
    for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        if token in line.split(";", 1)[0].split():
            return f"line {n}"
    return None


def _inp_line(path: Path, ident: str) -> int | None:
    """Line whose first field is ``ident`` (only used to report errors)."""
    for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        fields = line.split(";", 1)[0].split()
        if fields and fields[0] == ident:
            return n
    return None


def _auto_xy_scale(xy: np.ndarray, si: np.ndarray, ei: np.ndarray, verts: list,
                   length: np.ndarray, kinds: list) -> float:
    """Metres per drawing unit: median of real length / drawn plan length over pipes."""
    ratios = []
    for k, (a, b, v) in enumerate(zip(si, ei, verts)):
        if kinds[k] != "pipe":
            continue
        pts = np.vstack((xy[a], v, xy[b])) if v is not None else np.vstack((xy[a], xy[b]))
        drawn = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        if drawn > 0:
            ratios.append(length[k] / drawn)
    return float(np.median(ratios)) if ratios else 1.0


def _lift_vertices(v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 2) plan vertices -> (k, 3), z interpolated by plan distance from a to b."""
    pts = np.vstack((a[:2], v, b[:2]))
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    frac = s[1:-1] / s[-1] if s[-1] > 0 else np.zeros(len(v))
    return np.column_stack((v, a[2] + frac * (b[2] - a[2])))


def _fill_fittings(diameter: np.ndarray, length: np.ndarray, kinds: list, si: np.ndarray,
                   ei: np.ndarray, positions: np.ndarray, vertices: list) -> None:
    """Pumps: largest diameter of the pipes at their ends; fittings drawn as a point: one
    diameter long (EPANET gives neither)."""
    is_pipe = np.array([k == "pipe" for k in kinds], dtype=bool)
    node_d = np.zeros(len(positions))
    if is_pipe.any():
        np.maximum.at(node_d, si[is_pipe], diameter[is_pipe])
        np.maximum.at(node_d, ei[is_pipe], diameter[is_pipe])
    fallback = float(np.median(diameter[is_pipe])) if is_pipe.any() else 0.1
    for k in np.flatnonzero(~is_pipe):
        if not diameter[k] > 0:
            d = max(node_d[si[k]], node_d[ei[k]])
            diameter[k] = d if d > 0 else fallback
        if vertices[k] is None:
            drawn = float(np.linalg.norm(positions[ei[k]] - positions[si[k]]))
            length[k] = drawn if drawn > 0 else diameter[k]


__all__ = [
    "EPANET_EXTENSIONS",
    "EPANET_SECTIONS",
    "LENGTH_TOLERANCE",
    "LENGTH_UNITS",
    "OWN_EXTENSIONS",
    "SCHEMA_RESOURCE",
    "InvalidNetworkFileError",
    "bundled_network_path",
    "bundled_networks",
    "fits_schema_fast",
    "load_epanet",
    "load_network",
    "load_own",
    "network_from_dict",
    "network_schema",
    "save_network",
    "schema_path",
]
