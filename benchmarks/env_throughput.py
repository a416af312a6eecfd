"""Env throughput: irs_gym's envs against Gymnasium's classic-control envs, in the same run.

Measured as users run it: this script sets no thread variables (no
``OPENBLAS_NUM_THREADS`` and the like), and every figure is taken twice, once
with the machine otherwise idle and once with a second process keeping another
core busy (a pure-Python loop, as a training process or a test run would).

- Single env: steps per second of ``IRS/YawTracking-v1`` and
  ``IRS/Treadmill-v1`` against ``Pendulum-v1``, all through ``gymnasium.make``
  (the same ``TimeLimit``/``OrderEnforcing``/``PassiveEnvChecker`` wrappers),
  one fixed in-range action, resetting at episode end. Goals: a YawTracking
  step costs at most 1.0x a Pendulum step (floor 1.2x), a Treadmill step at
  most 2x (floor 2.5x).
- Vector env: env-steps per second of ``gymnasium.make_vec("IRS/YawTracking-v1",
  num_envs=N, vectorization_mode="vector_entry_point")`` against Gymnasium's
  ``CartPoleVectorEnv`` at N = 1, 64, 1024, 4096 (both autoreset, default
  random driver). Goal at 1024 and at 4096: at least 1.0x CartPole's rate
  (floor 0.6x), although each IRS step runs ten 1 ms plant steps and the
  reference model.
  Every timing spans at least one whole episode (1000 steps), so each env's
  autoreset (its new key draws: driver, speed, car) is in it once per episode, as
  in training; the rate between resets (the timing without its slowest step:
  at N >= 1024 its one autoreset of every env) is printed beside it.
- Start-up: seconds from ``import irs_gym`` done to the first step done in a
  new process, with numba's cache empty (cold: the kernels compile) and
  filled (cached). ``import irs_gym`` is light (it registers the envs), so the
  window holds what ``gymnasium.make`` imports (numba, scipy, the env
  modules) as well as the compiles. Python may write its bytecode caches
  (``PYTHONDONTWRITEBYTECODE`` is unset for these processes), as an installed
  package has them. Goals: <= 3 s cold (floor 4 s), <= 0.3 s cached (floor
  0.5 s). A start-up is mostly numba's compile, and its time varies from run
  to run by a few tenths of a second, so it is taken ``--start-ups`` times
  (each with a new empty cache): the figure is the median, printed with the
  range and the number of runs within the floor. ``--compile-times`` also
  lists the first cold run's compile time of each kernel.

Each timing alternates the pair and keeps the best of ``--repeats`` runs, so
a loaded machine penalizes both sides alike.

Usage::

    python benchmarks/env_throughput.py [--steps 20000] [--repeats 3] [--start-ups 3]
                                        [--no-busy] [--compile-times]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

import irs_gym

VECTOR_SIZES = (1, 64, 1024, 4096)

_BUSY_LOOP = "import time\nend = time.time() + 3600\nwhile time.time() < end:\n    pass\n"


@contextlib.contextmanager
def other_core_busy(busy: bool) -> Iterator[None]:
    """Keep a second process spinning on another core while the block runs."""
    if not busy:
        yield
        return
    proc = subprocess.Popen([sys.executable, "-c", _BUSY_LOOP])
    try:
        time.sleep(0.5)
        yield
    finally:
        proc.kill()
        proc.wait()


def time_single(env: gym.Env, steps: int) -> float:
    """Seconds per step of a single env (fixed action, reset at episode end)."""
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype) + 0.1
    for _ in range(200):  # warm up
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    start = time.perf_counter()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    return (time.perf_counter() - start) / steps


def time_vector(env: gym.vector.VectorEnv, steps: int, action: np.ndarray) -> tuple[float, float]:
    """Seconds per vector step, autoresets inside; and without the slowest step.

    The slowest step of an IRS timing is its one autoreset of every env (the
    envs' episodes end together): the second figure is the steps between
    resets.
    """
    env.reset(seed=0)
    for _ in range(5):
        env.step(action)
    clock = time.perf_counter
    slowest = 0.0
    start = clock()
    for _ in range(steps):
        before = clock()
        env.step(action)
        slowest = max(slowest, clock() - before)
    total = clock() - start
    return total / steps, (total - slowest) / (steps - 1)


def best_pair(first: Callable[[], Any], second: Callable[[], Any], repeats: int) -> tuple:
    """Best of ``repeats`` alternating timings of two functions (elementwise for tuples)."""
    a = b = None
    for _ in range(repeats):
        b = _best(b, second())
        a = _best(a, first())
    return a, b


def _best(old: Any, new: Any) -> Any:
    if old is None:
        return new
    if isinstance(new, tuple):
        return tuple(min(x, y) for x, y in zip(old, new, strict=True))
    return min(old, new)


def single_rows(steps: int, repeats: int) -> list[tuple[str, float, float]]:
    """(id, IRS s/step, Pendulum s/step) for the single envs."""
    pendulum = gym.make("Pendulum-v1")
    rows = []
    for env_id in irs_gym.ENV_IDS:
        env = gym.make(env_id)
        t_irs, t_pend = best_pair(
            lambda env=env: time_single(env, steps), lambda: time_single(pendulum, steps), repeats
        )
        rows.append((env_id, t_irs, t_pend))
    return rows


def vector_rows(steps: int, env_steps: int, repeats: int) -> list[tuple[int, float, float, float]]:
    """(N, IRS s/step, IRS s/step between resets, CartPole s/step) for the vector envs."""
    rows = []
    episode = gym.spec("IRS/YawTracking-v1").max_episode_steps  # (its autoreset step after)
    for n in VECTOR_SIZES:
        k = max(episode + 1, min(steps, env_steps // n))
        irs = gym.make_vec(
            "IRS/YawTracking-v1", num_envs=n, vectorization_mode="vector_entry_point"
        )
        cart = CartPoleVectorEnv(num_envs=n)
        a_irs = np.full((n, 1), 0.1, np.float32)
        a_cart = np.ones(n, np.int64)
        (t_irs, t_between), (t_cart, _) = best_pair(
            lambda irs=irs, k=k, a=a_irs: time_vector(irs, k, a),
            lambda cart=cart, k=k, a=a_cart: time_vector(cart, k, a),
            repeats,
        )
        rows.append((n, t_irs, t_between, t_cart))
        irs.close()
        cart.close()
    return rows


_FIRST_STEP = textwrap.dedent(
    """
    import sys
    import time
    import gymnasium as gym
    import numpy as np
    import irs_gym
    start = time.perf_counter()  # (numba is imported in the window, as gym.make would)
    exec(sys.argv[1])  # (the caller's prelude)
    from numba.core import event

    class Compiles(event.Listener):
        # Seconds of each compile, the nested ones included in their caller's.
        def __init__(self):
            self.started, self.seconds = {}, []
        def on_start(self, e):
            self.started[id(e.data["dispatcher"])] = time.perf_counter()
        def on_end(self, e):
            fn = e.data["dispatcher"].py_func
            took = time.perf_counter() - self.started.pop(id(e.data["dispatcher"]))
            self.seconds.append((fn.__module__ + "." + fn.__qualname__, took))

    compiles = Compiles()
    event.register("numba:compile", compiles)
    env = gym.make("IRS/YawTracking-v1")
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    took = time.perf_counter() - start
    for name, seconds in compiles.seconds:
        print(f"compile {name} {seconds:.3f}")
    print(took)
    """
)


def first_step(cache: str, prelude: str = "") -> tuple[float, list[tuple[str, float]]]:
    """Take the first step of ``IRS/YawTracking-v1`` in a new process.

    Parameters
    ----------
    cache : str
        numba's cache directory for the process (``NUMBA_CACHE_DIR``). Python
        may write its bytecode caches (``PYTHONDONTWRITEBYTECODE`` unset).
    prelude : str, optional
        Python code the process runs right after its clock starts. A process it
        starts that inherits the output pipes ends before this returns.

    Returns
    -------
    seconds : float
        From ``import irs_gym`` done to the first step done [s].
    compiles : list of (str, float)
        Each kernel compiled, ``module.qualname``, and its compile time [s] (a
        kernel's includes the kernels it calls that compiled with it).
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_STEP, prelude], env=env, capture_output=True, text=True,
        check=True,
    )  # fmt: skip
    lines = out.stdout.strip().splitlines()
    return float(lines[-1]), [(ln.split()[1], float(ln.split()[2])) for ln in lines[:-1]]


