"""irs-bench ends cleanly: a killed irs-bench leaves no live process; --train-seeds 0 is refused.

Issue 22, defects 13 (irs-bench) and 17.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.train.conftest import session_records
from train.commands.bench import main

ROOT = Path(__file__).resolve().parents[3]


def _children(pid: int) -> set[int]:
    # Live (not zombie) processes whose parent is pid, from /proc.
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize("sig", [signal.SIGTERM])
def test_a_killed_irs_bench_leaves_no_live_process(sig: signal.Signals, tmp_path: Path) -> None:
    argv = ["--out", str(tmp_path / "bench"), "--timesteps", "1000000", "--train-seeds", "1",
            "--no-residual", "--baselines", "p", "--seeds", "1", "--speeds", "3.0",
            "--maneuvers", "sine", "--no-scale-transfer", "--jobs", "2",
            "--no-progress"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    log = tmp_path / "stderr.txt"  # a file: a surviving worker would hold a pipe open
    with log.open("w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, "-m", "train.commands.bench", *argv], cwd=ROOT, env=env,
            stdout=subprocess.DEVNULL, stderr=stderr,
        )  # fmt: skip
    seen: set[int] = set()
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and proc.poll() is None:
            seen |= _children(proc.pid)
            if (tmp_path / "bench" / "runs" / "ppo_s0" / "config.yaml").is_file():
                break  # the workers run: one of them trains
            time.sleep(0.1)
        assert proc.poll() is None, log.read_text()
        seen |= _children(proc.pid)
        assert seen, "irs-bench started no worker"
        time.sleep(1.0)  # the training is under way
        proc.send_signal(sig)
        status = proc.wait(timeout=40)
        end = time.monotonic() + 10
        while time.monotonic() < end and any(_alive(pid) for pid in seen):
            time.sleep(0.1)
        survivors = [pid for pid in seen if _alive(pid)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in seen:  # never leave an orphan behind, whatever failed
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert survivors == []
    assert status == 128 + sig
    assert f"irs-bench: interrupted ({sig.name})" in log.read_text().splitlines()
    # The training in progress saved and recorded itself interrupted (or, stopped while
    # it started, removed what it had made).
    run = tmp_path / "bench" / "runs" / "ppo_s0"
    if (run / "config.yaml").is_file():
        (session,) = session_records(run)
        assert session["status"] == "interrupted"


def test_train_seeds_zero_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "bench"
    assert main(["--train-seeds", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("irs-bench: error: train_seeds")
    assert err.count("\n") == 1
    assert not out.exists()
    assert main(["--full", "--train-seeds", "0", "--out", str(out)]) == 2
    assert "train_seeds" in capsys.readouterr().err
