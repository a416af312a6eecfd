"""Env throughput: irs_gym's envs against Gymnasium's classic-control envs, same run.

Single env: steps per second of ``IRS/YawTracking-v0`` (and the other ids)
against ``Pendulum-v1``, both through ``gymnasium.make`` (so both carry the
same ``TimeLimit``/``OrderEnforcing``/``PassiveEnvChecker`` wrappers), one
fixed in-range action, resetting at episode end. Aim: a YawTracking step
costs at most 1.5x a Pendulum step.

Vector env: env-steps per second of ``gymnasium.make_vec("IRS/YawTracking-v0",
num_envs=N, vectorization_mode="vector_entry_point")`` against Gymnasium's
``CartPoleVectorEnv`` at N = 1, 64, 1024, 4096 (both autoreset). Aim: at
1024 envs at least half of CartPole's env-steps per second, although each
IRS step runs ten 1 ms plant steps.

Each measurement alternates the pair and keeps the best of ``--repeats``
runs, so a loaded machine penalizes both sides alike. Ratios > 1 mean irs_gym
is faster.

Usage::

    OPENBLAS_NUM_THREADS=1 python benchmarks/env_throughput.py [--steps 20000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

import irs_gym
from irs_gym.dynamics import Plant
from irs_gym.dynamics.reference import ReferenceModel

VECTOR_SIZES = (1, 64, 1024, 4096)


def time_single(env: gym.Env, steps: int) -> float:
    """Seconds per step of a single env (fixed action, reset at episode end)."""
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype) + 0.1
    for _ in range(200):  # warm up
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    start = time.process_time()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    return (time.process_time() - start) / steps


def time_vector(env: gym.vector.VectorEnv, steps: int, action: np.ndarray) -> float:
    """Seconds per vector step (autoreset inside)."""
    env.reset(seed=0)
    for _ in range(5):
        env.step(action)
    start = time.process_time()
    for _ in range(steps):
        env.step(action)
    return (time.process_time() - start) / steps


def breakdown(n_envs: int, steps: int, repeats: int) -> dict[str, float]:
    """Seconds per step of the whole env and of its Plant and ReferenceModel steps.

    The plant and the reference are timed as a ``Plant`` and a
    ``ReferenceModel`` of the env's cars stepped on their own with the commands
    the env applied (recorded over the same steps); inside the env both run
    within its one joint product, so "rest" is what the env adds to them.
    """
    if n_envs == 1:
        env = gym.make("IRS/YawTracking-v0")
        action = np.full((1,), 0.1, np.float32)
    else:
        env = gym.make_vec(
            "IRS/YawTracking-v0", num_envs=n_envs, vectorization_mode="vector_entry_point"
        )
        action = np.full((n_envs, 1), 0.1, np.float32)
    core = env.unwrapped.core
    env.reset(seed=0)
    commands, fronts = [], []
    for _ in range(steps):
        out = env.step(action)
        info = out[4]
        # The (saturated) commands the period applied: the Plant re-saturates them alike.
        applied = np.column_stack(
            [np.atleast_1d(info["front_cmd"]), np.atleast_1d(info["rear_cmd"])]
        )
        commands.append(applied)
        fronts.append(applied[:, 0].copy())
        if n_envs == 1 and (out[2] or out[3]):
            env.reset()
    if n_envs == 1:
        total = best(lambda: time_single(env, steps), repeats)
    else:
        total = best(lambda: time_vector(env, steps, action), repeats)

    cfg = core.config
    alone = Plant(core.plant.vehicles, core.plant.speeds, cfg.chain, cfg.substeps)
    model = ReferenceModel(
        [cfg.vehicle] * n_envs,
        core.speed,
        cfg.reference,
        plant_step=cfg.chain.plant_step,
        substeps=cfg.substeps,
        delay=cfg.chain.delay,
    )

    def plant() -> float:
        alone.reset()
        start = time.process_time()
        for c in commands:
            alone.step(c)
        return (time.process_time() - start) / steps

    def reference() -> float:
        model.reset()
        start = time.process_time()
        for f in fronts:
            model.step(f)
        return (time.process_time() - start) / steps

    return {"env": total, "plant": best(plant, repeats), "reference": best(reference, repeats)}


def best(fn: Callable[[], float], repeats: int) -> float:
    """Best of ``repeats`` timings."""
    return min(fn() for _ in range(repeats))


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="single-env steps per timing")
    parser.add_argument(
        "--vector-env-steps",
        type=int,
        default=400_000,
        help="env-steps per vector timing (N steps each; at most --steps, at least 20 steps)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    print(f"irs-gym {irs_gym.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}")
    print(f"\nSingle env, gymnasium.make, steps/s (best of {args.repeats})")
    pendulum = gym.make("Pendulum-v1")
    t_ref = None
    rows = []
    for env_id in irs_gym.ENV_IDS:
        env = gym.make(env_id)
        t_irs = t_pend = np.inf
        for _ in range(args.repeats):
            t_pend = min(t_pend, time_single(pendulum, args.steps))
            t_irs = min(t_irs, time_single(env, args.steps))
        t_ref = t_pend if t_ref is None else min(t_ref, t_pend)
        rows.append((env_id, t_irs, t_pend))
    print(f"  {'env':24s} {'steps/s':>10s} {'Pendulum-v1':>12s} {'cost ratio':>11s}")
    for env_id, t_irs, t_pend in rows:
        print(f"  {env_id:24s} {1 / t_irs:10.0f} {1 / t_pend:12.0f} {t_irs / t_pend:10.2f}x")
    print("  (cost ratio = IRS step time / Pendulum step time; aim for YawTracking: <= 1.5x)")

    print(f"\nVector env, env-steps/s (best of {args.repeats})")
    print(f"  {'N':>5s} {'IRS/YawTracking-v0':>19s} {'CartPoleVectorEnv':>18s} {'ratio':>7s}")
    for n in VECTOR_SIZES:
        steps = max(20, min(args.steps, args.vector_env_steps // n))
        irs = gym.make_vec(
            "IRS/YawTracking-v0", num_envs=n, vectorization_mode="vector_entry_point"
        )
        cart = CartPoleVectorEnv(num_envs=n)
        a_irs = np.full((n, 1), 0.1, np.float32)
        a_cart = np.ones(n, np.int64)
        t_irs = t_cart = np.inf
        for _ in range(args.repeats):
            t_cart = min(t_cart, time_vector(cart, steps, a_cart))
            t_irs = min(t_irs, time_vector(irs, steps, a_irs))
        print(f"  {n:5d} {n / t_irs:19.0f} {n / t_cart:18.0f} {t_cart / t_irs:7.2f}")
        irs.close()
        cart.close()
    print("  (ratio = IRS env-steps/s / CartPole env-steps/s; aim at N = 1024: >= 0.5)")

    print("\nWhere the time goes, IRS/YawTracking-v0 (default random driver), per step")
    print(f"  {'N':>5s} {'env':>10s} {'Plant.step':>11s} {'Reference':>10s} {'rest':>10s}")
    for n, steps in ((1, min(args.steps, 5000)), (1024, 100)):
        t = breakdown(n, steps, args.repeats)
        rest = t["env"] - t["plant"] - t["reference"]
        print(
            f"  {n:5d} {t['env'] * 1e6:8.1f}us {t['plant'] * 1e6:9.1f}us "
            f"{t['reference'] * 1e6:8.1f}us {rest * 1e6:8.1f}us"
        )
    print("  (rest: the env's own code: driver, sensor, reward, observation, info, wrappers;")
    print("  below 0 where the env's step costs less than its Plant stepped on its own)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