def first_step_seconds() -> tuple[float, float, list[tuple[str, float]]]:
    """Seconds to the first step in a new process: empty numba cache, then filled.

    Returns
    -------
    cold, cached : float
        The two start-up times [s].
    compiles : list of (str, float)
        The cold run's compile time of each kernel [s] (a kernel's includes
        the kernels it calls that compiled with it).
    """
    with tempfile.TemporaryDirectory() as cache:
        cold, compiles = first_step(cache)
        cached, _ = first_step(cache)
    return cold, cached, compiles


def start_up_rows(runs: int) -> tuple[list[float], list[float], list[tuple[str, float]]]:
    """Take :func:`first_step_seconds` ``runs`` times.

    Returns
    -------
    cold, cached : list of float
        Each run's two start-up times [s].
    compiles : list of (str, float)
        The first run's compile time of each kernel [s].
    """
    cold, cached, compiles = [], [], []
    for run in range(runs):
        t_cold, t_cached, kernels = first_step_seconds()
        cold.append(t_cold)
        cached.append(t_cached)
        if run == 0:
            compiles = kernels
    return cold, cached, compiles


def _spread(seconds: list[float], floor: float) -> str:
    # "median s (range lo-hi, k of n within the floor)"
    within = sum(t <= floor for t in seconds)
    return (
        f"{statistics.median(seconds):.2f} s (range {min(seconds):.2f}-{max(seconds):.2f},"
        f" {within} of {len(seconds)} within {floor:g} s)"
    )


