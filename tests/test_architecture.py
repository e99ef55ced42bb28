"""The layout holds: layers import downwards only, no cycles, the shipped set is closed, the
package list is whole. Imports inside functions count like module-level ones."""

import ast
import sys

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import pytest

from cosim.tools.sources import SHIPPED_PACKAGES
from tests import REPO

PACKAGE = REPO / "cosim"
#: Which packages of cosim each package may import (besides itself): the architecture, bottom up.
LAYERS = {
    "physics": set(),
    "catalog": {"physics"},
    "fmi": {"physics", "catalog"},
    "master": {"physics"},
    "reference": {"physics"},
    "paper": {"physics", "catalog", "master", "reference"},
    "tools": {"physics", "catalog", "fmi", "master"},
    "sizing": {"physics", "catalog", "master", "reference", "paper", "tools"},
    "cli": {"physics", "catalog", "fmi", "master", "reference", "paper", "tools", "sizing"},
}
#: What the shipped set may import from outside the project (besides the standard library).
SHIPPED_THIRD_PARTY = {"numpy", "pythonfmu", "tomli"}


def module_name(path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(path): path for path in sorted(PACKAGE.rglob("*.py")) if "__pycache__" not in path.parts}


def imports_of(name: str) -> set[str]:
    """Every module ``name`` imports, anywhere in its code (absolute names)."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parent, *([node.module] if node.module else [])])
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names if f"{base}.{alias.name}" in MODULES)
    return found


def project_imports(name: str) -> set[str]:
    """The project modules ``name`` imports (a name that is not a module counts as its package)."""
    resolved = set()
    for imported in imports_of(name):
        while imported and imported not in MODULES:
            imported = imported.rpartition(".")[0]
        if imported and imported != name:
            resolved.add(imported)
    return resolved


def layer(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


def cycles_of(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph`` (module -> imported modules), by Tarjan's algorithm."""
    cycles, index, low, stack, on_stack = [], {}, {}, [], set()

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = [stack.pop()]
            while component[-1] != v:
                component.append(stack.pop())
            on_stack.difference_update(component)
            if len(component) > 1:
                cycles.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for name in graph:
        if name not in index:
            visit(name)
    return cycles


def test_there_are_no_import_cycles():
    assert cycles_of({name: project_imports(name) for name in MODULES}) == []
    assert cycles_of({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]   # the check works


def test_each_layer_imports_only_the_layers_below_it():
    wrong = []
    for name in MODULES:
        own = layer(name)
        if own is None or own == "_fmus":
            continue
        for imported in project_imports(name):
            other = layer(imported)
            if other is not None and other != own and other not in LAYERS[own]:
                wrong.append(f"{name} -> {imported}")
    assert wrong == []


def test_library_code_never_imports_the_command_line():
    assert [f"{name} -> {i}" for name in MODULES if layer(name) != "cli"
            for i in project_imports(name) if layer(i) == "cli"] == []


def outside_the_shipped_set(shipped: set[str], imports: dict[str, set[str]]) -> list[str]:
    """Imports of the ``shipped`` modules that are neither shipped, standard library, numpy nor pythonfmu."""
    outside = []
    for name in sorted(shipped):
        for imported in sorted(imports[name]):
            top = imported.split(".")[0]
            if top == "cosim":
                target = next((m for m in (imported, imported.rpartition(".")[0]) if m in MODULES), imported)
                if target not in shipped:
                    outside.append(f"{name} -> {imported}")
            elif top not in sys.stdlib_module_names and top not in SHIPPED_THIRD_PARTY and top != "__future__":
                outside.append(f"{name} -> {imported}")
    return outside


def test_the_shipped_set_is_closed():
    """Code inside the FMUs imports only the shipped set, the standard library, numpy and pythonfmu."""
    shipped = {name for name in MODULES if name == "cosim" or layer(name) in SHIPPED_PACKAGES}
    assert {"cosim.physics.params", "cosim.fmi.slave", "cosim.catalog.load"} <= shipped
    assert outside_the_shipped_set(shipped, {name: imports_of(name) for name in shipped}) == []
    # the check works: host code or a host-only package imported from shipped code is caught
    assert outside_the_shipped_set({"cosim.physics.params"}, {"cosim.physics.params": {
        "math", "numpy", "cosim.master.ssp", "scipy.integrate"}}) == [
        "cosim.physics.params -> cosim.master.ssp", "cosim.physics.params -> scipy.integrate"]


def test_pyproject_lists_every_package():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = {module_name(path.parent / "__init__.py") for path in PACKAGE.rglob("__init__.py")}
    assert set(config["packages"]) == packages | {"cosim._fmus"}
    assert config["package-dir"] == {"cosim._fmus": "fmus"}


@pytest.mark.parametrize("path", sorted((REPO / "fmus").glob("*/*_fmu.py")), ids=lambda p: p.parent.name)
def test_fmu_scripts_use_only_the_shipped_set(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
    project = {name for name in imported if name.startswith("cosim")}
    assert project and all(layer(name) in SHIPPED_PACKAGES for name in project)
