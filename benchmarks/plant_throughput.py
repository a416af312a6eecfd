"""Plant throughput: plant-steps per second of irs_gym's Plant against references.

One control step of the Plant is ``substeps = 10`` plant steps of 1 ms. The
script times ``Plant.step`` at batch 1 and batch 4096 and, in the same run and
on the same workload (same number of envs and plant steps, same 8-state
chain), reference computations:

- ``numpy loop``: the plainest exact simulator, one ZOH update
  ``x <- x Phi^T + u Gamma^T`` per 1 ms plant step with the 15-step delay as
  an index shift (no saturation, no rate limit; one shared car);
- ``numpy einsum``: the same per plant step with per-env matrices
  (``einsum("nij,nj->ni")``), as a Plant with per-env vehicles must do;
- ``scipy dlsim`` and ``control forced_response`` (continuous model, held
  input) over the same horizon, batch 1 only (they simulate one system).

Ratios are reference time / Plant time (> 1: the Plant is faster). The Plant
(the compiled per-env period of :mod:`irs_gym.dynamics.period`) is timed with
gentle commands (the rate limit never engages) and with aggressive commands
(the rate limit engages in every env). Last, the cost of a speed change to
speeds the parameter cache has not seen (one stacked matrix exponential).

Usage (no thread variables needed: the period uses no BLAS)::

    python benchmarks/plant_throughput.py [--control-steps-1 2000] [--control-steps-4096 100]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
import scipy.signal

import irs_gym
from irs_gym.dynamics import ChainConfig, Plant, chain_matrices
from irs_gym.dynamics.zoh import zoh

SUBSTEPS = 10
PLANT_STEP = 0.001
DELAY_STEPS = 15


@dataclass
class Args:
    """Command-line arguments.

    Attributes
    ----------
    control_steps_1 : int
        Control steps timed at batch 1.
    control_steps_4096 : int
        Control steps timed at batch 4096.
    repeats : int
        Timing repeats; the best is reported.
    """

    control_steps_1: int = 2000
    control_steps_4096: int = 100
    repeats: int = 3


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """Best CPU (process) time of ``fn()`` over ``repeats`` runs [s]."""
    best = np.inf
    for _ in range(repeats):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def plant_run(n_envs: int, commands: np.ndarray, config: ChainConfig) -> Callable[[], None]:
    vehicle = irs_gym.get_vehicle("irs2")
    plant = Plant([vehicle] * n_envs, 3.0, config, substeps=SUBSTEPS)

    def go() -> None:
        plant.reset()
        for c in commands:
            plant.step(c)

    return go


def numpy_loop(n_envs: int, commands: np.ndarray) -> Callable[[], None]:
    A, B = chain_matrices(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig.linear())
    phi, gamma = zoh(A, B, PLANT_STEP)
    phi_t, gamma_t = phi.T.copy(), gamma.T.copy()
    held = np.repeat(commands, SUBSTEPS, axis=0)  # (n_plant_steps, n_envs, 2)
    zeros = np.zeros_like(held[0])

    def go() -> None:
        x = np.zeros((n_envs, 8))
        for k in range(held.shape[0]):
            u = held[k - DELAY_STEPS] if k >= DELAY_STEPS else zeros
            x = x @ phi_t + u @ gamma_t

    return go


def numpy_einsum(n_envs: int, commands: np.ndarray) -> Callable[[], None]:
    A, B = chain_matrices(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig.linear())
    phi, gamma = zoh(A, B, PLANT_STEP)
    phis = np.broadcast_to(phi, (n_envs, 8, 8)).copy()
    gammas = np.broadcast_to(gamma, (n_envs, 8, 2)).copy()
    held = np.repeat(commands, SUBSTEPS, axis=0)
    zeros = np.zeros_like(held[0])

    def go() -> None:
        x = np.zeros((n_envs, 8))
        for k in range(held.shape[0]):
            u = held[k - DELAY_STEPS] if k >= DELAY_STEPS else zeros
            x = np.einsum("nij,nj->ni", phis, x) + np.einsum("nij,nj->ni", gammas, u)

    return go


def scipy_dlsim(commands: np.ndarray) -> Callable[[], None]:
    A, B = chain_matrices(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig.linear())
    phi, gamma = zoh(A, B, PLANT_STEP)
    system = (phi, gamma, np.eye(8), np.zeros((8, 2)), PLANT_STEP)
    held = np.repeat(commands[:, 0], SUBSTEPS, axis=0)
    delayed = np.vstack([np.zeros((DELAY_STEPS, 2)), held[:-DELAY_STEPS]])

    def go() -> None:
        scipy.signal.dlsim(system, delayed)

    return go


def control_forced_response(commands: np.ndarray) -> Callable[[], None]:
    A, B = chain_matrices(irs_gym.get_vehicle("irs2"), 3.0, ChainConfig.linear())
    sys = control.ss(A, B, np.eye(8), np.zeros((8, 2)))
    held = np.repeat(commands[:, 0], SUBSTEPS, axis=0)
    delayed = np.vstack([np.zeros((DELAY_STEPS, 2)), held[:-DELAY_STEPS]])
    times = PLANT_STEP * np.arange(delayed.shape[0])

    def go() -> None:
        # Linear interpolation between 1 ms samples: the same work per plant
        # step as a held input (one expm, one update per step).
        control.forced_response(sys, times, delayed.T)

    return go


def report(n_envs: int, control_steps: int, repeats: int) -> None:
    rng = np.random.default_rng(0)
    gentle = rng.uniform(-0.05, 0.05, size=(control_steps, n_envs, 2))
    aggressive = rng.choice([-3.0, 3.0], size=(control_steps, n_envs, 2))
    plant_steps = n_envs * control_steps * SUBSTEPS
    rows: list[tuple[str, float]] = []
    plant_gentle = best_time(plant_run(n_envs, gentle, ChainConfig()), repeats)
    rows.append(("Plant, full chain, rate limit idle", plant_gentle))
    rows.append(
        (
            "Plant, full chain, rate limit engaged",
            best_time(plant_run(n_envs, aggressive, ChainConfig()), repeats),
        )
    )
    rows.append(
        ("Plant, linear chain", best_time(plant_run(n_envs, gentle, ChainConfig.linear()), repeats))
    )
    rows.append(("ref: numpy loop (shared car)", best_time(numpy_loop(n_envs, gentle), repeats)))
    rows.append(
        ("ref: numpy einsum (per-env cars)", best_time(numpy_einsum(n_envs, gentle), repeats))
    )
    if n_envs == 1:
        rows.append(("ref: scipy.signal.dlsim", best_time(scipy_dlsim(gentle), repeats)))
        rows.append(
            ("ref: control.forced_response", best_time(control_forced_response(gentle), repeats))
        )
    print(
        f"\nbatch {n_envs}: {control_steps} control steps x {SUBSTEPS} plant steps "
        f"= {plant_steps:,} env-plant-steps, best of {repeats}"
    )
    print(f"{'computation':40s} {'time [s]':>10s} {'plant-steps/s':>15s} {'ref / Plant idle':>17s}")
    for name, seconds in rows:
        print(
            f"{name:40s} {seconds:10.4f} {plant_steps / seconds:15,.0f} "
            f"{seconds / plant_gentle:17.2f}"
        )


def report_speed_change(n_envs: int) -> None:
    """Time a speed change to distinct, never-seen speeds (cache misses) vs a seen one."""
    vehicle = irs_gym.get_vehicle("irs2")
    plant = Plant([vehicle] * n_envs, 3.0)
    fresh = np.random.default_rng(n_envs).uniform(2.5, 3.5, size=n_envs)
    start = time.process_time()
    plant.set_speeds(fresh)
    miss = time.process_time() - start
    plant.set_speeds(3.0)
    start = time.process_time()
    plant.set_speeds(fresh)  # all cached now
    hit = time.process_time() - start
    print(
        f"\nspeed change, batch {n_envs}: {miss:.3f} s to {n_envs} new speeds "
        f"({1e3 * miss / n_envs:.2f} ms per env: the exact ZOH per (vehicle, speed)), "
        f"{hit:.4f} s when cached"
    )


def main(args: Args | None = None) -> None:
    """Run the benchmark and print the tables.

    Parameters
    ----------
    args : Args, optional
        Settings; parsed from the command line when omitted.
    """
    if args is None:
        parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
        parser.add_argument("--control-steps-1", type=int, default=Args.control_steps_1)
        parser.add_argument("--control-steps-4096", type=int, default=Args.control_steps_4096)
        parser.add_argument("--repeats", type=int, default=Args.repeats)
        ns = parser.parse_args()
        args = Args(ns.control_steps_1, ns.control_steps_4096, ns.repeats)
    threads = [k for k in os.environ if k.endswith("_NUM_THREADS")]
    print(
        f"numpy {np.__version__}, python-control {control.__version__}, "
        f"irs_gym {irs_gym.__version__}, thread variables set: {threads or 'none'}"
    )
    report(1, args.control_steps_1, args.repeats)
    report(4096, args.control_steps_4096, args.repeats)
    report_speed_change(256)
    report_speed_change(4096)


if __name__ == "__main__":
    main()
