"""``import irs_gym`` registers the envs and loads nothing else; the rest resolves on first use."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import irs_gym
from irs_gym import api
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


HEAVY = ("baselines", "train", "torch", "stable_baselines3")


def test_import_irs_gym_loads_neither_the_controllers_nor_torch_nor_sb3():
    code = (
        "import sys, irs_gym\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r}))\n"
        "print(all(n in dir(irs_gym) for n in irs_gym.API_NAMES))\n"
    )
    assert _fresh(code).splitlines() == ["[]", "True"]


def test_the_controller_names_load_no_torch_and_load_run_loads_it_on_first_use():
    code = (
        "import sys, irs_gym\n"
        "irs_gym.make_policy, irs_gym.list_policies, irs_gym.Policy\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n"
        "irs_gym.load_run\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n"
    )
    before, after = _fresh(code).splitlines()
    assert before == "['baselines']"
    assert after == str(sorted(HEAVY))


def test_api_names_are_the_objects_of_baselines_and_train():
    import baselines
    from baselines.errors import InfeasibleDesignError
    from baselines.policy import Policy, policy_options, register_policy
    from train.commands.evaluate import main as evaluate_main
    from train.commands.train import main as train_main
    from train.evaluation.learned import load_run

    assert irs_gym.make_policy is baselines.make_policy
    assert irs_gym.list_policies is baselines.list_policies
    assert irs_gym.policy_options is policy_options
    assert irs_gym.register_policy is register_policy
    assert irs_gym.Policy is Policy
    assert irs_gym.InfeasibleDesignError is InfeasibleDesignError
    assert irs_gym.load_run is load_run
    assert irs_gym.irs_train is train_main
    assert irs_gym.irs_eval is evaluate_main
    assert set(irs_gym.API_NAMES) == set(api.NAMES)


def test_all_holds_only_names_the_base_install_resolves():
    # ``from irs_gym import *`` must not need the train extra (torch, SB3).
    assert not {n for n in irs_gym.__all__ if n in api.NAMES} - set(api.BASE_NAMES)
    assert set(api.BASE_NAMES) <= set(irs_gym.__all__)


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
