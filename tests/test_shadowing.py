"""A user's ``baselines/`` folder or ``train.py`` does not break the ``irs_gym`` names.

Every test runs a new interpreter in a temporary folder that holds a ``train.py`` and a
``baselines/`` package of the user's own (both fail loudly if imported), with that folder
as the working directory: first on ``sys.path`` for ``python script.py`` and ``python -c``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.train.conftest import TINY_ARGV

ROOT = Path(__file__).resolve().parents[1]


def readme_example() -> str:
    """The Python block of the README's Example section."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Example", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "the README's Example section has no python block"
    return match.group(1)


def user_folder(path: Path, *, loud: bool = True) -> Path:
    """Make ``path`` a user's folder with a ``train.py`` and a ``baselines/`` package."""
    (path / "baselines").mkdir(parents=True)
    if loud:
        (path / "baselines" / "__init__.py").write_text(
            "raise ImportError('the user baselines package was imported')\n"
        )
        (path / "train.py").write_text("raise SystemExit('the user train.py was imported')\n")
    else:
        (path / "baselines" / "__init__.py").write_text("OWNER = 'user'\n")
        (path / "train.py").write_text("OWNER = 'user'\n")
    return path


def run_in(folder: Path, args: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``args`` with ``folder`` as the working directory and this checkout importable."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        args, cwd=folder, env=env, capture_output=True, text=True, timeout=timeout
    )


def test_the_readme_example_runs_beside_a_user_baselines_and_train_py(tmp_path: Path) -> None:
    folder = user_folder(tmp_path / "user")
    script = readme_example() + (
        "\nimport sys\n"
        "print(type(dac).__module__, 'torch' in sys.modules)\n"
        "print(sys.modules['baselines'].__file__)\n"
    )
    assert "import baselines" not in script
    assert "from train" not in script
    (folder / "example.py").write_text(script)
    out = run_in(folder, [sys.executable, "example.py"])
    assert out.returncode == 0, out.stderr
    module, torch_loaded, where = out.stdout.split()[-3:]
    assert module.startswith("baselines.")
    assert torch_loaded == "False"  # make_policy needs neither torch nor SB3
    assert Path(where).resolve() == (ROOT / "baselines" / "__init__.py").resolve()
    # python -c puts the working directory itself first on sys.path.
    out = run_in(folder, [sys.executable, "-c", script])
    assert out.returncode == 0, out.stderr


@pytest.mark.slow
def test_load_run_and_the_programs_run_beside_a_user_baselines_and_train_py(
    tmp_path: Path,
) -> None:
    folder = user_folder(tmp_path / "user")
    script = f"""
import gymnasium as gym
import numpy as np
import irs_gym

status = irs_gym.irs_train(
    ["--algo", "ppo", "--timesteps", "128", "--seed", "0", "--eval-maneuver", "none",
     *{TINY_ARGV!r}, "--out", "runs/tiny"]
)
assert status == 0, status
run = irs_gym.load_run("runs/tiny")
env = gym.make(run.env_id, episode_length=1.0, **run.policy_env_kwargs)
policy = run.policy_for(env)
obs, _ = env.reset(seed=0)
action, _ = policy.predict(obs, None, np.array([True]))
print("action", np.shape(action), env.action_space.contains(np.asarray(action, np.float32)))
"""
    (folder / "tiny.py").write_text(script)
    out = run_in(folder, [sys.executable, "tiny.py"])
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "True", out.stdout


def test_the_console_scripts_run_beside_a_user_baselines_and_train_py(tmp_path: Path) -> None:
    folder = user_folder(tmp_path / "user")
    program = shutil.which("irs-eval", path=str(Path(sys.executable).parent))
    if program is None:
        pytest.skip("irs-eval is not installed beside this interpreter")
    out = run_in(folder, [program, "--help"])
    assert out.returncode == 0, out.stderr
    assert "--policies" in out.stdout


def test_import_baselines_still_finds_the_user_package_when_asked_first(tmp_path: Path) -> None:
    # Two packages cannot share a name in one interpreter: a user's baselines imported
    # first keeps it, and the irs_gym names then say why they cannot load.
    folder = user_folder(tmp_path / "user", loud=False)
    code = (
        "import baselines, irs_gym\n"
        "print(baselines.OWNER)\n"
        "try:\n"
        "    irs_gym.make_policy\n"
        "except ImportError as error:\n"
        "    print('ImportError', error)\n"
    )
    out = run_in(folder, [sys.executable, "-c", code])
    assert out.returncode == 0, out.stderr
    owner, error = out.stdout.splitlines()
    assert owner == "user"
    assert error.startswith("ImportError the module name 'baselines' is already taken")
    assert str(folder.resolve()) in error or str(folder) in error


def test_import_baselines_and_train_after_the_irs_gym_names_are_irs_gym_s(tmp_path: Path) -> None:
    # Existing code that imports the packages by name keeps working in such a folder.
    folder = user_folder(tmp_path / "user", loud=False)
    code = (
        "import irs_gym\n"
        "irs_gym.make_policy\n"
        "import baselines\n"
        "from baselines.policy import make_policy\n"
        "print(make_policy is irs_gym.make_policy, hasattr(baselines, 'OWNER'))\n"
    )
    out = run_in(folder, [sys.executable, "-c", code])
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "False"]
