"""The layers, checked on the source: who may import whom, no private names, no cycles.

Every module of vineplan/, hardware_io/, sims/, benchmarks/ and tests/ is parsed (ast, so
imports inside functions count too). The rules (BRIEF and issue 8):

- the core (``vineplan`` except ``vineplan.cli`` and the mission wiring module
  ``vineplan.mission``) never imports ``hardware_io`` or ``sims``;
- ``sims`` never imports ``hardware_io``;
- no module uses another module's private (``_name``) names: neither ``from m import
  _name`` nor ``m._name`` for a project module ``m``, nor ``obj._name`` where ``_name`` is
  not defined in the module itself (an object's private attribute is its class's
  business); other libraries' modules are their own business (``argparse._SubParsersAction``);
- the import graph of ``vineplan`` has no cycle.

Each failure names the module, the line and the import.
"""

from __future__ import annotations

import ast
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("vineplan", "hardware_io", "sims", "benchmarks", "tests")
#: core modules allowed to put the robot, the simulator and the hardware together
WIRING = ("vineplan.cli", "vineplan.mission")
#: underscore names that are public API by convention (namedtuple's methods)
PUBLIC_UNDERSCORE = frozenset(("_replace", "_asdict", "_fields", "_field_defaults", "_make"))
#: private uses known and owned by another branch: (module, name) -> who removes it. Each
#: one is reported as a warning, and an entry that no longer matches fails the test.
KNOWN_ELSEWHERE: dict[tuple[str, str], str] = {}


@dataclass(frozen=True)
class Import:
    """One import statement's target: ``module`` imported, or ``name`` from it."""

    module: str
    name: str | None
    line: int


@dataclass(frozen=True)
class Module:
    name: str
    path: Path
    tree: ast.Module

    @property
    def rel(self) -> str:
        return str(self.path.relative_to(ROOT))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@lru_cache(maxsize=1)
def modules() -> dict[str, Module]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if ".venv" in path.parts or "__pycache__" in path.parts:
                continue
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            out[_module_name(path)] = Module(_module_name(path), path, tree)
    return out


def imports(module: Module) -> Iterator[Import]:
    """Every import of the module, at any depth, relative ones resolved."""
    is_package = module.path.name == "__init__.py"
    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(alias.name, None, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.name.split(".")
                keep = len(parts) - node.level + (1 if is_package else 0)
                base = ".".join(parts[:keep] + ([base] if base else []))
            for alias in node.names:
                yield Import(base, alias.name, node.lineno)


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__") and name not in PUBLIC_UNDERSCORE


def _own_names(tree: ast.Module) -> set[str]:
    """Names the module defines: functions, classes, assignments, attributes it sets."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.isidentifier():
            names.add(node.value)  # __slots__ entries
    return names


def _in(module: str, packages: tuple[str, ...] | str) -> bool:
    packages = (packages,) if isinstance(packages, str) else packages
    return any(module == p or module.startswith(p + ".") for p in packages)


# --- the rules --------------------------------------------------------------------------
def layer_violations(mods: dict[str, Module] | None = None) -> list[str]:
    out = []
    for mod in (modules() if mods is None else mods).values():
        if _in(mod.name, "vineplan") and not _in(mod.name, WIRING):
            banned: tuple[str, ...] = ("hardware_io", "sims")
        elif _in(mod.name, "sims"):
            banned = ("hardware_io",)
        else:
            continue
        for imp in imports(mod):
            target = imp.module if imp.name is None else f"{imp.module}.{imp.name}"
            if _in(target, banned):
                out.append(f"{mod.rel}:{imp.line}: {mod.name} imports {target} "
                           f"(the layer {mod.name.split('.')[0]} must not import "
                           f"{' or '.join(banned)})")
    return out


def private_uses(mods: dict[str, Module] | None = None) -> list[tuple[str, str, str]]:
    """(module, qualified private name, message) for every use of another's private name."""
    out = []
    for mod in (modules() if mods is None else mods).values():
        own = _own_names(mod.tree)
        aliases: dict[str, str] = {}  # local name -> module it is bound to
        for node in ast.walk(mod.tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    aliases[a.asname or a.name.split(".")[0]] = a.name if a.asname else \
                        a.name.split(".")[0]
        for imp in imports(mod):
            if imp.name is not None:
                aliases.setdefault(imp.name, f"{imp.module}.{imp.name}")
            private = [p for p in ([imp.name] if imp.name else []) + imp.module.split(".")
                       if _is_private(p)]
            if private and imp.module != mod.name:
                qual = imp.module if imp.name is None else f"{imp.module}.{imp.name}"
                message = (f"{mod.rel}:{imp.line}: {mod.name} imports the private name "
                           f"{private[0]!r} ({qual})")
                out.append((mod.name, qual, message))
        for node in ast.walk(mod.tree):
            if not isinstance(node, ast.Attribute) or not _is_private(node.attr):
                continue
            if node.attr in own:
                continue
            base = node.value
            owner = aliases.get(base.id, base.id) if isinstance(base, ast.Name) else \
                ast.unparse(base)
            if isinstance(base, ast.Name) and base.id in aliases and not _in(owner, PACKAGES):
                continue  # another library's own business (argparse._SubParsersAction)
            qual = f"{owner}.{node.attr}"
            message = (f"{mod.rel}:{node.lineno}: {mod.name} uses the private name "
                       f"{node.attr!r} of {owner} ({ast.unparse(node)})")
            out.append((mod.name, qual, message))
    return out


def import_graph() -> dict[str, set[str]]:
    """vineplan module -> the vineplan modules it imports (at any depth)."""
    mods = modules()
    graph: dict[str, set[str]] = {}
    for mod in mods.values():
        if not _in(mod.name, "vineplan"):
            continue
        edges = graph.setdefault(mod.name, set())
        for imp in imports(mod):
            if not _in(imp.module, "vineplan"):
                continue
            sub = f"{imp.module}.{imp.name}" if imp.name else None
            target = sub if sub in mods else imp.module
            if target != mod.name and target in mods:
                edges.add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a closed path ``[a, b, ..., a]``, or None (iterative DFS)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for root in sorted(graph):
        if root in state:
            continue
        stack = [(root, iter(sorted(graph.get(root, ()))))]
        path = [root]
        state[root] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(child) == 1:
                return path[path.index(child):] + [child]
            elif child not in state:
                state[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(graph.get(child, ())))))
    return None


