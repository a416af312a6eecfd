"""
Train PPO and compare it with the DAC
=====================================

Train a PPO policy for a few thousand steps with ``irs-train``, then score it beside the
DAC with ``irs-eval`` on the same grid. The budget here is tiny (8,192 env steps, seconds),
so the policy is far from trained: the point is the workflow. The quick benchmark trains
for many times longer (its budget is in the presets on :doc:`../benchmark/index`, written
from the code).

Both programs are console scripts; ``irs_gym.irs_train(argv)`` and ``irs_gym.irs_eval(argv)``,
called here, are the functions the scripts run, so every call below is also a shell
command.
"""

# %%
# Train
# -----
# In a shell::
#
#     irs-train --algo ppo --timesteps 8192 --speed 2.0 4.5 --out runs/ppo_tutorial
#
# The shipped PPO hyperparameters (``train/hyperparams/ppo.yml``) use 8 envs, 256 steps
# per rollout each, an observation history of 8 and a small initial action noise
# (:ref:`learning-problem`).
import csv
import shutil
import tempfile
from pathlib import Path

import irs_gym

work = Path(tempfile.mkdtemp(prefix="irs_tutorial_"))
run = work / "ppo_tutorial"
status = irs_gym.irs_train(
    [
        "--algo", "ppo", "--timesteps", "8192", "--speed", "2.0", "4.5", "--seed", "0",
        "--eval-maneuver", "none", "--no-progress", "--no-tensorboard", "--out", str(run),
    ]
)  # fmt: skip
print("exit status", status)
print(sorted(p.name for p in run.iterdir()))

# %%
# Evaluate
# --------
# In a shell::
#
#     irs-eval --policies dac ppo=runs/ppo_tutorial --speeds 3.0 3.5 --maneuvers sine \
#         --conditions nominal --seeds 1 --no-frequency --out results/tutorial
#
# ``LABEL=PATH`` names a run folder; the run is evaluated with its own observation options
# and its frozen normalization statistics.
results = work / "eval"
status = irs_gym.irs_eval(
    [
        "--policies", "dac", "p", f"ppo={run}", "--speeds", "3.0", "3.5",
        "--maneuvers", "sine", "--conditions", "nominal", "--seeds", "1",
        "--no-frequency", "--trace-speeds", "--no-progress", "--out", str(results),
    ]
)  # fmt: skip
print("exit status", status)

# %%
# The scores
# ----------
# ``metrics.csv`` has one row per controller x maneuver x condition x speed x seed.
with (results / "metrics.csv").open() as handle:
    rows = list(csv.DictReader(handle))
print(f"{'controller':>12} {'speed':>6} {'NRMSE [%]':>10} {'rear RMS [V]':>13}")
for row in rows:
    print(
        f"{row['policy']:>12} {float(row['speed']):>6.1f} {100 * float(row['nrmse']):>10.3f} "
        f"{float(row['rear_cmd_rms']):>13.4f}"
    )

# %%
# With 8,192 steps the policy has barely started to learn; the quick benchmark's budget
# (the ``timesteps`` of its preset, :doc:`../benchmark/index`) is what its report compares.
# The run folder can be resumed (``irs-train --resume``) or evaluated again with other
# options.
shutil.rmtree(work, ignore_errors=True)
