"""The layout docs/design.md draws: packages by role, dependencies one way.

The import graph is read from the sources (every ``import`` and ``from ... import``,
at module level or inside a function), so a lazy import counts as much as any other.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("components", "fmus", "master", "auvtrack", "ssp")
MAX_MODULES = 15   # modules side by side in one package folder

# package -> the project's packages it must never import (docs/design.md, "Layout")
FORBIDDEN = {
    "components": ("fmus", "master", "auvtrack"),
    "fmus": ("master", "auvtrack"),
    "master": ("components", "fmus", "auvtrack", "ssp"),
    "master.ssp": ("master.fmi", "master.workers", "master.run", "master.output",
                   "master.simulation", "master.session"),
    "master.fmi": ("master.ssp", "master.workers", "master.run", "master.output",
                   "master.simulation", "master.session"),
    "master.workers": ("master.ssp", "master.run", "master.output", "master.simulation",
                       "master.session"),
    "master.run": ("master.output", "master.simulation", "master.session"),
    "master.output": ("master.simulation", "master.session"),
    "auvtrack.check": ("master.ssp", "master.run", "master.workers", "master.output",
                       "master.simulation", "master.session", "components"),
}
# third-party packages a layer must not import (components know nothing of FMI)
FORBIDDEN_THIRD_PARTY = {"components": ("fmpy", "pythonfmu"), "master": ("pythonfmu",)}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for package in PACKAGES for p in (ROOT / package).rglob("*.py")
            if "__pycache__" not in p.parts}


def imported_names(path: Path, module: str) -> set[str]:
    """Every name ``path`` imports as a module could be: ``import a.b`` gives ``a.b``,
    ``from a import b`` gives ``a.b`` (``resolve`` makes it ``a`` where ``b`` is no module)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module
            names.update(f"{origin}.{alias.name}" for alias in node.names)
    return names


def resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The project module ``name`` is, or lies in (``a.b.c`` -> ``a.b`` if that is one)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = project_modules()
    edges = {}
    for module, path in modules.items():
        targets = {resolve(n, modules) for n in imported_names(path, module)}
        edges[module] = {t for t in targets if t and t != module}
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle(graph):
    assert cycles(graph) == []


def within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_dependencies_run_one_way(graph):
    wrong = sorted((module, target) for module, targets in graph.items() for target in targets
                   for package, forbidden in FORBIDDEN.items() if within(module, package)
                   for other in forbidden if within(target, other))
    assert wrong == []


def test_no_forbidden_third_party_imports():
    wrong = []
    for module, path in project_modules().items():
        for package, forbidden in FORBIDDEN_THIRD_PARTY.items():
            if within(module, package):
                wrong += [(module, name) for name in imported_names(path, module)
                          if name.split(".")[0] in forbidden]
    assert wrong == []


def test_packages_stay_small_and_say_their_role():
    folders = {p.parent for package in PACKAGES for p in (ROOT / package).rglob("__init__.py")
               if "__pycache__" not in p.parts}
    too_big = {f.relative_to(ROOT).as_posix(): n for f in folders
               if (n := len([p for p in f.glob("*.py") if p.name != "__init__.py"])) > MAX_MODULES}
    assert too_big == {}
    silent = [f.relative_to(ROOT).as_posix() for f in folders
              if not ast.get_docstring(ast.parse((f / "__init__.py").read_text()))]
    assert silent == []


def test_public_names_stay_where_users_find_them():
    import auvtrack
    import master
    from master.session import Session
    from master.simulation import SimulationResult, simulate

    assert (master.simulate, master.SimulationResult, master.Session) == \
        (simulate, SimulationResult, Session)
    assert callable(auvtrack.simulate) and isinstance(auvtrack.Result, type)
    assert isinstance(auvtrack.__version__, str)
