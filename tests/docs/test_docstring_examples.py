"""Every ``Examples`` section of the packages' docstrings runs and prints what it shows.

A figure quoted in an example (a gain, a frequency) is checked against the code
here, so it cannot go stale.
"""

from __future__ import annotations

import doctest
import importlib
import importlib.util
import pkgutil
from pathlib import Path

import pytest

import baselines
import irs_gym
import train


def _modules_with_examples() -> list[str]:
    names = []
    for package in (irs_gym, baselines, train):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            spec = importlib.util.find_spec(info.name)
            if spec is not None and spec.origin and ">>> " in Path(spec.origin).read_text():
                names.append(info.name)
    return sorted(names)


MODULES = _modules_with_examples()


def test_the_packages_have_examples_to_check() -> None:
    assert "irs_gym.dynamics.bicycle" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run_as_shown(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} fail"
