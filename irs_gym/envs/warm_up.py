"""Fill numba's disk cache with the kernels of an env, once, before many processes need them.

An env's kernels compile when it is built (most of them), at its first reset
(a randomized driver's draw) and at the first period in which a rate limit
acts (the plant-step loop), and are cached on disk, so a new process loads
them instead of compiling again. On a fresh install the cache is empty, and
processes that start together compile the same kernels side by side: each
worker of SB3's ``SubprocVecEnv`` all of them, each job of a sweep, each
worker of Gymnasium's ``AsyncVectorEnv`` those of the reset and the steps
(it builds one env in the main process first, for the spaces).
:func:`warm_up` compiles them once, in the calling process; the processes
started after it load them. ``train``'s ``make_vec_env`` calls it before it
starts ``SubprocVecEnv`` workers.

From the command line (an image build, a job script)::

    python -m irs_gym.envs.warm_up                       # every registered id
    python -m irs_gym.envs.warm_up IRS/Treadmill-v1

With the cache filled, a call only loads the kernels, as any new env does.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import numpy as np

import irs_gym
from irs_gym.validation import check_choice

__all__ = ["EXTREME_STEPS", "main", "warm_up"]

EXTREME_STEPS = 4
"""Steps taken at the action bounds, alternately, after the first step."""


def warm_up(env_id: str = "IRS/YawTracking-v1", **options: Any) -> float:
    """Compile (or load from numba's cache) every kernel an env of this id and options runs.

    Makes the env, resets it (seed 0), takes one step with a zero action and
    :data:`EXTREME_STEPS` steps at the action bounds, alternately (a command
    that jumps across its range makes the rate limits act, which compiles the
    plant's per-plant-step loop), and closes it. That runs every kernel the
    configuration calls: the reset's draws, the period, the stages, the
    observation. A vector env of the same id and options runs the same
    kernels for the same argument types, at any number of envs.

    Parameters
    ----------
    env_id : str, optional
        A registered id (:data:`irs_gym.ENV_IDS`).
    **options
        The env's options, as ``gymnasium.make(env_id, **options)`` takes them
        (the kernels an env compiles depend on them: the driver, the tires,
        the stages).

    Returns
    -------
    float
        Seconds it took [s] (a few when the kernels compiled, a fraction of
        one when they loaded from the cache).

    Raises
    ------
    ParameterError
        ``env_id`` is not a registered IRS id; an invalid option raises the
        env's own error.
    """
    check_choice(env_id, "env_id", irs_gym.ENV_IDS)
    start = time.perf_counter()
    env = gym.make(env_id, **options)
    try:
        env.reset(seed=0)
        space = env.action_space
        env.step(np.zeros(space.shape, space.dtype))
        for k in range(EXTREME_STEPS):
            bound = (space.high if k % 2 == 0 else space.low).astype(space.dtype)
            _, _, terminated, truncated, _ = env.step(bound)
            if terminated or truncated:
                env.reset()
    finally:
        env.close()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    """Warm the cache for the ids named on the command line (default: every id)."""
    parser = argparse.ArgumentParser(
        prog="python -m irs_gym.envs.warm_up",
        description="Compile the kernels of IRS envs (default options) into numba's disk cache.",
    )
    every = ", ".join(irs_gym.ENV_IDS)
    parser.add_argument(
        "env_ids", nargs="*", metavar="ENV_ID", help=f"registered ids (default: all of {every})"
    )
    args = parser.parse_args(argv)
    unknown = [env_id for env_id in args.env_ids if env_id not in irs_gym.ENV_IDS]
    if unknown:
        parser.error(f"unknown ids {unknown}: the ids are {', '.join(irs_gym.ENV_IDS)}")
    for env_id in args.env_ids or irs_gym.ENV_IDS:
        print(f"{env_id}: ", end="", flush=True)
        print(f"{warm_up(env_id):.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
