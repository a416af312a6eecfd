"""Shipped runs: published from a benchmark's output, loaded by name, giving its rows back."""

from __future__ import annotations

import csv
import shutil
import sys
from pathlib import Path

import pytest

from irs_gym.validation import ParameterError
from tests.train.conftest import TINY_ARGV
from train.commands.evaluate import main as irs_eval
from train.commands.train import main as irs_train
from train.evaluation import learned
from train.evaluation.learned import list_pretrained, load_run

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "docs"))

import publish_pretrained  # noqa: E402

CELL = ["--speeds", "3.0", "--maneuvers", "sine", "--conditions", "nominal", "--no-frequency",
        "--no-progress"]  # fmt: skip
"""One cell of the protocol: the sine at 3.0 m/s on the nominal car."""


def metric_rows(path: Path, label: str) -> list[dict[str, str]]:
    """The rows of ``label`` in a ``metrics.csv``, every column but ``source`` (a path)."""
    with path.open(newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["policy"] == label]
    return [{k: v for k, v in r.items() if k != "source"} for r in rows]


def cell(row: dict[str, str]) -> tuple[str, ...]:
    return (row["maneuver"], row["condition"], row["speed"], row["seed"])


@pytest.mark.slow
def test_a_published_run_loads_by_name_and_gives_the_benchmarks_rows_to_the_digit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = tmp_path / "irs_bench_output"
    run = bench / "runs" / "ppo_s0"
    flags = ["--timesteps", "256", "--eval-freq", "0", "--checkpoint-freq", "0"]
    assert irs_train([*flags, *TINY_ARGV, "--out", str(run)]) == 0
    # The "benchmark": its evaluation of the run folder, labelled as irs-bench labels it.
    assert irs_eval(["--policies", f"ppo_s0={run}", *CELL, "--out", str(bench)]) == 0
    package = tmp_path / "pretrained"
    index = publish_pretrained.publish_pretrained(bench, package, docs_metrics=None)
    assert list(index["runs"]) == ["ppo_s0"]
    assert index["runs"]["ppo_s0"]["algo"] == "ppo"
    shipped = sorted(p.name for p in (package / "ppo_s0").iterdir())
    assert not [name for name in shipped if name.endswith((".pkl", ".zip"))], shipped
    assert {"config.yaml", "policy.json", "policy.pt", "vecnormalize.npz"} <= set(shipped)
    monkeypatch.setattr(learned, "PRETRAINED_DIR", package)
    assert list_pretrained() == ["ppo_s0"]
    assert learned.pretrained_index()["runs"]["ppo_s0"]["timesteps"] == 256
    loaded = load_run("pretrained:ppo_s0")
    assert loaded.run_dir == package / "ppo_s0"
    capsys.readouterr()
    assert irs_eval(["--policies", "pretrained:ppo_s0", *CELL, "--out", str(tmp_path / "e")]) == 0
    assert "warning" not in capsys.readouterr().err  # nothing unpickled
    got = metric_rows(tmp_path / "e" / "metrics.csv", "ppo_s0")
    published = metric_rows(bench / "metrics.csv", "ppo_s0")
    assert got
    assert got == published
    assert metric_rows(package / "ppo_s0" / "metrics.csv", "ppo_s0") == published


