"""The adaptive DAC's identification over time, on as-built cars: data and a figure.

:func:`parameter_error_history` runs ``"adaptive_dac"`` on a batch of as-built
cars (one native vector env, each env its own car from its seed) and records
the estimate at every step against the car's :func:`effective parameters
<baselines.adaptive_parts.effective_parameters>` (the true bicycle parameters
seen through the nominal servos), with the NRMSE over the whole episode and
after the identification window; :func:`plot_parameter_error` draws the error
over time (matplotlib, imported only there).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.adaptive_dac import AdaptiveDACPolicy
from baselines.adaptive_parts import effective_parameters
from baselines.estimation import PARAMETER_NAMES
from baselines.policy import make_policy
from irs_gym.analysis.tracking import nrmse
from irs_gym.validation import ParameterError, check_positive, check_positive_int

__all__ = ["AS_BUILT", "ParameterErrorHistory", "parameter_error_history", "plot_parameter_error"]

Array = NDArray[np.float64]

AS_BUILT: dict[str, Any] = {
    "randomize": 0.15,
    "sensor_arm": True,
    "yaw_rate_noise": 0.01,
    "driver": "sine",
}
"""The as-built protocol's env options (every chassis and servo parameter within
+-15 %, the sensor arm, 0.01 rad/s of noise, the paper's 0.5 Hz sine)."""


@dataclass(frozen=True)
class ParameterErrorHistory:
    """Estimates of ``"adaptive_dac"`` over an episode, per car.

    Attributes
    ----------
    time : ndarray, shape (T,)
        Time of each step's end [s].
    estimates : ndarray, shape (T, N, 6)
        ``theta`` after each step (units of :data:`~baselines.estimation.PARAMETER_NAMES`).
    truth : ndarray, shape (N, 6)
        Each car's effective parameters.
    window : float
        The identification window [s].
    nrmse_episode, nrmse_after_window : ndarray, shape (N,)
        Yaw-rate NRMSE over the whole episode and after the window [-].
    modes : ndarray, shape (N,)
        ``state["mode"]`` at the end (see :data:`~baselines.adaptive_dac.MODES`).
    """

    time: Array
    estimates: Array
    truth: Array
    window: float
    nrmse_episode: Array
    nrmse_after_window: Array
    modes: Array

    @property
    def relative_error(self) -> Array:
        """``theta / truth - 1`` per step, car and parameter, shape (T, N, 6) [-]."""
        return self.estimates / self.truth[None] - 1.0

    @property
    def error_norm(self) -> Array:
        """RMS over the six parameters of the relative error, shape (T, N) [-]."""
        return np.sqrt(np.mean(np.square(self.relative_error), axis=2))


def parameter_error_history(
    n_cars: int = 20,
    *,
    seed: int = 0,
    speed: float = 3.0,
    episode_length: float = 30.0,
    env_options: dict[str, Any] | None = None,
    policy_options: dict[str, Any] | None = None,
    env_id: str = "IRS/YawTracking-v1",
) -> ParameterErrorHistory:
    """Run the adaptive DAC on as-built cars and record its estimates.

    Parameters
    ----------
    n_cars : int, optional
        Cars (envs); car ``i`` is the one env seed ``seed + i`` draws.
    seed : int, optional
        Seed of the first car.
    speed : float, optional
        Forward speed [m/s].
    episode_length : float, optional
        Episode duration [s].
    env_options : dict, optional
        Env options; default :data:`AS_BUILT`.
    policy_options : dict, optional
        Options of ``"adaptive_dac"``.
    env_id : str, optional
        The env.

    Returns
    -------
    ParameterErrorHistory
        The record.
    """
    n = check_positive_int(n_cars, "n_cars")
    length = check_positive(episode_length, "episode_length", "s")
    options = {**(AS_BUILT if env_options is None else env_options), "speed": speed}
    options["episode_length"] = length
    # The registered time limit is 10 s: the episode's own length replaces it.
    options["max_episode_steps"] = round(length / float(options.get("control_period", 0.01)))
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **options)
    try:
        policy = make_policy("adaptive_dac", venv, **(policy_options or {}))
        if not isinstance(policy, AdaptiveDACPolicy):  # pragma: no cover - registry invariant
            raise ParameterError("adaptive_dac is not an AdaptiveDACPolicy")
        nominal = policy.context.vehicle
        truth = np.array(
            [
                effective_parameters(_car(env_id, options, seed + i), nominal, speed)
                for i in range(n)
            ]
        )
        h = policy.context.control_period
        obs, _ = venv.reset(seed=seed)
        state = None
        estimates, yaw, reference = [], [], []
        done = np.zeros(n, bool)
        k = 0
        while not done.all():
            action, state = policy.predict(obs, state, episode_start=np.full(n, k == 0))
            obs, _, terminated, truncated, info = venv.step(action)
            assert state is not None
            estimates.append(state["theta"].copy())
            yaw.append(info["yaw_rate"])
            reference.append(info["yaw_rate_ref"])
            done |= terminated | truncated
            k += 1
    finally:
        venv.close()
    time = h * np.arange(1, k + 1)
    y, r = np.array(yaw), np.array(reference)
    after = time > policy.window_steps * h + 1e-9

    def scored(mask: NDArray[np.bool_]) -> Array:
        return nrmse(y[mask], r[mask]) if mask.any() else np.full(n, np.nan)

    assert state is not None
    return ParameterErrorHistory(
        time=time,
        estimates=np.array(estimates),
        truth=truth,
        window=policy.window_steps * h,
        nrmse_episode=scored(np.ones(k, bool)),
        nrmse_after_window=scored(after),
        modes=state["mode"].copy(),
    )


def _car(env_id: str, options: dict[str, Any], seed: int) -> Any:
    # The as-built car a single env draws from a seed (the vector env's env i draws seed + i).
    env = gym.make(env_id, **options)
    try:
        env.reset(seed=seed)
        return env.unwrapped.plant_vehicle  # type: ignore[attr-defined]
    finally:
        env.close()


def plot_parameter_error(history: ParameterErrorHistory, path: str | Path) -> Path:
    """Draw the parameter error over time to a PNG.

    Left: the RMS relative error of the six parameters per car (thin) and its
    median (thick); right: the median absolute relative error of each
    parameter. The identification window's end is marked.

    Parameters
    ----------
    history : ParameterErrorHistory
        The record.
    path : str or Path
        Output file (``.png``).

    Returns
    -------
    Path
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    # 7.2 in at 100 dpi: 720 px, the width of a docs page's text column (the report's figures).
    fig, (left, right) = plt.subplots(1, 2, figsize=(7.2, 3.4), sharex=True)
    norm = 100 * history.error_norm
    left.plot(history.time, norm, color="0.7", lw=0.6)
    left.plot(history.time, np.median(norm, axis=1), color="C0", lw=2, label="median")
    left.set_ylabel("RMS relative parameter error [%]")
    left.legend()
    rel = 100 * np.median(np.abs(history.relative_error), axis=1)
    for j, name in enumerate(PARAMETER_NAMES):
        right.plot(history.time, rel[:, j], label=name)
    right.set_ylabel("median |relative error| [%]")
    right.legend(ncol=3, fontsize=6)
    for ax in (left, right):
        ax.axvline(history.window, color="k", ls="--", lw=0.8)
        ax.set_xlabel("time [s]")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(
        f"adaptive_dac on {norm.shape[1]} as-built cars (window ends at {history.window:g} s)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
