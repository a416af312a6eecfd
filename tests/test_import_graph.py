"""The import graph of ``irs_gym``, ``baselines`` and ``train``: no circle, layers import down.

The graph is built from the source files, not by importing them: every
``import`` and ``from ... import`` statement counts, at module level, inside
functions and under ``TYPE_CHECKING`` alike, since each is a dependency a
reader has to follow. An edge goes from a module to the most specific module
of these packages that the statement names: ``from irs_gym.dynamics import
Plant`` names the package ``irs_gym.dynamics`` (its ``__init__`` defines the
name), ``from irs_gym.dynamics import tires`` the submodule
``irs_gym.dynamics.tires``. Importing a submodule also runs its parents'
``__init__``; that is not counted as an edge, or every package that re-exports
its submodules would be a circle. A circle is a set of modules each reachable
from the others; the test prints its members and one cycle through them.

The layer order is ``irs_gym.dynamics`` -> ``irs_gym.envs`` ->
``irs_gym.analysis`` -> ``baselines`` -> ``train`` (:data:`LAYERS`): a module
imports only its own layer and those below (the package root's modules, such
as ``irs_gym.vehicles`` and ``irs_gym.observation``, are below them all).
"""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("irs_gym", "baselines", "train")


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Map each module name of :data:`PACKAGES` to its source file."""
    modules = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


def _named_modules(
    node: ast.Import | ast.ImportFrom, name: str, is_package: bool, modules: dict[str, Path]
) -> list[str]:
    # The dotted names an import statement refers to (absolute): for
    # ``from X import n`` the submodule X.n where there is one, else X.
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level:
        base = name.split(".") if is_package else name.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        prefix = ".".join([*base, node.module] if node.module else base)
    else:
        prefix = node.module or ""
    return [
        f"{prefix}.{alias.name}" if f"{prefix}.{alias.name}" in modules else prefix
        for alias in node.names
    ]


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Return, per module, the modules of the packages it imports (module or function level)."""
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for target in _named_modules(node, name, is_package, modules):
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


def strongly_connected_components(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm (iterative); returns the components of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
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
    return sorted(found)


def one_cycle(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest cycle through the component's first module, as a closed path."""
    start, members = component[0], set(component)
    previous: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for child in sorted(graph[node] & members):
            if child == start:
                path = [node]
                while path[-1] != start:
                    path.append(previous[path[-1]])
                return [*reversed(path), start]
            if child not in previous:
                previous[child] = node
                queue.append(child)
    raise AssertionError(f"{component} is not strongly connected")


def describe_cycles(graph: dict[str, set[str]]) -> list[str]:
    """One line per circle: its members, then one cycle ``a -> b -> ... -> a``."""
    return [
        f"{', '.join(c)}: {' -> '.join(one_cycle(graph, c))}"
        for c in strongly_connected_components(graph)
    ]


def in_package(module: str, package: str) -> bool:
    """Whether ``module`` is ``package`` or inside it."""
    return module == package or module.startswith(package + ".")


# ------------------------------------------------------------ the checks themselves
def test_the_packages_have_no_import_circle():
    cycles = describe_cycles(import_graph(module_files()))
    assert not cycles, "import circles:\n" + "\n".join(cycles)


def test_the_package_root_and_the_analysis_layer_are_in_no_circle():
    circles = strongly_connected_components(import_graph(module_files()))
    caught = [
        c for c in circles if any(m == "irs_gym" or in_package(m, "irs_gym.analysis") for m in c)
    ]
    assert not caught, f"circles through irs_gym or irs_gym.analysis: {caught}"


@pytest.mark.parametrize("lower", ["irs_gym.dynamics", "irs_gym.envs"])
def test_dynamics_and_envs_do_not_import_the_analysis_layer(lower):
    graph = import_graph(module_files())
    upward = sorted(
        f"{module} -> {target}"
        for module, targets in graph.items()
        if in_package(module, lower)
        for target in targets
        if in_package(target, "irs_gym.analysis")
    )
    assert not upward, "imports of the layer above:\n" + "\n".join(upward)


def test_the_analysis_layer_imports_neither_baselines_nor_train():
    graph = import_graph(module_files())
    upward = sorted(
        f"{module} -> {target}"
        for module, targets in graph.items()
        if in_package(module, "irs_gym.analysis")
        for target in targets
        if in_package(target, "baselines") or in_package(target, "train")
    )
    assert not upward, "imports of the layers above:\n" + "\n".join(upward)


LAYERS = ("irs_gym.dynamics", "irs_gym.envs", "irs_gym.analysis", "baselines", "train")
"""The layers, lowest first (``docs/architecture.md`` shows them)."""


def _layer(module: str) -> int | None:
    return next((i for i, layer in enumerate(LAYERS) if in_package(module, layer)), None)


def test_every_layer_imports_only_layers_at_or_below_it():
    graph = import_graph(module_files())
    upward = sorted(
        f"{module} -> {target}"
        for module, targets in graph.items()
        if _layer(module) is not None
        for target in targets
        if _layer(target) is not None and _layer(target) > _layer(module)
    )
    assert not upward, "imports of a layer above:\n" + "\n".join(upward)


# --------------------------------------------------- the graph builder on known trees
def _tree(tmp_path: Path, files: dict[str, str]) -> dict[str, Path]:
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return module_files(tmp_path)


def test_graph_finds_a_circle_through_a_function_level_import(tmp_path):
    modules = _tree(
        tmp_path,
        {
            "irs_gym/__init__.py": "",
            "irs_gym/a.py": "from irs_gym.b import f\n",
            "irs_gym/b.py": "def f():\n    from irs_gym import c\n",
            "irs_gym/c.py": "import irs_gym.a\nfrom irs_gym import NAME\n",
            "train/__init__.py": "",
            "train/d.py": "from irs_gym import a\n",
        },
    )
    graph = import_graph(modules)
    assert graph["irs_gym.b"] == {"irs_gym.c"}  # the submodule, not the package
    assert graph["train.d"] == {"irs_gym.a"}
    assert describe_cycles(graph) == [
        "irs_gym.a, irs_gym.b, irs_gym.c: irs_gym.a -> irs_gym.b -> irs_gym.c -> irs_gym.a"
    ]


def test_graph_resolves_relative_imports_and_ignores_other_packages(tmp_path):
    modules = _tree(
        tmp_path,
        {
            "baselines/__init__.py": "from . import x\nimport numpy\n",
            "baselines/x.py": "from .sub import y\n",
            "baselines/sub/__init__.py": "",
            "baselines/sub/y.py": "from .. import x\n",
        },
    )
    graph = import_graph(modules)
    assert graph["baselines"] == {"baselines.x"}
    assert graph["baselines.x"] == {"baselines.sub.y"}
    assert graph["baselines.sub.y"] == {"baselines.x"}
    assert describe_cycles(graph) == [
        "baselines.sub.y, baselines.x: baselines.sub.y -> baselines.x -> baselines.sub.y"
    ]


def test_graph_without_circles_reports_none(tmp_path):
    modules = _tree(
        tmp_path,
        {"train/__init__.py": "", "train/a.py": "import train.b\n", "train/b.py": "import os\n"},
    )
    assert describe_cycles(import_graph(modules)) == []
