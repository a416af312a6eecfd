"""irs-sweep without Ray: the tiny sweep in this process, re-runs, retries, a killed sweep."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests.train.conftest import TINY_PPO
from train.evaluation.protocol import TEST_CAR_SEED
from train.sweep.cells import expand_cells
from train.sweep.load import load_spec
from train.sweep.run import run_sweep
from train.sweep.store import SweepStore

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[3]
EVAL_SPEEDS = (3.0, 3.5)
EVAL_SEEDS = 2


def tiny_spec(algos: tuple[str, ...] = ("ppo", "a2c"), seeds: tuple[int, ...] = (0, 1)) -> dict:
    """2 algorithms x 2 seeds, 256 training steps, the nominal car at 2 speeds on the 5 s step."""
    entries = {
        "ppo": {"algo": "ppo", "hyperparams": dict(TINY_PPO)},
        "a2c": {"algo": "a2c", "hyperparams": {"n_steps": 8}},
        # Passes every check before training (a dry run), fails when PPO is built.
        "broken": {"algo": "ppo", "hyperparams": {**TINY_PPO, "batch_size": 1}},
    }
    return {
        "name": "tiny",
        "seeds": list(seeds),
        "timesteps": 256,
        "algorithms": {a: entries[a] for a in algos},
        "training_conditions": {"speed_rand": {"speed": [2.0, 4.5], "episode_length": 1.0}},
        "baselines": ["dac"],
        "evaluation": {
            "speeds": list(EVAL_SPEEDS),
            "maneuvers": ["step"],
            "conditions": ["nominal"],
            "seeds": EVAL_SEEDS,
            "frequency": False,
            "trace_speeds": [3.0],
        },
        "train": {"eval_freq": 0, "checkpoint_freq": 0, "tensorboard": False, "n_envs": 2},
        "max_retries": 1,
    }


def records(out: Path) -> dict[str, dict[str, Any]]:
    """Cell id -> record, read straight from the files."""
    return {p.stem: json.loads(p.read_text()) for p in sorted((out / "cells").glob("*.json"))}


def attempt_markers(out: Path, cell: str) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((out / "attempts" / cell).glob("*.json"))]


def metric_rows(out: Path) -> list[dict[str, Any]]:
    """Every evaluation row of the finished cells (the learned runs' paths dropped)."""
    rows = []
    for record in records(out).values():
        if record["kind"] == "eval" and record["status"] == "ok":
            rows += [
                {k: v for k, v in row.items() if k != "source"} for row in record["result"]["rows"]
            ]
    return sorted(rows, key=lambda r: (r["policy"], r["speed"], r["seed"]))


def test_local_sweep_records_every_cell_once_and_reports_the_seed_groups(tmp_path: Path) -> None:
    import csv

    spec = tiny_spec(algos=("ppo",), seeds=(0, 1))  # the 2-algorithm sweep: test_sweep_ray.py
    out = tmp_path / "local"
    outcome = run_sweep(spec, out, backend="local", progress=False, verbose=False)
    assert outcome.complete
    found = records(out)
    cells = expand_cells(load_spec(spec))
    assert sorted(found) == sorted(c.id for c in cells)
    assert len(cells) == 2 + 2 + 1  # 2 trainings, their evaluations, one baseline
    assert all(r["status"] == "ok" and r["attempt"] == 1 for r in found.values())
    for seed in (0, 1):
        run = out / "runs" / f"ppo-speed_rand-s{seed}"
        assert (run / "model.zip").is_file()
        config = yaml.safe_load((run / "config.yaml").read_text())
        assert config["resolved"]["run_dir"] == str(run)  # not the partial folder
        assert config["irs_train"]["seed"] == seed
        assert config["env_kwargs"]["speed"] == [2.0, 4.5]
    assert not any((out / "runs" / ".partial").iterdir())

    # The evaluation rows: the grid, once.
    labels = ["dac", "ppo/speed_rand/s0", "ppo/speed_rand/s1"]
    keys = [(r["policy"], r["maneuver"], r["speed"], r["seed"]) for r in metric_rows(out)]
    # The nominal car is one car (seeds only draw as-built cars), the first test car seed.
    expected = [(p, "step", u, TEST_CAR_SEED) for p in labels for u in EVAL_SPEEDS]
    assert sorted(keys) == sorted(expected)

    # The report: one line per group, the mean over its 2 training seeds ± the 95 % interval.
    bench = json.loads((out / "bench.json").read_text())
    assert bench["groups"] == {
        "ppo/speed_rand/s0": "ppo/speed_rand",
        "ppo/speed_rand/s1": "ppo/speed_rand",
    }
    assert [t["label"] for t in bench["training"]] == labels[1:]
    report = (out / "report.md").read_text()
    summary = report.split("## Summary")[1].split("\n## ")[0]
    lines = [line for line in summary.splitlines() if line.startswith("| ppo/speed_rand |")]
    assert len(lines) == 1
    assert "±" in lines[0]
    assert "| ppo/speed_rand/s0 |" not in summary
    assert "| ppo/speed_rand/s0 |" in report.split("## Training")[1]  # the runs, one by one
    with (out / "cells.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["cell"] for r in rows] == [c.id for c in cells]
    assert {r["status"] for r in rows} == {"ok"}
    assert {r["device"] for r in rows} == {"cpu"}


def test_rerun_runs_nothing_and_changed_grid_reruns_only_evaluations(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tiny_spec(algos=("a2c",), seeds=(0,))
    out = tmp_path / "out"
    assert run_sweep(spec, out, backend="local", report=False, verbose=False).complete
    before = records(out)
    again = run_sweep(spec, out, backend="local", report=False, verbose=False)
    assert again.ran == []
    assert again.backend == "nothing to run"
    assert records(out) == before
    spec["evaluation"]["speeds"] = [3.0]
    spec["evaluation"]["trace_speeds"] = [3.0]
    third = run_sweep(spec, out, backend="local", report=False, progress=False, verbose=False)
    assert sorted(third.ran) == ["eval-a2c-speed_rand-s0", "eval-baseline-dac"]
    after = records(out)
    assert after["train-a2c-speed_rand-s0"] == before["train-a2c-speed_rand-s0"]  # kept
    assert {r["speed"] for r in metric_rows(out)} == {3.0}
    # --report-only builds the report from the records, running nothing.
    from train.commands.sweep import main

    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    assert main([str(path), "--out", str(out), "--report-only"]) == 0
    assert records(out) == after
    assert "a2c/speed_rand" in (out / "report.md").read_text()
    # --dry-run lists each cell as a run would see it: finished, or to run with --force.
    capsys.readouterr()
    for flags, state in (([], "finished"), (["--force"], "to run")):
        assert main([str(path), "--out", str(out), "--dry-run", *flags]) == 0
        cells_listed = capsys.readouterr().out.splitlines()[1:-1]
        assert cells_listed
        assert all(f"  {state}" in ln for ln in cells_listed), cells_listed


def test_failing_cell_is_retried_then_recorded_without_stopping_the_others(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tiny_spec(algos=("ppo", "broken"), seeds=(0,))
    out = tmp_path / "out"
    outcome = run_sweep(spec, out, backend="local", report=False, progress=False)
    assert outcome.failed == ["train-broken-speed_rand-s0"]
    assert outcome.blocked == ["eval-broken-speed_rand-s0"]
    assert sorted(outcome.ran) == [
        "eval-baseline-dac", "eval-ppo-speed_rand-s0", "train-ppo-speed_rand-s0",
    ]  # fmt: skip
    failed = records(out)["train-broken-speed_rand-s0"]
    assert failed["status"] == "failed"
    assert failed["attempts"] == 2  # 1 + max_retries
    assert all("batch_size" in e["error"] for e in failed["errors"])
    assert "Traceback" in failed["traceback"]
    markers = attempt_markers(out, "train-broken-speed_rand-s0")
    assert [m["attempt"] for m in markers] == [1, 2]
    assert all("batch_size" in m["error"] for m in markers)
    assert records(out)["eval-broken-speed_rand-s0"]["status"] == "skipped"  # with its reason
    assert not (out / "attempts" / "eval-broken-speed_rand-s0").exists()  # never started
    assert not any((out / "runs" / ".partial").iterdir())
    err = capsys.readouterr().out
    assert "one after another in this process" in err
    assert "FAILED after 2 attempt(s)" in err
    # Running it again retries the failed cell only (2 more attempts), nothing else.
    again = run_sweep(spec, out, backend="local", report=False, progress=False, verbose=False)
    assert again.ran == []
    assert again.failed == ["train-broken-speed_rand-s0"]
    assert len(attempt_markers(out, "train-broken-speed_rand-s0")) == 4
    assert len(attempt_markers(out, "train-ppo-speed_rand-s0")) == 1


def test_cli_exits_1_when_a_cell_failed(tmp_path: Path) -> None:
    from train.commands.sweep import main

    spec = tiny_spec(algos=("broken",), seeds=(0,))
    spec["baselines"] = []
    spec["max_retries"] = 0
    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    argv = [str(path), "--backend", "local", "--out", str(tmp_path / "o"), "--no-progress"]
    assert main(argv) == 1


def test_without_ray_the_cells_run_here_and_it_says_so(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import train.sweep.run

    monkeypatch.setattr(train.sweep.run, "ray_available", lambda: False)
    spec = tiny_spec(algos=(), seeds=(0,))
    outcome = run_sweep(spec, tmp_path / "o", report=False, progress=False)
    assert outcome.ran == ["eval-baseline-dac"]
    assert "Ray is not installed (pip install 'irs-gym[sweep]')" in capsys.readouterr().out


def _wait_for_records(out: Path, n: int, proc: subprocess.Popen, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        done = [r for r in records(out).values() if r["status"] == "ok"] if out.is_dir() else []
        if len(done) >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before {n} cells finished: {proc.stderr.read()}")
        time.sleep(0.02)
    pytest.fail(f"fewer than {n} cells finished in {timeout} s")


def test_killed_sweep_restarts_without_running_any_cell_twice(tmp_path: Path) -> None:
    spec = tiny_spec(algos=("ppo",), seeds=(0, 1))
    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "train.commands.sweep", str(path), "--backend", "local"]
    argv += ["--out", str(out), "--no-progress", "--no-report"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        _wait_for_records(out, 2, proc, timeout=120)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    first = records(out)
    finished_first = {c for c, r in first.items() if r["status"] == "ok"}
    invocation_1 = {r["invocation"] for r in first.values()}
    assert len(finished_first) >= 2
    assert len(invocation_1) == 1
    all_cells = {c.id for c in expand_cells(load_spec(spec))}
    assert finished_first < all_cells  # killed midway

    outcome = run_sweep(str(path), out, backend="local", report=False, verbose=False)
    assert outcome.complete
    final = records(out)
    assert set(final) == all_cells  # none missing, one record per cell
    assert set(outcome.ran) == all_cells - finished_first
    for cell in all_cells:
        markers = attempt_markers(out, cell)
        second = [m for m in markers if m["invocation"] not in invocation_1]
        if cell in finished_first:
            assert final[cell] == first[cell]  # not run again
            assert second == []
        else:
            assert len(second) == 1  # run exactly once by the restart
            assert final[cell]["invocation"] == second[0]["invocation"]
    assert not any((out / "runs" / ".partial").iterdir())
    assert SweepStore(out).read_record("train-ppo-speed_rand-s1")["status"] == "ok"


def test_report_only_keeps_what_the_run_recorded_and_a_failed_one_changes_nothing(
    tmp_path: Path,
) -> None:
    from train.commands.sweep import main

    spec = tiny_spec(algos=("broken",), seeds=(0,))
    path, out = tmp_path / "spec.yml", tmp_path / "out"
    path.write_text(yaml.safe_dump(spec))
    assert main([str(path), "--out", str(out), "--backend", "local", "--no-progress"]) == 1
    before_cells = (out / "cells.csv").read_text()
    before = json.loads((out / "bench.json").read_text())
    assert before["sweep"]["blocked"] == ["eval-broken-speed_rand-s0"]
    assert main([str(path), "--out", str(out), "--report-only"]) == 0
    assert (out / "cells.csv").read_text() == before_cells  # blocked, with its reason
    after = json.loads((out / "bench.json").read_text())
    for key in ("blocked", "pending", "backend"):
        assert after["sweep"][key] == before["sweep"][key], key
    assert after["timings_s"] == before["timings_s"]
    # A report of another grid, with no finished evaluation: exit 2, the folder as it was.
    spec["evaluation"]["speeds"] = [3.5]
    path.write_text(yaml.safe_dump(spec))
    assert main([str(path), "--out", str(out), "--report-only"]) == 2
    assert (out / "cells.csv").read_text() == before_cells
