"""``import irs_gym`` registers the envs and loads nothing else; the rest resolves on first use."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import irs_gym
from irs_gym.analysis import SUBMODULES

ROOT = Path(__file__).resolve().parents[1]


def _fresh(code: str) -> str:
    # Run code in a new interpreter (nothing of irs_gym imported yet) that imports
    # this checkout's packages; return its stdout.
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": path},
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_import_irs_gym_loads_no_submodule_and_still_registers_the_ids():
    code = (
        "import sys, gymnasium, irs_gym\n"
        "print(sorted(m for m in sys.modules if m.startswith('irs_gym.')))\n"
        "print(sorted(k for k in gymnasium.registry if k.startswith('IRS/')))\n"
    )
    loaded, ids = _fresh(code).splitlines()
    assert loaded == "[]"
    assert ids == str(sorted(irs_gym.ENV_IDS + irs_gym.REMOVED_IDS))  # (v0: raises, naming v1)


def test_envs_and_analysis_resolve_on_first_attribute_access():
    code = (
        "import sys, irs_gym\n"
        "env = irs_gym.envs.YawTrackingEnv()\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs.shape == env.observation_space.shape)\n"
        "print('irs_gym.analysis' in sys.modules)\n"
        "print(round(irs_gym.analysis.similitude.pi_groups(irs_gym.get_vehicle('irs2'), 3.0)"
        "['yaw_inertia'], 4))\n"
    )
    assert _fresh(code).splitlines() == ["True", "False", "0.2503"]


def test_gymnasium_make_works_after_a_bare_import():
    code = (
        "import gymnasium, irs_gym\n"
        "env = gymnasium.make('IRS/YawTracking-v1')\n"
        "env.reset(seed=0)\n"
        "obs, reward, terminated, truncated, info = env.step(env.action_space.sample())\n"
        "print(type(env.unwrapped).__name__, isinstance(reward, float))\n"
    )
    assert _fresh(code) == "YawTrackingEnv True"


def test_the_analysis_algebra_does_not_load_the_envs():
    # Every analysis module but env_identification sits below the envs in use.
    algebra = [m for m in SUBMODULES if m != "env_identification"]
    code = (
        "import importlib, sys\n"
        f"for m in {algebra!r}:\n"
        "    importlib.import_module('irs_gym.analysis.' + m)\n"
        "print(sorted(m for m in sys.modules if m.startswith('irs_gym.envs')))\n"
    )
    assert _fresh(code) == "[]"


def test_convenience_names_are_the_objects_of_their_modules():
    from irs_gym.analysis.similitude import pi_groups
    from irs_gym.catalogue import get_vehicle
    from irs_gym.dynamics import BicycleModel, Plant
    from irs_gym.validation import ParameterError

    assert irs_gym.pi_groups is pi_groups
    assert irs_gym.Plant is Plant
    assert irs_gym.BicycleModel is BicycleModel
    assert irs_gym.ParameterError is ParameterError
    assert irs_gym.get_vehicle is get_vehicle


def test_all_and_dir_list_every_public_name_and_each_resolves():
    listed = dir(irs_gym)
    for name in irs_gym.__all__:
        assert name in listed
        assert getattr(irs_gym, name) is not None
    namespace: dict[str, object] = {}
    exec("from irs_gym import *", namespace)
    assert set(irs_gym.__all__) <= set(namespace)


def test_unknown_attributes_raise_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'similitude'"):
        irs_gym.similitude  # noqa: B018 - the old module path is gone
    with pytest.raises(AttributeError, match="no attribute 'identification'"):
        irs_gym.identification  # noqa: B018
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        irs_gym.analysis.nope  # noqa: B018


def test_analysis_lists_its_submodules():
    assert set(SUBMODULES) <= set(dir(irs_gym.analysis))
    for name in SUBMODULES:
        assert getattr(irs_gym.analysis, name).__name__ == f"irs_gym.analysis.{name}"
