"""Loading a run runs no code from its folder; the rebuilt policy acts as SB3's own to the bit."""

from __future__ import annotations

import base64
import contextlib
import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from irs_gym.validation import ParameterError
from train.commands.evaluate import main as irs_eval
from train.evaluation.learned import LearnedPolicy, load_run
from train.training.algos import ALGOS, algo_class
from train.training.loading import load_model, load_normalizer
from train.training.policy_files import (
    POLICY_META_FILE,
    SAFE_NORMALIZER_FILE,
    write_safe_files,
)
from train.training.safe_loading import load_safe_model


class Payload:
    """Unpickled, it runs ``touch <path>``: proof that loading ran code from the folder."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def plant_payloads(run: Path, marker: Path) -> None:
    """Put a code-running pickle in ``vecnormalize.pkl`` and in ``model.zip``'s ``data`` entry."""
    (run / "vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker.with_suffix(".pkl"))))
    path = run / "model.zip"
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    data = json.loads(members["data"])
    payload = base64.b64encode(pickle.dumps(Payload(marker.with_suffix(".zip")))).decode()
    data["observation_space"] = {":type:": "<class 'gymnasium.spaces.box.Box'>",
                                 ":serialized:": payload}  # fmt: skip
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, blob in members.items():
            archive.writestr(name, blob)


EVAL_ARGS = ["--speeds", "3", "--maneuvers", "sine", "--conditions", "nominal", "--seeds", "1",
             "--no-frequency", "--no-progress"]  # fmt: skip


def test_irs_eval_of_a_run_with_pickle_payloads_runs_none_of_them(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    marker = tmp_path / "pwned"
    plant_payloads(run, marker)
    assert irs_eval(["--policies", str(run), *EVAL_ARGS, "--out", str(tmp_path / "out")]) == 0
    assert not marker.with_suffix(".pkl").exists()
    assert not marker.with_suffix(".zip").exists()
    assert "warning" not in capsys.readouterr().err
    # The payloads are real: SB3's pickles run them (what irs-eval did before).
    with pytest.raises(ParameterError):
        load_normalizer(run / "vecnormalize.pkl")
    assert marker.with_suffix(".pkl").exists()
    with contextlib.suppress(ParameterError):  # it fails after the payload ran
        load_model(algo_class("ppo"), run / "model.zip")
    assert marker.with_suffix(".zip").exists()


@pytest.mark.slow
def test_irs_scale_transfer_of_a_run_with_pickle_payloads_runs_none_of_them(
    tiny_run: Path, tmp_path: Path
) -> None:
    from train.commands.scale_transfer import main as irs_scale_transfer

    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    marker = tmp_path / "pwned"
    plant_payloads(run, marker)
    argv = ["--policies", str(run), "--episode-length", "0.5", "--amplitudes", "0.2",
            "--maneuvers", "sine", "--conditions", "nominal", "--tire-model", "linear",
            "--out", str(tmp_path / "out"), "--no-progress"]  # fmt: skip
    assert irs_scale_transfer(argv) == 0
    assert not marker.with_suffix(".pkl").exists()
    assert not marker.with_suffix(".zip").exists()


def test_a_folder_without_the_safe_files_loads_after_a_one_line_trust_warning(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    (run / POLICY_META_FILE).unlink()
    loaded = load_run(run)
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "trust" in err
    assert str(run) in err
    assert type(loaded.model).__name__ == "PPO"


def random_observations(n: int, size: int) -> np.ndarray:
    return (np.random.default_rng(7).normal(size=(n, size)) * 3).astype(np.float32)


def test_the_safe_loaded_run_acts_as_sb3s_full_load_to_the_bit(tiny_run: Path) -> None:
    run = load_run(tiny_run)
    assert type(run.model).__name__ == "SafeModel"
    full = load_model(algo_class("ppo"), tiny_run / "model.zip")
    stats = load_normalizer(tiny_run / "vecnormalize.pkl")
    obs = random_observations(64, run.layout.size)
    np.testing.assert_array_equal(
        run.normalizer.normalize_obs(obs), stats.normalize_obs(obs).astype(np.float32)
    )
    safe_policy = LearnedPolicy(run.model, run.normalizer)
    full_policy = LearnedPolicy(full, stats)
    for deterministic_actor in (True, False):
        if not deterministic_actor:  # SB3's predict path, not the fast actor
            safe_policy.actor = full_policy.actor = None
        a, _ = safe_policy.predict(obs)
        b, _ = full_policy.predict(obs)
        np.testing.assert_array_equal(a, b)
    # best/best_model.zip: its weights entry read with weights_only, the same actions.
    best = load_run(tiny_run, model_file="best/best_model.zip")
    full_best = load_model(algo_class("ppo"), tiny_run / "best" / "best_model.zip")
    a = best.model.predict(obs, deterministic=True)
    b = full_best.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a[0], b[0])


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_every_algorithm_rebuilds_from_its_safe_files_to_the_bit(algo: str, tmp_path: Path) -> None:
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from train.training.envs import make_env
    from train.training.hyperparams import load_hyperparams, resolve_hyperparams

    hp = resolve_hyperparams(load_hyperparams(algo, "IRS/YawTracking-v1"))
    kwargs = {k: v for k, v in hp.algo_kwargs.items() if k in ("policy_kwargs",)}
    env_kwargs = {**hp.env_kwargs, "episode_length": 1.0}
    venv = VecNormalize(DummyVecEnv([lambda: make_env("IRS/YawTracking-v1", env_kwargs)]))
    venv.reset()
    model = algo_class(algo)(hp.policy, venv, seed=1, **kwargs)
    model.save(str(tmp_path / "model.zip"))
    assert write_safe_files(model, venv, tmp_path)
    before = torch.random.get_rng_state()
    safe = load_safe_model(tmp_path)
    assert torch.equal(torch.random.get_rng_state(), before)  # torch's global stream untouched
    full = load_model(algo_class(algo), tmp_path / "model.zip")
    obs = random_observations(16, venv.observation_space.shape[0])
    state_a = state_b = None
    start = np.ones(16, bool)
    for _ in range(3):  # a recurrent policy carries its state across calls
        a, state_a = safe.predict(obs, state_a, start, deterministic=True)
        b, state_b = full.predict(obs, state_b, start, deterministic=True)
        np.testing.assert_array_equal(a, b)
        start = np.zeros(16, bool)
    venv.close()


def other_net_arch(path: Path) -> None:
    meta = json.loads(path.read_text())
    meta["policy_kwargs"]["net_arch"] = [8]
    path.write_text(json.dumps(meta))


def a_callable_as_activation(path: Path) -> None:
    meta = json.loads(path.read_text())
    meta["policy_kwargs"]["activation_fn"] = {"__torch__": "os.system"}
    path.write_text(json.dumps(meta))


DAMAGES = {
    "truncated policy.pt": ("policy.pt", lambda p: p.write_bytes(p.read_bytes()[:300]),
                            "holds no readable policy weights"),
    "a pickle as policy.pt": ("policy.pt", lambda p: p.write_bytes(pickle.dumps(Payload(p))),
                              "holds no readable policy weights"),
    "garbage policy.json": ("policy.json", lambda p: p.write_text("{algo: "),
                            "is not readable JSON"),
    "policy.json of another network": ("policy.json", other_net_arch, "do not fit"),
    "policy.json naming os.system": ("policy.json", a_callable_as_activation,
                                     "name 'os.system' is not allowed"),
    "truncated vecnormalize.npz": ("vecnormalize.npz", lambda p: p.write_bytes(p.read_bytes()[:99]),
                                   "holds no readable normalization statistics"),
    "vecnormalize.npz of another observation size": (
        "vecnormalize.npz",
        lambda p: np.savez(p, obs_mean=np.zeros(5), obs_var=np.ones(5), clip_obs=10.0,
                           epsilon=1e-8, norm_obs=True),
        "holds statistics of observations of shape (5,)"),
}  # fmt: skip


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_safe_file_is_one_line_naming_it(
    damage: str, tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name, spoil, needle = DAMAGES[damage]
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    spoil(run / name)
    assert irs_eval(["--policies", str(run), *EVAL_ARGS, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"'{run / name}'" in err
    assert needle in err
    assert "Traceback" not in err


def test_legacy_statistics_of_another_observation_size_are_one_line_naming_the_file(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from train.training.envs import make_env

    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    for name in (POLICY_META_FILE, SAFE_NORMALIZER_FILE):
        (run / name).unlink()
    other = VecNormalize(DummyVecEnv([lambda: make_env("IRS/YawTracking-v1", {"history": 2})]))
    other.save(str(run / "vecnormalize.pkl"))
    assert irs_eval(["--policies", str(run), *EVAL_ARGS, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2  # the trust warning, the error
    assert "trust" in err[0]
    assert f"'{run / 'vecnormalize.pkl'}'" in err[1]
    assert "belongs to another run" in err[1]
