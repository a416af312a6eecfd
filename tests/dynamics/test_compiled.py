"""Compiled kernels bound once per signature (irs_gym.dynamics.compiled)."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import numba
import numpy as np
import pytest

from irs_gym.dynamics.compiled import bind


@numba.njit(cache=False)
def _scaled_sum(values, factor):
    return values.sum() * factor


def test_bind_returns_the_compiled_function_of_the_argument_types():
    call = bind(_scaled_sum, np.zeros(3), 2.0)
    assert call(np.arange(4.0), 3.0) == 18.0
    assert len(_scaled_sum.signatures) == 1
    assert bind(_scaled_sum, np.ones(5), 1.0) is not None  # (the same signature: no compile)
    assert len(_scaled_sum.signatures) == 1


_ONE_SIGNATURE = """
import gymnasium as gym, numpy as np, irs_gym
from irs_gym.dynamics import period, reference
from irs_gym.envs import kernel, signals
for env_id in ("IRS/YawTracking-v1", "IRS/BicycleYaw-v1", "IRS/Treadmill-v1"):  # (random drivers)
    env = gym.make(env_id)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, np.float32))
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    for _ in range(3):
        vec.step(np.zeros((3, 1), np.float32))
kernels = (kernel.begin, kernel.finish, kernel.observe, period.lifted_periods,
           reference.advance, signals.draw_drivers)
print([len(k.signatures) for k in kernels])
# Every compiled function of the package, the helpers the kernels call included
# (compiled here, from an empty cache: a helper loaded from the cache lists none).
import sys
from numba.core.registry import CPUDispatcher
twice = sorted(
    f"{name}.{attr}" for name, module in list(sys.modules.items())
    if name.startswith("irs_gym.")
    for attr, value in vars(module).items()
    if isinstance(value, CPUDispatcher) and len(value.signatures) > 1
)
print(twice)
"""


def test_every_env_kernel_compiles_once_for_all_envs_and_batch_sizes(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", _ONE_SIGNATURE], capture_output=True, text=True, timeout=600,
        env=env,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    kernels, twice = out.stdout.strip().splitlines()[-2:]
    assert kernels == "[1, 1, 1, 1, 1, 1]"
    assert twice == "[]"  # no function compiled for two signatures


_FIXED_DRIVER = """
import gymnasium as gym, numpy as np, irs_gym
from irs_gym.envs import signals
from irs_gym.dynamics import period, tire_period
env = gym.make("IRS/YawTracking-v1", driver="sine")
env.reset(seed=0)
env.step(np.zeros(1, np.float32))
print(len(signals.draw_drivers.signatures), len(tire_period.advance_tires.signatures),
      len(period.stepped_periods.signatures))
ideal = gym.make("IRS/BicycleYaw-v1", driver="step")  # (no rate limit: every period lifted)
ideal.reset(seed=0)
for _ in range(300):
    ideal.step(np.ones(1, np.float32))
print(len(period.stepped_periods.signatures))
env = gym.make("IRS/YawTracking-v1", driver="step")  # a step of the front servo: rate-limited
env.reset(seed=0)
for _ in range(300):
    env.step(np.ones(1, np.float32))
print(len(period.stepped_periods.signatures))
"""


def test_an_env_compiles_only_the_kernels_it_calls(tmp_path):
    # A fixed driver draws nothing; linear tires run no tire period; the plant-step
    # loop compiles when a rate limit first acts, never on the ideal chain.
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}  # (compiled here, not loaded)
    out = subprocess.run(
        [sys.executable, "-c", _FIXED_DRIVER], capture_output=True, text=True, timeout=600,
        env=env,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-3:] == ["0 0 0", "0", "1"]


def _package_dispatchers() -> dict[str, numba.core.registry.CPUDispatcher]:
    # Every numba function defined in irs_gym (all of its modules imported).
    import importlib
    import pkgutil

    import irs_gym

    for info in pkgutil.walk_packages(irs_gym.__path__, "irs_gym."):
        importlib.import_module(info.name)
    return {
        f"{name}.{attr}": value
        for name, module in list(sys.modules.items())
        if name.startswith("irs_gym.")
        for attr, value in vars(module).items()
        if isinstance(value, numba.core.registry.CPUDispatcher) and value.py_func.__module__ == name
    }


def test_every_kernel_is_cached_and_runs_without_numbas_runtime_unless_it_allocates():
    dispatchers = _package_dispatchers()
    assert len(dispatchers) > 40
    uncached = sorted(name for name, d in dispatchers.items() if d._cache.__class__.__name__
                      != "FunctionCache")  # fmt: skip
    assert uncached == []
    assert all(d.targetoptions["no_cfunc_wrapper"] for d in dispatchers.values())
    with_runtime = sorted(name for name, d in dispatchers.items() if d.targetoptions["_nrt"])
    assert with_runtime == ["irs_gym.dynamics.tire_period.advance_tires"]


def test_jit_compiles_without_the_runtime_so_an_allocation_fails_clearly():
    from irs_gym.dynamics.compiled import jit

    @jit()
    def allocates(n):
        return np.zeros(n)

    with pytest.raises(
        numba.core.errors.TypingError, match="Only accept returning of array passed"
    ):
        allocates(3)

    @jit(runtime=True)
    def allocates_with_runtime(n):
        return np.zeros(n)

    assert allocates_with_runtime(3).shape == (3,)


def test_without_a_writable_cache_folder_the_kernels_compile_uncached(monkeypatch):
    # A read-only install with an unwritable home: numba finds no cache locator
    # and refuses cache=True; the kernels compile without the disk cache, with one warning.
    import numba.core.dispatcher

    from irs_gym.dynamics import compiled

    def no_locator(self):
        raise RuntimeError("cannot cache function 'f': no locator available for file 'f.py'")

    monkeypatch.setattr(numba.core.dispatcher.Dispatcher, "enable_caching", no_locator)
    monkeypatch.setattr(compiled, "_NO_CACHE_WARNED", [])
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_DIR to a writable folder"):
        twice = compiled.jit("float64(float64)")(lambda x: 2.0 * x)
    assert twice(1.5) == 3.0
    assert twice._cache.__class__.__name__ == "NullCache"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per process
        compiled.jit()(lambda x: x + 1)(1)
