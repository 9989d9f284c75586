"""The package's floors: no import cycle, and every import goes down.

Every ``import`` statement counts, those in function bodies and under
``TYPE_CHECKING`` included, so that a cycle cannot hide in a late import.
The floors are written once, in ``pyproject.toml``'s import-linter contract;
this test reads them from there, checks them with its own walk of the
syntax trees (no third-party tool needed), and, where import-linter is
installed, runs its contract too.
"""

from __future__ import annotations

import ast
import functools
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ase_sph"


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _modules() -> dict[str, Path]:
    return {_module_name(p)[0]: p for p in sorted(PACKAGE.rglob("*.py"))}


def _resolve(name: str, is_package: bool, level: int, target: str | None) -> str:
    base = name.split(".") if is_package else name.split(".")[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


@functools.cache
def _package_imports() -> dict[str, frozenset[str]]:
    """The package's graph, walked once for the tests of this module."""
    return {name: frozenset(targets) for name, targets in _imports(_modules()).items()}


def _imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Each module's imports of other ase_sph modules, from anywhere in its file."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                source = (_resolve(name, is_package, node.level, node.module)
                          if node.level else node.module or "")
                # "from . import x" may name a module x, or a name of the package.
                targets = [f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules
                           else source for alias in node.names]
            else:
                continue
            for target in targets:
                # The module itself, or the nearest enclosing module that exists.
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target.startswith("ase_sph") and target != name:
                    found.add(target)
        graph[name] = found
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in graph.get(node, ()):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def _floors() -> list[list[str]]:
    """The floors, top first, as the import-linter contract in pyproject.toml names them."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (contract,) = [c for c in config["contracts"] if c["type"] == "layers"]
    root = config["root_package"]
    return [[f"{root}.{m.strip()}" for m in layer.split("|")] for layer in contract["layers"]]


def _floor_of(module: str, floors: list[list[str]]) -> int | None:
    for level, members in enumerate(floors):
        if any(module == m or module.startswith(m + ".") for m in members):
            return level
    return None


def test_no_import_cycle():
    """No set of modules imports itself round, counting imports in function bodies."""
    cycles = _cycles(dict(_package_imports()))
    assert cycles == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_every_module_has_a_floor():
    floors = _floors()
    homeless = [m for m in _modules() if m != "ase_sph" and _floor_of(m, floors) is None]
    assert homeless == [], f"modules on no floor of the contract: {homeless}"


def test_imports_go_down_the_floors():
    """A module imports only from its own floor's module or the floors below."""
    floors = _floors()
    upward = []
    for module, targets in _package_imports().items():
        mine = _floor_of(module, floors)
        if mine is None:
            continue
        for target in targets:
            theirs = _floor_of(target, floors)
            if theirs is not None and theirs < mine:
                upward.append(f"{module} -> {target}")
    assert upward == [], "imports that go up a floor: " + ", ".join(sorted(upward))


def test_the_checks_see_a_cycle_and_an_upward_import():
    """The walk finds a late import in a function body, and Tarjan finds its cycle."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]
    tree = ast.parse("def f():\n    from ..errors import InputError\n")
    (node,) = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert _resolve("ase_sph.io.vtu", False, node.level, node.module) == "ase_sph.errors"


def test_import_linter_contract_holds():
    """The same floors, checked by import-linter, where it is installed."""
    pytest.importorskip("importlinter", reason="import-linter (the test extra) is not installed")
    from importlinter import cli

    assert cli.lint_imports(config_filename=str(ROOT / "pyproject.toml")) == 0
