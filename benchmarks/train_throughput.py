"""PPO's training throughput beside the raw env throughput, in the same process.

Prints env-steps per second of PPO training (``model.learn``, the rollouts and
the gradient steps together) for two shipped training entries of
``IRS/YawTracking-v1``:

- ``default``: ``train/hyperparams/ppo.yml`` (8 native envs, ``n_steps`` 256,
  minibatches of 256, 10 epochs);
- ``big_batch``: ``train/hyperparams/ppo_big_batch.yml`` (256 native envs,
  ``n_steps`` 64, minibatches of 4096, 5 epochs: the massively parallel PPO of
  Rudin et al., CoRL 2021),

each at 1 and 2 torch threads (``torch.set_num_threads``), on the benchmark's
training env (speeds 2.0-4.5 m/s, the ``as_built`` cars with the sensor arm and
its noise: :data:`train.bench.config.TRAIN_ENV_KWARGS`), and beside each the
raw throughput of the same native vector env (``env.step`` only, random actions,
same number of envs), so that the share of the wall time spent in the env is
read off the two.

Measured as users run it: this script sets no thread variables
(``OMP_NUM_THREADS`` and the like); only ``torch.set_num_threads`` changes,
the setting under test. ``--busy`` keeps another core busy with a spinning
process while measuring (as a second training or a test run would). Each
timing starts after a warm-up of one rollout and its update (the kernels
compiled, the buffers allocated), on a model built as ``irs-train`` builds it
(:mod:`train.training.build`), without its evaluation callback and files.

Usage::

    python benchmarks/train_throughput.py [--timesteps 327680] [--busy]
                                          [--entries default big_batch] [--threads 1 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass

import numpy as np
from env_throughput import other_core_busy  # (benchmarks/, beside this script)

ENTRIES = {"default": None, "big_batch": "ppo_big_batch.yml"}
"""Entry name -> hyperparameter file in ``train/hyperparams`` (None: the shipped ``ppo.yml``)."""

ENV_ID = "IRS/YawTracking-v1"


@dataclass(frozen=True)
class Row:
    """One measurement.

    Attributes
    ----------
    entry : str
        Training entry.
    n_envs, batch_size, threads : int
        Its envs, its minibatch size, the torch threads.
    train_rate : float
        PPO's training throughput [env steps/s].
    env_rate : float
        The raw vector env's throughput, ``env.step`` only [env steps/s].
    """

    entry: str
    n_envs: int
    batch_size: int
    threads: int
    train_rate: float
    env_rate: float


def _config(entry: str) -> object:
    from train.bench.config import TRAIN_ENV_KWARGS
    from train.training.config import TrainConfig
    from train.training.hyperparams import HYPERPARAMS_DIR

    name = ENTRIES[entry]
    return TrainConfig(
        algo="ppo",
        env_id=ENV_ID,
        env_kwargs=dict(TRAIN_ENV_KWARGS),
        hyperparams_file=None if name is None else str(HYPERPARAMS_DIR / name),
        eval_freq=0,
        progress_bar=False,
        tensorboard=False,
    )


def train_rate(entry: str, threads: int, timesteps: int) -> tuple[float, int, int, dict]:
    """PPO's training throughput of an entry [env steps/s], its n_envs, batch and env options."""
    import torch

    from train.training.algos import algo_class
    from train.training.build import resolved_hyperparams, training_env_kwargs, wrap_vec_env
    from train.training.vec_env import make_vec_env

    config = _config(entry)
    hp = resolved_hyperparams(config)
    env_kwargs = training_env_kwargs(config, hp)
    torch.set_num_threads(threads)
    venv = make_vec_env(ENV_ID, hp.n_envs, "native", env_kwargs, seed=0)
    venv = wrap_vec_env(venv, config, hp, env_kwargs, training=True)
    model = algo_class("ppo")(hp.policy, venv, seed=0, device="cpu", **hp.algo_kwargs)
    rollout = hp.n_envs * model.n_steps
    model.learn(total_timesteps=rollout)  # warm-up: one rollout and its update
    steps = max(rollout, timesteps // rollout * rollout)
    start_steps = model.num_timesteps
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    done = model.num_timesteps - start_steps
    venv.close()
    return done / elapsed, hp.n_envs, int(model.batch_size), env_kwargs


def env_rate(n_envs: int, env_kwargs: dict, timesteps: int) -> float:
    """The native vector env's throughput, ``env.step`` only [env steps/s]."""
    from train.training.envs import make_native_vector_env

    env = make_native_vector_env(ENV_ID, n_envs, env_kwargs, same_step=True)
    rng = np.random.default_rng(0)
    steps = max(200, timesteps // n_envs)
    actions = rng.uniform(-1, 1, (steps, n_envs, 1)).astype(np.float32)
    env.reset(seed=list(range(n_envs)))
    for a in actions[:20]:  # warm-up
        env.step(a)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    elapsed = time.perf_counter() - start
    env.close()
    return steps * n_envs / elapsed


def measure(entries: list[str], threads: list[int], timesteps: int) -> list[Row]:
    """Every (entry, threads) measurement, the env's beside each."""
    rows = []
    for entry in entries:
        for t in threads:
            rate, n_envs, batch, env_kwargs = train_rate(entry, t, timesteps)
            raw = env_rate(n_envs, env_kwargs, timesteps)
            rows.append(Row(entry, n_envs, batch, t, rate, raw))
            print(f"  {entry}, {t} thread(s): {rate:,.0f} env-steps/s", file=sys.stderr)
    return rows


def render(rows: list[Row], busy: bool, timesteps: int) -> str:
    """The rows as a Markdown table, with the winner of each entry's thread setting."""
    lines = [
        f"PPO training throughput on {ENV_ID} (as_built training env), "
        f"{'other core busy' if busy else 'other core idle'}, ~{timesteps:,} timed steps each",
        "",
        "| entry | n_envs | batch | torch threads | PPO [env-steps/s] | env.step only "
        "[env-steps/s] | env share of wall time |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.entry} | {r.n_envs} | {r.batch_size} | {r.threads} | {r.train_rate:,.0f} | "
            f"{r.env_rate:,.0f} | {r.train_rate / r.env_rate:.1%} |"
        )
    lines.append("")
    for entry in dict.fromkeys(r.entry for r in rows):
        mine = [r for r in rows if r.entry == entry]
        best = max(mine, key=lambda r: r.train_rate)
        lines.append(f"{entry}: fastest with {best.threads} torch thread(s)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Parse the options, measure, print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--timesteps", type=int, default=327_680,
        help="timed training steps per measurement, rounded down to whole rollouts "
        "(default %(default)s: 20 big-batch rollouts)",
    )  # fmt: skip
    p.add_argument("--entries", nargs="+", default=list(ENTRIES), choices=list(ENTRIES))
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="torch threads")
    p.add_argument("--busy", action="store_true", help="keep another core busy while measuring")
    args = p.parse_args(argv)
    if args.timesteps < 1 or any(t < 1 for t in args.threads):
        p.error("--timesteps and --threads must be >= 1")
    with other_core_busy(args.busy):
        rows = measure(args.entries, args.threads, args.timesteps)
    print(render(rows, args.busy, args.timesteps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
