"""irs-sweep on a local Ray with 2 CPUs: the tiny sweep, the same rows in-process, retries.

Ray takes seconds to start, so one test makes every check on one session. The
sweep's own backend starts it, with the project uploaded as the job's working
directory, the way a cluster gets it.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.train.sweep.test_local import attempt_markers, metric_rows, records, tiny_spec
from train.sweep.cells import expand_cells
from train.sweep.load import load_spec
from train.sweep.run import run_sweep

ray = pytest.importorskip("ray")

pytestmark = [
    pytest.mark.slow,
    # Ray's own modules, not ours.
    pytest.mark.filterwarnings("ignore::DeprecationWarning:ray.*"),
    pytest.mark.filterwarnings("ignore::ResourceWarning:ray.*"),
]


@pytest.fixture(scope="module")
def ray_session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """A local Ray with 2 CPUs, started by :class:`RayBackend` (code uploaded)."""
    from train.sweep.backends import RayBackend

    backend = RayBackend(str(tmp_path_factory.mktemp("ray")), "fixture", num_cpus=2, code="upload")
    try:
        assert backend.cpus == 2
        yield
    finally:
        backend.shutdown()
    assert not ray.is_initialized()


def test_ray_sweep_gives_the_in_process_rows_and_retries_raising_cells_and_killed_workers(
    ray_session: None, tmp_path: Path
) -> None:
    # One test, so that one Ray start serves every check (pytest -n 2 splits tests).
    spec = tiny_spec()  # 2 algorithms x 2 seeds, 256 steps, 2 speeds x 2 seeds of `step`
    on_ray = run_sweep(spec, tmp_path / "ray", backend="ray", report=False, progress=False)
    assert on_ray.complete, on_ray.status
    assert on_ray.backend.startswith("as Ray tasks on the Ray session already running")
    found = records(tmp_path / "ray")
    cells = expand_cells(load_spec(spec))
    assert sorted(found) == sorted(c.id for c in cells)
    assert len(cells) == 4 + 4 + 1
    assert all(r["status"] == "ok" and r["attempt"] == 1 for r in found.values())
    assert all(r["resources"] == {"num_cpus": 1.0, "num_gpus": 0.0} for r in found.values())
    markers = [m for c in cells for m in attempt_markers(tmp_path / "ray", c.id)]
    assert len(markers) == len(cells)  # every cell ran once
    assert all("working_dir_files" in m["code"] for m in markers)  # the uploaded project
    assert os.getpid() not in {m["pid"] for m in markers}  # in Ray's worker processes
    rows = metric_rows(tmp_path / "ray")
    labels = {"dac"} | {f"{a}/speed_rand/s{s}" for a in ("ppo", "a2c") for s in (0, 1)}
    assert {r["policy"] for r in rows} == labels
    assert len(rows) == len(labels) * 2  # 2 speeds x the one nominal car

    here = run_sweep(spec, tmp_path / "here", backend="local", report=False, verbose=False)
    assert here.complete
    assert metric_rows(tmp_path / "here") == rows  # every metric, bit for bit

    _raising_cell_and_killed_worker_are_retried(tmp_path / "retry")


def _raising_cell_and_killed_worker_are_retried(out: Path) -> None:
    # A cell that raises fails twice and is recorded; the Ray worker training the other
    # cell is killed mid-training: that attempt fails, the retry finishes the cell.
    spec = tiny_spec(algos=("broken", "ppo"), seeds=(0,))
    spec["baselines"] = []
    spec["timesteps"] = 4096  # long enough to be killed while it trains
    result: dict = {}
    thread = threading.Thread(
        target=lambda: result.update(
            outcome=run_sweep(spec, out, backend="ray", report=False, verbose=False)
        )
    )
    thread.start()
    cell = "train-ppo-speed_rand-s0"
    end = time.monotonic() + 120
    while not attempt_markers(out, cell) and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(0.3)
    os.kill(attempt_markers(out, cell)[0]["pid"], signal.SIGKILL)  # the Ray worker training it
    thread.join(timeout=300)
    assert not thread.is_alive()
    outcome = result["outcome"]
    assert outcome.failed == ["train-broken-speed_rand-s0"]
    assert outcome.blocked == ["eval-broken-speed_rand-s0"]
    assert sorted(outcome.ran) == ["eval-ppo-speed_rand-s0", "train-ppo-speed_rand-s0"]
    broken = records(out)["train-broken-speed_rand-s0"]
    assert broken["attempts"] == 2
    assert "batch_size" in broken["error"]
    assert records(out)[cell]["attempt"] == 2  # the retry finished it
    first, second = attempt_markers(out, cell)
    assert first["attempt"] == 1
    assert "Worker" in first["error"]
    assert "error" not in second
