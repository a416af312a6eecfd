"""
Run a sweep on a Ray cluster
============================

``irs-sweep --address`` runs the benchmark's cells as Ray tasks on a running cluster. This
tutorial starts a one-node cluster on this machine, runs a tiny sweep on it (two scripted
controllers, one speed, one maneuver, one seed) and stops the cluster: the same commands
as on a real cluster, where ``ray start`` runs on every node.

Ray 2.61 starts its nodes with token authentication on, so ``ray start --head`` refuses to
start until a token exists::

    Token authentication is enabled but no authentication token was found.
    Run `ray get-auth-token --generate` to create one, then put that token on every
    node of the cluster before starting it.

``ray get-auth-token --generate`` writes one to ``~/.ray/auth_token`` (if there is none
yet); copy that file to every node of a real cluster.
"""

# %%
# Start a head node
# -----------------
# In a shell::
#
#     ray get-auth-token --generate
#     ray start --head --port=6379
#
# Here ``--block`` keeps ``ray start`` in the foreground, so stopping that one process
# (below) stops the node it started, and the ports are free ones of this machine.
import csv
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ray = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
irs_sweep = shutil.which("irs-sweep") or str(Path(sys.executable).with_name("irs-sweep"))


def free_port() -> int:
    """Return a TCP port nobody listens on now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


subprocess.run([ray, "get-auth-token", "--generate"], check=True, capture_output=True)
port = free_port()
work = Path(tempfile.mkdtemp(prefix="irs_ray_tutorial_"))
head = subprocess.Popen(
    [
        ray, "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}",
        "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
        f"--ray-client-server-port={free_port()}", f"--dashboard-agent-listen-port={free_port()}",
        f"--temp-dir={work / 'ray'}",
    ],
    stdout=subprocess.PIPE,
    stderr=subprocess.STDOUT,
    text=True,
)  # fmt: skip
address = f"127.0.0.1:{port}"

# %%
# Wait until the cluster answers ``ray status``, then run the sweep against it. In a
# shell, on the head node::
#
#     irs-sweep --address auto --algos --baselines dac p --speeds 3.0 --maneuvers sine \
#         --eval-conditions nominal --eval-seeds 1 --out /shared/irs/tiny
#
# ``--algos`` with no names trains nothing (the cells are the two controllers'
# evaluations); from another machine use ``--address ray://HEAD:10001`` (Ray Client).
try:
    deadline = time.monotonic() + 120
    while subprocess.run([ray, "status", f"--address={address}"], capture_output=True).returncode:
        if head.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"the Ray head node did not start:\n{head.stdout.read()}")
        time.sleep(2)
    sweep = subprocess.run(
        [
            irs_sweep, "--address", address,
            "--algos", "--baselines", "dac", "p", "--speeds", "3.0", "--maneuvers", "sine",
            "--eval-conditions", "nominal", "--eval-seeds", "1", "--no-progress",
            "--out", str(work / "sweep"),
        ],
        capture_output=True,
        text=True,
    )  # fmt: skip
finally:
    head.terminate()  # ray start --block stops its node on SIGTERM
    head.wait(timeout=120)
out_lines = [line for line in sweep.stdout.splitlines() if line.startswith("irs-sweep")]
print("\n".join(line.replace(str(work), "<out>") for line in out_lines))
if sweep.returncode != 0:
    raise RuntimeError(f"irs-sweep failed ({sweep.returncode}):\n{sweep.stderr}")

# %%
# The cells
# ---------
# Every cell has its record in ``cells/`` and a row in ``cells.csv``: status, attempts, wall
# time, resources, host. Running the same command again skips the finished cells.
with (work / "sweep" / "cells.csv").open() as handle:
    for row in csv.DictReader(handle):
        print(row["cell"], row["status"], row["attempts"], f"{float(row['wall_s']):.1f} s")

# %%
# The results are those ``irs-bench`` writes, from the same report builder.
with (work / "sweep" / "metrics.csv").open() as handle:
    for row in csv.DictReader(handle):
        score = 100 * float(row["nrmse"])
        print(f"{row['policy']:>4} {row['maneuver']} {row['speed']} m/s: NRMSE {score:.3f} %")
shutil.rmtree(work, ignore_errors=True)
