"""The cold start with a second process compiling some kernels: what that lever is worth.

Not a feature of the package: a measurement for the decision whether
``gymnasium.make`` should hand part of numba's compile to a worker process
when the cache is cold (as torch.compile's compile workers do).

Each pair of runs takes the first step of ``IRS/YawTracking-v1`` in a new
process with an empty numba cache, as ``benchmarks/env_throughput.py``'s
start-up does (the clock starts after ``import irs_gym``, numba's import
inside the window): once alone, and once with a worker process started when
the clock starts, which compiles the default random driver's kernels
(:func:`irs_gym.envs.signals.open_loop_fronts` and
:func:`~irs_gym.envs.signals.draw_drivers`) into the same cache. Each run
reports whether its process compiled those kernels itself: with the worker,
``False`` means it loaded the worker's compiles (the worker built the same
argument types) in time. The pairs alternate, idle and then with another core
busy; the means are printed side by side.

Usage::

    python benchmarks/compile_worker.py [--pairs 4] [--no-busy]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from env_throughput import first_step, other_core_busy

DRIVER_KERNELS = ("open_loop_fronts", "draw_drivers")

_WORKER = textwrap.dedent(
    """
    # Compile the default random driver's kernels for one env into numba's cache.
    import numpy as np
    import irs_gym
    from irs_gym.dynamics.compiled import bind
    from irs_gym.dynamics.random_stream import Streams
    from irs_gym.envs import kernel, signals
    from irs_gym.envs.drivers import RandomDriver
    from irs_gym.envs.lateral_driver import PATH_ROW

    program = signals.driver_program(RandomDriver())
    params = np.zeros((1, program.width))
    params[:, 0] = signals.TABLE
    streams = Streams(
        keys=np.zeros(1, np.uint64), episodes=np.zeros(1, np.int64), spec=program.spec,
        params=params, cursor=np.zeros((1, program.cursor_columns)),
        path=np.zeros(len(PATH_ROW)), table=np.zeros((1, 1)),
    )
    rows = np.zeros(1, np.int64)
    bind(
        signals.open_loop_fronts, rows, np.zeros(1, np.int64), 0.01, streams,
        np.zeros((1, len(kernel.SCALARS))), kernel.SCALARS.front_raw,
    )
    bind(signals.draw_drivers, rows, streams)
    """
)


def cold_start(with_worker: bool) -> tuple[float, bool]:
    """Seconds to the first step in a new process with an empty cache, and whether
    that process compiled the driver kernels itself."""
    prelude = f"import subprocess; subprocess.Popen([sys.executable, '-c', {_WORKER!r}])"
    with tempfile.TemporaryDirectory() as cache:
        seconds, compiles = first_step(cache, prelude if with_worker else "")
    names = {name for name, _ in compiles}
    return seconds, all(f"irs_gym.envs.signals.{kernel}" in names for kernel in DRIVER_KERNELS)


def report(busy: bool, pairs: int) -> None:
    """Time ``pairs`` alternating pairs and print them with their means."""
    alone, helped = [], []
    with other_core_busy(busy):
        for _ in range(pairs):
            alone.append(cold_start(False))
            helped.append(cold_start(True))
    print(f"\n== {'another core busy' if busy else 'idle'} ==")
    print(
        f"  {'pair':>4s} {'alone [s]':>10s} {'with worker [s]':>16s}   compiled the driver kernels"
    )
    for i, ((t_a, c_a), (t_w, c_w)) in enumerate(zip(alone, helped, strict=True)):
        print(f"  {i:4d} {t_a:10.2f} {t_w:16.2f}   alone {c_a}, with worker {c_w}")
    mean_a = statistics.mean(t for t, _ in alone)
    mean_w = statistics.mean(t for t, _ in helped)
    print(f"  mean {mean_a:9.2f} {mean_w:16.2f}   ratio {mean_w / mean_a:.2f}")


def main(argv: list[str] | None = None) -> int:
    """Run the pairs, idle and with another core busy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=4, help="alternating pairs per state")
    parser.add_argument("--no-busy", action="store_true", help="skip the other-core-busy pairs")
    args = parser.parse_args(argv)
    report(False, args.pairs)
    if not args.no_busy:
        report(True, args.pairs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
