"""The compiled functions take records, not long lists of arrays (checked on the source)."""

from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).parents[2] / "irs_gym"
PACKAGES = ("envs", "dynamics")
MOST_ARRAYS = 8
"""Most array parameters a compiled function of those packages may take."""


def _compiled_functions() -> list[tuple[str, ast.FunctionDef]]:
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef) and any(
                    "jit" in ast.unparse(d) or "vectorize" in ast.unparse(d)
                    for d in node.decorator_list
                ):
                    found.append((f"{path.relative_to(ROOT.parent)}:{node.name}", node))
    return found


def _array_parameters(node: ast.FunctionDef) -> list[str]:
    # An array parameter: annotated as an array, or not annotated at all
    # (counted, so that a missing annotation cannot hide one).
    out = []
    for arg in node.args.posonlyargs + node.args.args + node.args.kwonlyargs:
        text = ast.unparse(arg.annotation) if arg.annotation is not None else "NDArray"
        if "NDArray" in text or "ndarray" in text:
            out.append(arg.arg)
    return out


FUNCTIONS = _compiled_functions()


def test_the_packages_have_compiled_functions():
    names = {name.rsplit(":", 1)[1] for name, _ in FUNCTIONS}
    assert {
        "advance_linear",
        "advance_tires",
        "begin",
        "finish",
        "observe",
        "open_loop_fronts",
    } <= names


@pytest.mark.parametrize(("name", "node"), FUNCTIONS, ids=[name for name, _ in FUNCTIONS])
def test_no_compiled_function_takes_more_than_eight_arrays(name, node):
    arrays = _array_parameters(node)
    assert len(arrays) <= MOST_ARRAYS, f"{name} takes {len(arrays)} arrays: {arrays}"


def test_the_check_counts_array_parameters():
    tree = ast.parse("def f(a: NDArray, b: np.ndarray, c: int, d, e: Streams) -> None: ...\n")
    assert _array_parameters(tree.body[0]) == ["a", "b", "d"]
