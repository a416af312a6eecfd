"""The sweep's process-pool backend, dependencies between cells, the teacher -> student cell."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
from pathlib import Path
from typing import Any

import pytest

from tests.train.conftest import TINY_PPO
from tests.train.sweep.test_local import metric_rows, records, tiny_spec
from train.sweep.backends import PoolBackend
from train.sweep.cells import expand_cells
from train.sweep.load import load_spec
from train.sweep.run import run_sweep
from train.sweep.spec import Resources

TEACHER_FILE = str(Path(__file__).resolve().parents[3] / "train/hyperparams/ppo_teacher.yml")


def student_spec() -> dict[str, Any]:
    """A tiny teacher on ppo_teacher.yml (2 envs, 256 steps) and its student (64 DAgger steps)."""
    spec = tiny_spec(algos=("ppo",), seeds=(0,))
    spec["algorithms"] = {
        "teacher": {
            "algo": "ppo",
            "hyperparams_file": TEACHER_FILE,
            "hyperparams": dict(TINY_PPO),
            "evaluate": False,
        },
        "student": {
            "algo": "distill",
            "teacher": "teacher",
            "timesteps": 64,
            "hyperparams": {
                "history": 8, "n_envs": 2, "rollout_steps": 16, "batch_size": 16,
                "dataset_size": 256, "net_arch": [16],
            },
        },
    }  # fmt: skip
    spec["baselines"] = []
    return spec


def _interval(out: Path, cell: str) -> tuple[dt.datetime, dt.datetime]:
    record = records(out)[cell]
    return dt.datetime.fromisoformat(record["started"]), dt.datetime.fromisoformat(
        record["finished"]
    )


@pytest.mark.slow
def test_pool_backend_gives_the_local_results_respects_cpus_and_skips_a_failed_dependency(
    tmp_path: Path,
) -> None:
    spec = tiny_spec(algos=("ppo", "broken"), seeds=(0, 1))
    spec["resources"] = {"train": {"num_cpus": 2}}
    pool_out = tmp_path / "pool"
    outcome = run_sweep(
        spec, pool_out, backend="pool", num_cpus=2, report=False, progress=False, verbose=False
    )
    assert outcome.backend == "in a pool of 2 worker process(es) on this machine"
    assert sorted(outcome.failed) == ["train-broken-speed_rand-s0", "train-broken-speed_rand-s1"]
    assert sorted(outcome.blocked) == ["eval-broken-speed_rand-s0", "eval-broken-speed_rand-s1"]
    skipped = records(pool_out)["eval-broken-speed_rand-s0"]
    assert skipped["status"] == "skipped"
    assert skipped["error"] == "skipped: it needs train-broken-speed_rand-s0, which failed"
    assert not (pool_out / "attempts" / "eval-broken-speed_rand-s0").exists()  # never started
    csv_text = (pool_out / "cells.csv").read_text()
    assert "blocked" in csv_text
    assert "which failed" in csv_text
    # A training cell asks for 2 CPUs: the pool of 2 runs one at a time.
    trainings = sorted(_interval(pool_out, f"train-ppo-speed_rand-s{s}") for s in (0, 1))
    assert trainings[0][1] <= trainings[1][0]
    # Every evaluation waited for its training.
    for seed in (0, 1):
        trained = _interval(pool_out, f"train-ppo-speed_rand-s{seed}")[1]
        assert trained <= _interval(pool_out, f"eval-ppo-speed_rand-s{seed}")[0]
    # The same cells in this process give the same numbers.
    spec["algorithms"] = {"ppo": spec["algorithms"]["ppo"]}
    local_out = tmp_path / "local"
    run_sweep(spec, local_out, backend="local", report=False, progress=False, verbose=False)
    assert metric_rows(local_out) == metric_rows(pool_out)


def test_pool_refuses_a_cell_asking_more_cpus_than_it_has(tmp_path: Path) -> None:
    from irs_gym.validation import ParameterError

    spec = load_spec(tiny_spec(algos=("ppo",), seeds=(0,)))
    cell = dataclasses.replace(expand_cells(spec)[0], resources=Resources(num_cpus=3))
    backend = PoolBackend(str(tmp_path), "test", jobs=2)
    try:
        assert backend.slots(cell) == 3
        with pytest.raises(ParameterError, match="asks for 3 CPUs, the pool has 2"):
            backend.check([cell])
    finally:
        backend.shutdown()


def test_student_cell_needs_its_teacher_and_only_the_student_is_evaluated() -> None:
    spec = load_spec(student_spec())
    cells = {c.id: c for c in expand_cells(spec)}
    assert sorted(cells) == [
        "eval-student-speed_rand-s0", "train-student-speed_rand-s0", "train-teacher-speed_rand-s0",
    ]  # fmt: skip
    student = cells["train-student-speed_rand-s0"]
    assert student.depends == ("train-teacher-speed_rand-s0",)
    assert student.payload["teacher_run"] == "teacher-speed_rand-s0"
    assert cells["eval-student-speed_rand-s0"].depends == ("train-student-speed_rand-s0",)
    # The student's fingerprint holds its teacher's: another teacher, another student.
    other = student_spec()
    other["algorithms"]["teacher"]["hyperparams"]["n_epochs"] = 3
    changed = {c.id: c for c in expand_cells(load_spec(other))}
    assert changed["train-student-speed_rand-s0"].fingerprint != student.fingerprint


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"teacher": "nobody"}, "teacher must name another"),
        ({"teacher": None}, "algo distill and teacher go together"),
        ({"hyperparams": {"nope": 1}}, "unknown distillation setting"),
        ({"env_kwargs": {"speed": 3.0}}, "takes its teacher's"),
    ],
)
def test_bad_student_entries_are_refused(change: dict[str, Any], match: str) -> None:
    from irs_gym.validation import ParameterError

    spec = student_spec()
    student = spec["algorithms"]["student"]
    for key, value in change.items():
        if value is None:
            student.pop(key)
        else:
            student[key] = value
    with pytest.raises(ParameterError, match=match):
        load_spec(spec)


@pytest.mark.slow
def test_teacher_trains_then_its_student_is_distilled_and_evaluated(tmp_path: Path) -> None:
    out = tmp_path / "out"
    outcome = run_sweep(
        student_spec(), out, backend="pool", num_cpus=2, report=False, progress=False,
        verbose=False,
    )  # fmt: skip
    assert outcome.complete, outcome.status
    teacher_done = _interval(out, "train-teacher-speed_rand-s0")[1]
    assert teacher_done <= _interval(out, "train-student-speed_rand-s0")[0]
    run = json.loads((out / "cells" / "train-student-speed_rand-s0.json").read_text())["result"]
    assert run["teacher"] == "teacher-speed_rand-s0"
    config = (out / "runs" / "student-speed_rand-s0" / "config.yaml").read_text()
    assert str(out.resolve() / "runs" / "teacher-speed_rand-s0") in config
    assert "privileged" not in json.dumps(records(out)["eval-student-speed_rand-s0"]["result"])
    assert {r["policy"] for r in metric_rows(out)} == {"student/speed_rand/s0"}


def die(root: str) -> dict[str, Any]:
    """A task cell whose worker process dies (as one killed for memory would)."""
    import os

    os._exit(9)


def note(root: str, says: str) -> dict[str, Any]:
    """A task cell that succeeds and says so."""
    return {"says": says}


def _task(name: str, function: str, needs: tuple[str, ...] = (), **kwargs: Any) -> Any:
    from train.sweep.cells import TASK, Cell, fingerprint

    payload = {"function": f"{__name__}:{function}", "kwargs": kwargs}
    return Cell(f"task-{name}", TASK, name, None, None, payload, needs, Resources(),
                fingerprint(payload))  # fmt: skip


@pytest.mark.slow
def test_a_dead_worker_fails_its_cell_skips_its_dependents_and_the_pool_goes_on(
    tmp_path: Path,
) -> None:
    from train.sweep.run import BackendOptions, SweepOutcome, run_cells
    from train.sweep.store import SweepStore

    cells = [
        _task("dies", "die"),
        _task("after", "note", needs=("task-dies",), says="after"),
        _task("fine", "note", says="fine"),
        _task("next", "note", needs=("task-fine",), says="next"),
    ]
    store = SweepStore(tmp_path)
    outcome = SweepOutcome(out=store.root, cells=cells, status={})
    with store.lock():
        state = run_cells(
            cells, store, BackendOptions("pool", num_cpus=2), outcome, max_retries=1,
            progress=False, verbose=False,
        )  # fmt: skip
    assert state == {
        "task-dies": "failed", "task-after": "blocked", "task-fine": "ok", "task-next": "ok",
    }  # fmt: skip
    failed = store.read_record("task-dies")
    assert failed is not None
    assert failed["attempts"] == 2
    assert "BrokenProcessPool" in failed["error"]
    skipped = store.read_record("task-after")
    assert skipped is not None
    assert skipped["error"] == "skipped: it needs task-dies, which failed"
    finished = store.read_record("task-next")
    assert finished is not None
    assert finished["result"] == {"says": "next"}
