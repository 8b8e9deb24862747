"""The layering of docs/architecture.md: the table there, the import-linter contracts in
pyproject.toml and the package agree, and no module imports itself round a cycle at run
time."""

import pkgutil
import re
import tomllib
from pathlib import Path

import grimp

import stewart_apc

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("stewart_apc", "stewart_apc_drivers", "stewart_apc_strategies")


def contract_layers() -> list[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (layers,) = [c for c in config["contracts"] if c["type"] == "layers"]
    assert layers["containers"] == ["stewart_apc"]
    return layers["layers"]


def documented_layers() -> list[str]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = re.search(r"<!-- layers: top to bottom -->\n```\n(.*?)```", text, re.S)
    assert block, "docs/architecture.md has lost its layer table"
    return block.group(1).strip().splitlines()


def test_the_documented_layers_are_the_checked_ones():
    assert documented_layers() == contract_layers()


def test_every_part_of_the_core_sits_in_a_layer():
    layered = {name.strip() for line in contract_layers() for name in line.split("|")}
    parts = {m.name for m in pkgutil.iter_modules(stewart_apc.__path__)} - {"__main__"}
    assert parts == layered


def strongly_connected(graph: grimp.ImportGraph) -> list[set[str]]:
    """Tarjan's components of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(component)

    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return found


def test_no_import_cycles_deferred_imports_included():
    # Imports under TYPE_CHECKING never run; a type annotation may point back up a module
    # pair (the safe-zone helpers annotate with the problem that calls them).
    graph = grimp.build_graph(*PACKAGES, cache_dir=None, exclude_type_checking_imports=True)
    assert len(graph.modules) > 100
    assert strongly_connected(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    graph = grimp.ImportGraph()
    for a, b in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d")):
        graph.add_import(importer=a, imported=b)
    assert strongly_connected(graph) == [{"p.a", "p.b", "p.c"}]
