"""Layering and size of the packages, read from the source: ``scmc`` never imports nor names
``fabrication`` (its commands reach the core's command line as entry points), no module imports
itself back through a chain of imports, and modules and functions stay short enough to read.

Every import statement counts, wherever it stands (module level, inside a function, under
``TYPE_CHECKING``), and so does ``importlib.import_module("…")`` with a literal name.
"""

from __future__ import annotations

import ast
import re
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
    assert "fabrication.offsets" in graph["fabrication.commands.offset_check"]   # inside run()
    assert "fabrication.writers.step_direct" in graph["fabrication.formats"]
    assert "scmc.scmc_mesh" in graph["fabrication.gridshell"]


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


MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
ONE_MODULE = "Kept as one module"      # the docstring's reason for a longer module
# Functions of the core longer than MAX_FUNCTION_LINES, and why they stay whole.
LONG_FUNCTIONS = {
    "scmc.planar_boundary.solve_planar_boundaries":
        "one Gauss-Newton loop on the boundary unknowns; its steps share the factorised system",
    "scmc.checks._check":
        "the table of invariants: one row after another, each a line or two",
    "scmc.net.figure.write_mesh_net_preview": "a figure, drawn panel by panel",
    "scmc.film.triangulation._tube_mesh":
        "the structured lattice between two rings, built and checked in one pass",
    "scmc.film.solve._continue":
        "the continuation loop: predictor, corrector, step control and remeshing on one state",
    "scmc.film.system.newton":
        "Newton with its line search and the refreshed directions, one iterate at a time",
}


def _python_files(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", PACKAGES)
def test_long_modules_say_why(package):
    long = []
    for path in _python_files(package):
        text = path.read_text(encoding="utf-8")
        doc = ast.get_docstring(ast.parse(text)) or ""
        if len(text.splitlines()) > MAX_MODULE_LINES and ONE_MODULE not in doc:
            long.append(f"{path.relative_to(ROOT)}: {len(text.splitlines())} lines")
    assert long == []


def test_core_functions_are_short():
    long = {}
    for path in _python_files("scmc"):
        module = module_name(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long[f"{module}.{node.name}"] = lines
    assert sorted(set(long) - set(LONG_FUNCTIONS)) == []
    assert sorted(set(LONG_FUNCTIONS) - set(long)) == []     # the list names no short function


EXTENSION = re.compile(r"^fabrication$|\bfabrication\.[a-z_]")   # the package or a module of it


def test_the_core_names_no_extension():
    """No string of the core (docstrings and comments aside) names the fabrication package."""
    named = []
    for path in _python_files("scmc"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                      if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef)) and n.body
                      and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and id(node) not in docstrings and EXTENSION.search(node.value)):
                named.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert named == []


def test_the_extensions_are_entry_points():
    """Every command and check the fabrication stage registers is a module that has what the
    core's command line calls."""
    import importlib
    import tomllib

    entry = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    commands, checks = entry["scmc_fab.commands"], entry["scmc_fab.checks"]
    assert sorted(commands) == ["analyse", "export", "nest", "sweep"] and list(checks) == ["offsets"]
    for target in commands.values():
        module = importlib.import_module(target)
        assert callable(module.register) and callable(module.run) and isinstance(module.ORDER, int)
    for target in checks.values():
        module = importlib.import_module(target)
        assert callable(module.add_arguments) and callable(module.prepare) and callable(module.run)