def test_an_unknown_pretrained_name_is_one_line_naming_the_shipped_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(learned, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(ParameterError, match="none are shipped"):
        load_run("pretrained:ppo_s0")
    for name in ("../runs", "ppo_s0/../../x", ""):
        with pytest.raises(ParameterError, match="no pretrained run"):
            load_run(f"pretrained:{name}")
    assert irs_eval(["--policies", "pretrained:nope", *CELL, "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "no pretrained run 'nope'" in err


def test_publishing_refuses_a_run_without_its_safe_files(tiny_run: Path, tmp_path: Path) -> None:
    bench = tmp_path / "bench"
    run = Path(shutil.copytree(tiny_run, bench / "runs" / "ppo_s0"))
    (bench / "metrics.csv").write_text("policy,kind\nppo_s0,learned\n")
    (run / "policy.json").unlink()
    with pytest.raises(ParameterError, match="retrain"):
        publish_pretrained.publish_pretrained(bench, tmp_path / "pkg", docs_metrics=None)
    assert not (tmp_path / "pkg").exists()


def test_shipped_names_of_quick_and_full_runs() -> None:
    assert publish_pretrained.shipped_name("ppo_s0") == "ppo_s0"
    assert publish_pretrained.shipped_name("ppo_student-randomized-s2") == "ppo_student_s2"
    assert publish_pretrained.shipped_name("ppo-randomized-s10") == "ppo_s10"


def test_a_full_runs_folders_ship_under_short_names_and_its_teacher_stays(
    tiny_run: Path, tmp_path: Path
) -> None:
    bench = tmp_path / "bench"
    shutil.copytree(tiny_run, bench / "runs" / "ppo_student-randomized-s0")
    shutil.copytree(tiny_run, bench / "runs" / "ppo_teacher-randomized-s0")  # trained only
    source = bench / "runs" / "ppo_student-randomized-s0"
    (bench / "metrics.csv").write_text(
        f"policy,kind,source,nrmse\nppo_student/randomized/s0,learned,{source},0.01\n"
    )
    index = publish_pretrained.publish_pretrained(bench, tmp_path / "pkg", docs_metrics=None)
    assert list(index["runs"]) == ["ppo_student_s0"]
    assert index["runs"]["ppo_student_s0"]["bench_label"] == "ppo_student/randomized/s0"
    text = (tmp_path / "pkg" / "ppo_student_s0" / "metrics.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    assert [(r["policy"], r["source"]) for r in rows] == [
        ("ppo_student_s0", "pretrained:ppo_student_s0")
    ]
    assert not (tmp_path / "pkg" / "ppo_teacher_s0").exists()


SHIPPED = list_pretrained()


@pytest.mark.slow
@pytest.mark.skipif(not SHIPPED, reason="no pretrained run is shipped yet (publish_pretrained.py)")
def test_a_shipped_run_gives_its_published_metrics_row_to_the_digit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name = "ppo_s0" if "ppo_s0" in SHIPPED else SHIPPED[0]
    assert irs_eval(["--policies", f"pretrained:{name}", *CELL, "--out", str(tmp_path)]) == 0
    assert "warning" not in capsys.readouterr().err
    got = metric_rows(tmp_path / "metrics.csv", name)
    assert got
    sources = [learned.PRETRAINED_DIR / name / "metrics.csv"]
    docs = ROOT / "docs" / "benchmark" / "latest" / "metrics.csv"
    if (ROOT / "docs").is_dir():  # a checkout: the published table beside the report
        sources.append(docs)
    label = learned.pretrained_index()["runs"].get(name, {}).get("bench_label", name)
    for path in sources:  # the docs table labels the rows as the benchmark did
        rows = metric_rows(path, name if path != docs else label)
        published = [{**r, "policy": name} for r in rows if cell(r) in {cell(g) for g in got}]
        assert published == got, path


def test_a_shipped_run_acts_on_gymnasiums_and_sb3s_vector_envs_as_on_the_native_one() -> None:
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.vec_env import DummyVecEnv

    run = load_run("pretrained:ppo_s0")
    options = {"speed": 3.5, "driver": "sine", **run.policy_env_kwargs}
    native = gym.make_vec("IRS/YawTracking-v1", 2, vectorization_mode="vector_entry_point",
                          **options)  # fmt: skip
    obs, _ = native.reset(seed=0)
    expected, _ = run.policy_for(native).predict(obs, deterministic=True)
    sync = gym.make_vec("IRS/YawTracking-v1", 2, vectorization_mode="sync", **options)
    dummy = DummyVecEnv([lambda: gym.make("IRS/YawTracking-v1", **options)] * 2)
    for venv in (sync, dummy):
        action, _ = run.policy_for(venv).predict(obs, deterministic=True)
        np.testing.assert_array_equal(action, expected)


def test_a_shipped_runs_policy_checks_its_observations_as_a_scripted_one_does() -> None:
    import gymnasium as gym
    import numpy as np

    run = load_run("pretrained:ppo_s0")
    env = gym.make("IRS/YawTracking-v1", **run.policy_env_kwargs)
    obs, _ = env.reset(seed=0)
    policy = run.policy_for(env)
    bad = obs.copy()
    bad[3] = np.nan
    with pytest.raises(ParameterError, match=r"run ppo_s0: observation must be finite, got nan"):
        policy.predict(bad)
    for wrong in (obs[None, None], obs[:-1], None, "obs"):
        with pytest.raises(ParameterError, match="run ppo_s0: observation must"):
            policy.predict(wrong)
    action, _ = policy.predict(obs.astype(np.float64))
    np.testing.assert_array_equal(action, policy.predict(obs)[0])