# --- the tests ------------------------------------------------------------------------
def test_the_scan_sees_every_package():
    names = modules()
    for package in PACKAGES:
        assert any(_in(n, package) for n in names), package
    assert "vineplan.network.model" in names and "tests.packaging.test_layers" in names
    # imports inside functions count: network.model imports trimesh only in to_mesh
    assert any(i.module == "trimesh" for i in imports(names["vineplan.network.model"]))


def test_core_never_imports_hardware_or_sims():
    bad = layer_violations()
    assert not bad, "layer violations:\n" + "\n".join(bad)


def test_no_module_uses_another_modules_private_names():
    found = private_uses()
    known = {(m, q) for m, q, _ in found if (m, q) in KNOWN_ELSEWHERE}
    for m, q in sorted(known):
        warnings.warn(f"{m} uses the private name {q}; left to the {KNOWN_ELSEWHERE[(m, q)]}",
                      stacklevel=1)
    stale = sorted(set(KNOWN_ELSEWHERE) - known)
    bad = [msg for m, q, msg in found if (m, q) not in KNOWN_ELSEWHERE]
    assert not bad, "private names used from outside their module:\n" + "\n".join(bad)
    assert not stale, (f"fixed, remove from KNOWN_ELSEWHERE in {Path(__file__).name}: "
                       + ", ".join(f"{m}: {q}" for m, q in stale))


def test_every_error_class_lives_in_errors_py():
    """The project's exceptions are all in vineplan/errors.py (BRIEF: add subclasses there)."""
    error_names = {node.name for node in ast.walk(modules()["vineplan.errors"].tree)
                   if isinstance(node, ast.ClassDef)}
    bad = []
    for mod in modules().values():
        if not _in(mod.name, ("vineplan", "hardware_io", "sims")) or mod.name == "vineplan.errors":
            continue
        for node in ast.walk(mod.tree):
            if not isinstance(node, ast.ClassDef):
                continue
            bases = {ast.unparse(b).split(".")[-1] for b in node.bases}
            if node.name.endswith("Error") or bases & error_names:
                bad.append(f"{mod.rel}:{node.lineno}: {mod.name} defines the exception "
                           f"{node.name} (expected in vineplan/errors.py)")
    assert not bad, "\n".join(bad)


def test_vineplan_import_graph_has_no_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or ())


# --- the checker checks itself on small cases -------------------------------------------
def _fake(name: str, source: str) -> Module:
    path = ROOT / (name.replace(".", "/") + ".py")
    return Module(name, path, ast.parse(source))


@pytest.mark.parametrize("graph, has_cycle", [
    ({"a": {"b"}, "b": {"c"}, "c": set()}, False),
    ({"a": {"b"}, "b": {"a"}}, True),
    ({"a": {"b", "c"}, "b": {"c"}, "c": {"d"}, "d": {"b"}}, True),
    ({"a": {"a2"}, "a2": set(), "b": {"a", "a2"}}, False),
])
def test_find_cycle(graph, has_cycle):
    cycle = find_cycle(graph)
    assert (cycle is not None) == has_cycle
    if cycle:
        assert cycle[0] == cycle[-1] and all(b in graph[a] for a, b in pairwise(cycle))


def test_relative_and_nested_imports_are_resolved():
    mod = _fake("vineplan.network.io", "def f():\n    from .model import x\n    from .. import ik\n")
    assert [(i.module, i.name) for i in imports(mod)] == [("vineplan.network.model", "x"),
                                                         ("vineplan", "ik")]


def test_a_private_use_is_reported_with_module_and_import():
    fake = {"tests.x": _fake("tests.x", "from vineplan.kinematics import _stack\n"
                             "def f(net):\n    return net._pos\n")}
    found = [msg for _, _, msg in private_uses(fake)]
    assert any("tests.x imports the private name '_stack' (vineplan.kinematics._stack)" in m
               for m in found), found
    assert any("private name '_pos' of net (net._pos)" in m for m in found), found


def test_a_layer_violation_is_reported():
    fake = {"vineplan.ik": _fake("vineplan.ik", "def f():\n    import sims.world\n"),
            "vineplan.cli.sim": _fake("vineplan.cli.sim", "import sims.world\n"),
            "sims.world": _fake("sims.world", "from hardware_io import link\n")}
    found = layer_violations(fake)
    assert len(found) == 2, found
    assert "vineplan/ik.py:2: vineplan.ik imports sims.world" in found[0]
    assert "sims.world imports hardware_io.link" in found[1]
