"""Numba's cache works from a wheel install, as from the editable one.

The kernels are compiled with ``cache=True``: the first process compiles them
and writes numba's cache, the next ones load it. From a wheel the sources sit
in an install folder (site-packages); numba keeps the cache beside them when
it can write there, and in the user's cache folder when it cannot (a
read-only, system-wide install). Both are checked here on a wheel built from
this checkout: a second process compiles nothing.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow

_FIRST_STEP = """
import time
import numpy as np
from numba.core import event
compiled = []
class Compiles(event.Listener):
    def on_start(self, e):
        compiled.append(e.data["dispatcher"].py_func.__qualname__)
    def on_end(self, e):
        pass
event.register("numba:compile", Compiles())
import gymnasium as gym
import irs_gym
import os
# (the wheel's copy, not the checkout's)
assert irs_gym.__file__.startswith(os.environ["WHEEL_SITE"]), irs_gym.__file__
env = gym.make("IRS/YawTracking-v1")
env.reset(seed=0)
env.step(np.zeros(1, np.float32))
print(len(compiled))
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wheel of this checkout (built without build isolation where setuptools can)."""
    out = tmp_path_factory.mktemp("wheel")
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)]
    try:
        import setuptools  # noqa: F401
        import wheel as _wheel  # noqa: F401
    except ImportError:  # (pip then builds it in an isolated environment)
        pass
    else:
        command.insert(4, "--no-build-isolation")
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    (built,) = out.glob("irs_gym-*.whl")
    return built


def _install(wheel: Path, site: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site),
         str(wheel)],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip


def _compiles(site: Path, home: Path) -> int:
    # A new process importing the wheel's copy (from a folder outside the checkout),
    # with its own home (numba's user cache folder) and no NUMBA_CACHE_DIR.
    env = {k: v for k, v in os.environ.items() if k not in {"NUMBA_CACHE_DIR", "PYTHONPATH"}}
    env.update(
        PYTHONPATH=str(site), WHEEL_SITE=str(site), HOME=str(home),
        XDG_CACHE_HOME=str(home / ".cache"),
    )  # fmt: skip
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_STEP], cwd=home, env=env, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    return int(out.stdout.strip().splitlines()[-1])


def test_a_wheel_install_compiles_once_and_then_loads_the_cache(wheel: Path, tmp_path: Path):
    site, home = tmp_path / "site", tmp_path / "home"
    home.mkdir()
    _install(wheel, site)
    assert _compiles(site, home) > 0  # cold: the kernels compile
    assert list((site / "irs_gym").rglob("*.nbi"))  # the cache beside the installed sources
    assert _compiles(site, home) == 0  # the next process loads them all


def test_an_unwritable_wheel_install_caches_in_the_users_cache_folder(wheel: Path, tmp_path: Path):
    # No cache folder can be made beside the sources (a file named __pycache__ in
    # every package folder: unwritable even for root), as in a system-wide install.
    site, home = tmp_path / "site", tmp_path / "home"
    home.mkdir()
    _install(wheel, site)
    for folder in [p for p in (site / "irs_gym").rglob("*") if p.is_dir()] + [site / "irs_gym"]:
        if folder.name == "__pycache__":
            shutil.rmtree(folder)
    for folder in [p for p in (site / "irs_gym").rglob("*") if p.is_dir()] + [site / "irs_gym"]:
        (folder / "__pycache__").write_text("")
    assert _compiles(site, home) > 0
    assert not list(site.rglob("*.nbi"))
    assert list(home.rglob("*.nbi"))  # numba's user-wide cache folder
    assert _compiles(site, home) == 0
