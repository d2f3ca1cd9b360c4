"""Layering of the packages, read from the source: ``scmc`` never imports ``fabrication``, and
no module imports itself back through a chain of imports.

Every import statement counts, wherever it stands (module level, inside a function, under
``TYPE_CHECKING``), and so does ``importlib.import_module("…")`` with a literal name.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("scmc", "fabrication")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def imported_names(path: Path, modules: dict[str, Path]) -> set[str]:
    """Absolute names of the project modules (or packages) that ``path`` imports."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def add(target: str) -> None:
        # the longest prefix that is a module of the project: "scmc.odcp.Packing" -> "scmc.odcp"
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target:
            found.add(target)

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            for alias in node.names:
                add(f"{stem}.{alias.name}")
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", ""))
              in ("import_module", "__import__") and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            target = node.args[0].value
            if target.startswith("."):
                target = package + target
            add(target)
    found.discard(name)
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imported_names(path, modules) for name, path in modules.items()}


def test_the_walk_sees_the_imports(graph):
    # the walk itself: known edges at module level, in a function and through a relative import
    assert "scmc.odcp" in graph["scmc.layout"]
    assert "fabrication.offsets" in graph["fabrication.cli.check"]      # inside run()
    assert "fabrication.writers.step_direct" in graph["fabrication.formats"]
    assert "scmc.model" in graph["fabrication.gridshell"]


def test_scmc_imports_nothing_from_fabrication(graph):
    bad = sorted(f"{m} -> {t}" for m, targets in graph.items() if m.split(".")[0] == "scmc"
                 for t in targets if t.split(".")[0] == "fabrication")
    assert bad == []


def test_writers_never_import_each_other(graph):
    bad = sorted(f"{m} -> {t}" for m, targets in graph.items() if m.startswith("fabrication.writers.")
                 for t in targets if t.startswith("fabrication.writers"))
    assert bad == []


def test_no_import_cycles(graph):
    cycles = []
    state: dict[str, int] = {}      # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                cycles.append(" -> ".join(path[path.index(t):] + [t]))
            elif t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert cycles == []