def report(busy: bool, args: argparse.Namespace) -> None:
    """Measure and print every table in one machine state."""
    state = "another core busy" if busy else "idle"
    with other_core_busy(busy):
        singles = single_rows(args.steps, args.repeats)
        vectors = vector_rows(args.steps, args.vector_env_steps, args.repeats)
        cold, cached, compiles = start_up_rows(args.start_ups)
    print(f"\n== {state} ==")
    print(f"Single env, gymnasium.make, steps/s (best of {args.repeats})")
    print(f"  {'env':24s} {'steps/s':>10s} {'Pendulum-v1':>12s} {'cost ratio':>11s}")
    for env_id, t_irs, t_pend in singles:
        print(f"  {env_id:24s} {1 / t_irs:10.0f} {1 / t_pend:12.0f} {t_irs / t_pend:10.2f}x")
    print("  (cost ratio = IRS step time / Pendulum step time; goals: YawTracking <= 1.0x,")
    print("  floor 1.2x; Treadmill <= 2x, floor 2.5x)")
    print(f"Vector env, env-steps/s (best of {args.repeats})")
    print(
        f"  {'N':>5s} {'IRS/YawTracking-v1':>19s} {'CartPoleVectorEnv':>18s} {'ratio':>7s}"
        f"   {'IRS between resets':>18s} {'ratio':>6s}"
    )
    for n, t_irs, t_between, t_cart in vectors:
        print(
            f"  {n:5d} {n / t_irs:19.0f} {n / t_cart:18.0f} {t_cart / t_irs:7.2f}"
            f"   {n / t_between:18.0f} {t_cart / t_between:6.2f}"
        )
    print("  (ratio = IRS env-steps/s / CartPole env-steps/s over whole episodes, the autoresets")
    print("  in them; goal at N = 1024 and 4096: >= 1.0, floor 0.6. Between resets: without the")
    print("  IRS timing's slowest step, its one autoreset of every env)")
    print(f"First step after import in a new process, median of {len(cold)} runs:")
    print(f"  cold cache   {_spread(cold, 4.0)}")
    print(f"  cached       {_spread(cached, 0.5)}")
    print("  (goals: <= 3 s cold, floor 4 s; <= 0.3 s cached, floor 0.5 s)")
    pendulum = 1 / min(t_pend for _, _, t_pend in singles)
    print("  (seconds, not ratios: they scale with the machine's speed; Pendulum-v1 ran at")
    print(f"  {pendulum:.0f} steps/s in this state)")
    if args.compile_times:
        print("  first cold run, compile time of each kernel (nested compiles in their caller's):")
        for name, seconds in compiles:
            if name.startswith("irs_gym"):
                print(f"    {name:48s} {seconds:6.2f} s")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the tables, idle and with another core busy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="single-env steps per timing")
    parser.add_argument(
        "--vector-env-steps",
        type=int,
        default=400_000,
        help="env-steps per vector timing (at most --steps steps, at least one episode)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--start-ups", type=int, default=3, help="new processes timed to their first step (median)"
    )
    parser.add_argument("--no-busy", action="store_true", help="skip the other-core-busy run")
    parser.add_argument(
        "--compile-times", action="store_true", help="list each kernel's compile time (cold run)"
    )
    args = parser.parse_args(argv)
    threads = [k for k in os.environ if k.endswith("_NUM_THREADS")]
    print(f"irs-gym {irs_gym.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}")
    print(f"thread variables set: {threads or 'none'}; cores: {os.cpu_count()}")
    report(False, args)
    if not args.no_busy:
        report(True, args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
