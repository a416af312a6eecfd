"""Runs of a Dict observation (privileged=True) load without unpickling, and ship."""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from irs_gym.validation import ParameterError
from tests.train.conftest import TINY_ENV, TINY_PPO
from train.commands.evaluate import main as irs_eval
from train.commands.train import main as irs_train
from train.evaluation import learned
from train.evaluation.learned import LearnedPolicy, load_run
from train.training.algos import algo_class
from train.training.loading import load_model, load_normalizer
from train.training.policy_files import (
    POLICY_META_FILE,
    SAFE_NORMALIZER_FILE,
    write_safe_files,
)
from train.training.safe_loading import SafeDictNormalizer, load_safe_model

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "docs"))

import publish_pretrained  # noqa: E402

ENV = {**TINY_ENV, "privileged": True, "randomize": "as_built", "speed": (2.0, 4.5)}
CELL = ["--speeds", "3.0", "--maneuvers", "sine", "--conditions", "nominal", "--no-frequency",
        "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def asymmetric_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny PPO run of the asymmetric critic (Dict observation, normalized per key)."""
    from train.training.config import TrainConfig
    from train.training.session import run_training

    out = tmp_path_factory.mktemp("runs") / "asym"
    return Path(
        run_training(
            TrainConfig(
                algo="ppo",
                timesteps=256,
                n_envs=2,
                seed=2,
                env_kwargs=ENV,
                hyperparams={**TINY_PPO, "policy": "AsymmetricMultiInputPolicy"},
                eval_freq=0,
                checkpoint_freq=0,
                out=str(out),
                progress_bar=False,
            )
        )
    )


def dict_observations(space, n: int = 64) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(11)
    return {
        k: (rng.normal(size=(n, *box.shape)) * 3).astype(np.float32)
        for k, box in space.spaces.items()
    }


def test_the_asymmetric_run_loads_from_its_safe_files_as_sb3s_full_load_to_the_bit(
    asymmetric_run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    meta = json.loads((asymmetric_run / POLICY_META_FILE).read_text())
    assert meta["policy"] == "AsymmetricMultiInputPolicy"
    assert meta["observation_space"]["type"] == "Dict"
    assert meta["observation_space"]["keys"] == ["observation", "privileged"]
    capsys.readouterr()
    run = load_run(asymmetric_run)
    assert capsys.readouterr().err == ""  # no trust warning: nothing unpickled
    assert type(run.model).__name__ == "SafeModel"
    assert isinstance(run.normalizer, SafeDictNormalizer)
    full = load_model(algo_class("ppo"), asymmetric_run / "model.zip")
    stats = load_normalizer(asymmetric_run / "vecnormalize.pkl")
    assert type(run.model.policy) is type(full.policy)
    obs = dict_observations(full.observation_space)
    mine, theirs = run.normalizer.normalize_obs(obs), stats.normalize_obs(obs)
    assert sorted(mine) == sorted(theirs)
    for key in mine:
        assert mine[key].dtype == theirs[key].dtype
        np.testing.assert_array_equal(mine[key], theirs[key])
    a, _ = run.model.predict(mine, deterministic=True)
    b, _ = full.predict(theirs, deterministic=True)
    np.testing.assert_array_equal(a, b)
    # As evaluation runs it: the documented (Box) observation, the actor's slot filled.
    box = obs["observation"]
    a, _ = LearnedPolicy(run.model, run.normalizer).predict(box)
    b, _ = LearnedPolicy(full, stats).predict(box)
    np.testing.assert_array_equal(a, b)


def test_a_teacher_multiinputpolicy_rebuilds_from_its_safe_files_to_the_bit(
    tmp_path: Path,
) -> None:
    from stable_baselines3.common.vec_env import VecNormalize

    from train.training.vec_env import make_vec_env

    venv = VecNormalize(make_vec_env("IRS/YawTracking-v1", 2, "native", ENV, seed=0))
    venv.reset()
    kwargs = {"net_arch": {"pi": [16], "vf": [16]}, "log_std_init": -2}
    model = algo_class("ppo")("MultiInputPolicy", venv, seed=4, policy_kwargs=kwargs, **TINY_PPO)
    model.save(str(tmp_path / "model.zip"))
    assert write_safe_files(model, venv, tmp_path)
    assert json.loads((tmp_path / POLICY_META_FILE).read_text())["policy"] == "MultiInputPolicy"
    with np.load(tmp_path / SAFE_NORMALIZER_FILE, allow_pickle=False) as data:
        assert list(data["obs_keys"]) == list(venv.norm_obs_keys)
    safe = load_safe_model(tmp_path)
    full = load_model(algo_class("ppo"), tmp_path / "model.zip")
    obs = dict_observations(venv.observation_space, 16)
    np.testing.assert_array_equal(
        safe.predict(obs, deterministic=True)[0], full.predict(obs, deterministic=True)[0]
    )
    venv.close()


def test_a_policy_class_outside_the_allow_list_gets_no_safe_files(tmp_path: Path) -> None:
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy
    from stable_baselines3.common.vec_env import VecNormalize

    from train.training.vec_env import make_vec_env

    class Elsewhere(MultiInputActorCriticPolicy):
        pass

    venv = VecNormalize(make_vec_env("IRS/YawTracking-v1", 2, "native", ENV, seed=0))
    model = algo_class("ppo")(Elsewhere, venv, seed=0, **TINY_PPO)
    (tmp_path / POLICY_META_FILE).write_text("{}")
    assert not write_safe_files(model, venv, tmp_path)
    assert not (tmp_path / POLICY_META_FILE).exists()
    venv.close()


def name_an_import_path(path: Path) -> None:
    meta = json.loads(path.read_text())
    meta["policy"] = "train.training.asymmetric:AsymmetricActorCriticPolicy"
    path.write_text(json.dumps(meta))


def drop_a_key(path: Path) -> None:
    meta = json.loads(path.read_text())
    meta["observation_space"]["keys"] = ["observation"]
    path.write_text(json.dumps(meta))


def statistics_of_other_keys(path: Path) -> None:
    np.savez(path, obs_keys=np.asarray(["observation", "other"]), obs_mean_0=np.zeros(3),
             obs_var_0=np.ones(3), obs_mean_1=np.zeros(3), obs_var_1=np.ones(3), clip_obs=10.0,
             epsilon=1e-8, norm_obs=True)  # fmt: skip


DAMAGES = {
    "an import path as policy": (POLICY_META_FILE, name_an_import_path, "has no policy"),
    "Dict keys and spaces differ": (POLICY_META_FILE, drop_a_key, "no readable observation_space"),
    "statistics of other keys": (SAFE_NORMALIZER_FILE, statistics_of_other_keys,
                                 "belongs to another run"),
    "truncated npz": (SAFE_NORMALIZER_FILE, lambda p: p.write_bytes(p.read_bytes()[:99]),
                      "holds no readable normalization statistics"),
}  # fmt: skip


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_dict_safe_file_is_one_error_naming_it(
    damage: str, asymmetric_run: Path, tmp_path: Path
) -> None:
    name, spoil, needle = DAMAGES[damage]
    run = Path(shutil.copytree(asymmetric_run, tmp_path / "run"))
    spoil(run / name)
    with pytest.raises(ParameterError, match=needle) as info:
        load_run(run)
    assert str(run / name) in str(info.value)
    assert "\n" not in str(info.value)


def strings(value) -> list[str]:
    if isinstance(value, dict):
        return [s for v in value.values() for s in strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in strings(v)]
    return [value] if isinstance(value, str) else []


def metric_rows(path: Path, label: str) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["policy"] == label]
    return [{k: v for k, v in r.items() if k != "source"} for r in rows]


@pytest.mark.slow
def test_a_published_asymmetric_run_has_no_absolute_path_and_loads_without_its_source(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = tmp_path / "irs_bench_output"
    run = bench / "runs" / "asym_s0"
    hp_file = ROOT / "train" / "hyperparams" / "ppo_asymmetric.yml"
    argv = ["--timesteps", "256", "--eval-freq", "0", "--checkpoint-freq", "0", "--n-envs", "2",
            "--hyperparams-file", str(hp_file),
            "--hyperparams", *(f"{k}={v}" for k, v in TINY_PPO.items()),
            "--env-kwargs", "{episode_length: 1.0}", "--no-progress", "--no-tensorboard",
            "--out", str(run)]  # fmt: skip
    assert irs_train(argv) == 0
    source = read_yaml(run / "config.yaml")
    assert source["resolved"]["run_dir"] == str(run)  # the bench machine's path, before
    assert irs_eval(["--policies", f"asym_s0={run}", *CELL, "--out", str(bench)]) == 0
    package = tmp_path / "pretrained"
    publish_pretrained.publish_pretrained(bench, package, docs_metrics=None)
    shipped = package / "asym_s0"
    config = read_yaml(shipped / "config.yaml")
    assert not [s for s in strings(config) if Path(s).is_absolute()], config
    assert config["resolved"]["run_dir"] == "."
    assert config["irs_train"]["out"] == "."
    assert config["irs_train"]["hyperparams_file"] == "train/hyperparams/ppo_asymmetric.yml"
    assert config["env_kwargs"] == source["env_kwargs"]  # what load_run reads, kept
    for path in shipped.iterdir():  # no file keeps the bench machine's folder
        assert str(tmp_path).encode() not in path.read_bytes(), path
    published = metric_rows(shipped / "metrics.csv", "asym_s0")
    shutil.rmtree(bench)
    monkeypatch.setattr(learned, "PRETRAINED_DIR", package)
    capsys.readouterr()
    loaded = load_run("pretrained:asym_s0")
    assert type(loaded.model).__name__ == "SafeModel"
    assert irs_eval(["--policies", "pretrained:asym_s0", *CELL, "--out", str(tmp_path / "e")]) == 0
    assert "warning" not in capsys.readouterr().err  # nothing unpickled
    got = metric_rows(tmp_path / "e" / "metrics.csv", "asym_s0")
    assert got
    assert got == published


def read_yaml(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


def test_publishing_a_full_benchmark_finds_its_rows_by_source_and_ships_no_absolute_path(
    asymmetric_run: Path, tmp_path: Path
) -> None:
    # irs-bench --full names the folder runs/ppo_asymmetric-randomized-s0 and labels its
    # rows ppo_asymmetric/randomized/s0, their source the folder's path on its machine.
    bench = tmp_path / "bench"
    name = "ppo_asymmetric-randomized-s0"
    shutil.copytree(asymmetric_run, bench / "runs" / name)
    trained_at = "/home/bench/out"
    (bench / "metrics.csv").write_text(
        "policy,kind,source,nrmse\n"
        f"ppo_asymmetric/randomized/s0,learned,{trained_at}/runs/{name},0.25\n"
        "dac,baseline,dac,0.5\n"
    )
    command = f"irs-bench --full --out {trained_at} --hyperparams-file {ROOT}/train/x.yml"
    (bench / "bench.json").write_text(json.dumps({"command": command}))
    index = publish_pretrained.publish_pretrained(bench, tmp_path / "pkg", docs_metrics=None)
    name = "ppo_asymmetric_s0"  # (shipped under the short name)
    assert index["runs"][name]["bench_label"] == "ppo_asymmetric/randomized/s0"
    assert index["source"]["command"] == (
        "irs-bench --full --out out --hyperparams-file train/x.yml"
    )
    with (tmp_path / "pkg" / name / "metrics.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert rows == [
        {"policy": name, "kind": "learned", "source": f"pretrained:{name}", "nrmse": "0.25"}
    ]
    for path in (tmp_path / "pkg").rglob("*"):
        if path.is_file():
            data = path.read_bytes()
            assert str(asymmetric_run.parent).encode() not in data, path
            assert trained_at.encode() not in data, path
    config = read_yaml(tmp_path / "pkg" / name / "config.yaml")
    assert config["resolved"]["run_dir"] == "."  # the folder it was trained in, moved since


def test_a_distilled_student_of_a_teacher_run_loads_from_safe_files_to_the_bit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from train.training.config import TrainConfig
    from train.training.distill import distill
    from train.training.distill_config import DistillConfig
    from train.training.hyperparams import HYPERPARAMS_DIR
    from train.training.session import run_training

    teacher = Path(
        run_training(
            TrainConfig(
                timesteps=128,
                n_envs=2,
                env_kwargs=TINY_ENV,
                hyperparams=TINY_PPO,
                hyperparams_file=str(HYPERPARAMS_DIR / "ppo_teacher.yml"),
                eval_freq=0,
                checkpoint_freq=0,
                out=str(tmp_path / "teacher"),
                progress_bar=False,
                tensorboard=False,
            )
        )
    )
    assert json.loads((teacher / POLICY_META_FILE).read_text())["policy"] == "MultiInputPolicy"
    config = DistillConfig(teacher=str(teacher), out=str(tmp_path / "student"), timesteps=64,
                           history=8, n_envs=2, rollout_steps=16, gradient_steps=1, batch_size=16,
                           net_arch=(8,))  # fmt: skip
    student = Path(distill(config))
    capsys.readouterr()
    for run_dir in (teacher, student):
        run = load_run(run_dir)
        assert capsys.readouterr().err == "", run_dir  # no trust warning
        assert type(run.model).__name__ == "SafeModel"
        full = load_model(algo_class("ppo"), run_dir / "model.zip")
        stats = load_normalizer(run_dir / "vecnormalize.pkl")
        obs = (np.random.default_rng(5).normal(size=(8, run.layout.size)) * 3).astype(np.float32)
        if run_dir == teacher:  # its actor reads the true car: not evaluated as a controller
            with pytest.raises(ParameterError, match="distilled student"):
                LearnedPolicy(run.model, run.normalizer)
            mine, theirs = run.model.policy.state_dict(), full.policy.state_dict()
            assert mine.keys() == theirs.keys()
            assert all(mine[k].equal(theirs[k]) for k in mine)  # the same weights, to the bit
            continue
        a, _ = LearnedPolicy(run.model, run.normalizer).predict(obs)
        b, _ = LearnedPolicy(full, stats).predict(obs)
        np.testing.assert_array_equal(a, b)
