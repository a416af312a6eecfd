"""The layout of ``train``: subpackages by job, no import circles, no module over 600 lines."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TRAIN = Path(__file__).resolve().parents[2] / "train"


def _modules() -> dict[str, Path]:
    out = {}
    for path in TRAIN.rglob("*.py"):
        name = ".".join(path.relative_to(TRAIN.parent).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    # Modules of train that ``name`` imports (anywhere in it, lazy imports included).
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def test_train_has_no_import_circle() -> None:
    modules = _modules()
    graph = {m: _imports(m, p, modules) for m, p in modules.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            assert state.get(n) != 1, "import circle: " + " -> ".join([*path, m, n])
            if n not in state:
                visit(n, [*path, m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


def test_no_module_of_train_is_over_600_lines() -> None:
    sizes = {str(p.relative_to(TRAIN.parent)): len(p.read_text().splitlines()) for p in
             _modules().values()}  # fmt: skip
    assert {p: n for p, n in sizes.items() if n > 600} == {}


def test_every_console_program_is_a_commands_module_with_main() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    scripts = tomllib.loads((TRAIN.parent / "pyproject.toml").read_text())["project"]["scripts"]
    assert set(scripts) == {"irs-train", "irs-eval", "irs-bench", "irs-sweep", "irs-scale-transfer"}
    for entry in scripts.values():
        module, _, attr = entry.partition(":")
        assert module.startswith("train.commands."), entry
        assert attr == "main", entry
        assert callable(getattr(__import__(module, fromlist=[attr]), attr))
