"""Run a policy for one episode on every env of a native vector env, and score it.

:func:`rollout` steps a Gymnasium vector env (one episode per env, all in
lockstep; an env that terminates early stops being recorded) and returns
the signals the metrics need as ``(steps, n_envs)`` arrays.
:func:`episode_metrics` turns them into one row of metrics per env:

=========================  =======  ====================================================
metric                     unit     definition (over the episode's control steps)
=========================  =======  ====================================================
``nrmse``                  -        RMS(r - r_ref) / RMS(r_ref), r the true yaw rate
``rms_error``              rad/s    RMS(r - r_ref)
``peak_error``             rad/s    max ``|r - r_ref|``
``rear_cmd_rms``           V        RMS of the applied rear command
``saturation_front``       -        fraction of steps with the front command at its limit
``saturation_rear``        -        same, rear
``rate_limit_front``       -        fraction of plant steps with the front steer rate-limited
``rate_limit_rear``        -        same, rear
``max_lateral_excursion``  m        max ``|y|`` of the car on the belt (treadmill; else NaN)
``belt_departures``        -        1 if the car left the belt (treadmill; else NaN)
``return``                 -        sum of the env's rewards
``steps``                  -        control steps in the episode
``terminated``             -        the episode ended early (off the belt)
=========================  =======  ====================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.analysis.tracking import nrmse, rms

__all__ = ["METRICS", "Trajectory", "episode_metrics", "rollout"]

METRICS: dict[str, str] = {
    "nrmse": "yaw-rate NRMSE against the reference model, RMS(r - r_ref) / RMS(r_ref) [-]",
    "rms_error": "RMS(r - r_ref) [rad/s]",
    "peak_error": "max |r - r_ref| [rad/s]",
    "rear_cmd_rms": "RMS of the applied rear command [V]",
    "saturation_front": "fraction of control steps with the front command at its limit [-]",
    "saturation_rear": "fraction of control steps with the rear command at its limit [-]",
    "rate_limit_front": "fraction of plant steps with the front steer rate-limited [-]",
    "rate_limit_rear": "fraction of plant steps with the rear steer rate-limited [-]",
    "max_lateral_excursion": "max |lateral position| of the car on the belt [m] (treadmill only)",
    "belt_departures": "1 if the car left the belt, else 0 (treadmill only)",
    "return": "sum of the env's rewards over the episode [-]",
    "steps": "control steps in the episode [-]",
    "terminated": "whether the episode ended early (car off the belt, or spun out) [bool]",
}
"""Metric name -> description (with unit)."""

_SIGNALS = ("time", "yaw_rate", "yaw_rate_ref", "front_cmd", "rear_cmd")


@dataclass
class Trajectory:
    """Signals of one episode per env, ``(steps, n_envs)`` arrays.

    Attributes
    ----------
    signals : dict of str to ndarray
        ``time`` [s], ``yaw_rate``, ``yaw_rate_ref`` [rad/s], ``front_cmd``,
        ``rear_cmd`` [V] (applied over the step), ``saturated_front``,
        ``saturated_rear`` (bool), ``rate_limited_front``,
        ``rate_limited_rear`` (fractions), ``reward``, and on the treadmill
        ``belt_y`` [m] and ``off_belt`` (bool). Row ``k`` is step ``k + 1``'s
        info (state at the end of the step).
    valid : ndarray of bool, shape (steps, n_envs)
        Whether row ``k`` belongs to env ``i``'s episode.
    terminated : ndarray of bool, shape (n_envs,)
        The episode ended by termination.
    treadmill : bool
        Whether the env is on the treadmill.
    """

    signals: dict[str, NDArray[Any]]
    valid: NDArray[np.bool_]
    terminated: NDArray[np.bool_]
    treadmill: bool

    @property
    def n_envs(self) -> int:
        """Number of envs."""
        return int(self.valid.shape[1])


def rollout(
    policy: Any, venv: Any, seed: int | list[int], deterministic: bool = True
) -> Trajectory:
    """Run one episode in every env of a vector env.

    Parameters
    ----------
    policy : object
        ``predict(obs, state, episode_start, deterministic) -> (action, state)``.
    venv : gymnasium.vector.VectorEnv
        An IRS native vector env (its ``config.max_episode_steps`` bounds
        the episode).
    seed : int or list of int
        Reset seed(s): env ``i`` gets ``seed + i``, or ``seed[i]``.
    deterministic : bool, optional
        Passed to ``predict``.

    Returns
    -------
    Trajectory
        The recorded episode.
    """
    n = venv.num_envs
    horizon = int(venv.unwrapped.config.max_episode_steps)
    obs, info = venv.reset(seed=seed)
    treadmill = "belt_y" in info
    names = [*_SIGNALS, "reward"] + (["belt_y", "off_belt"] if treadmill else [])
    flags = ("saturated_front", "saturated_rear", "rate_limited_front", "rate_limited_rear")
    signals = {k: np.zeros((horizon, n)) for k in (*names, *flags)}
    valid = np.zeros((horizon, n), bool)
    terminated = np.zeros(n, bool)
    alive = np.ones(n, bool)
    state = None
    start = np.ones(n, bool)
    steps = 0
    for k in range(horizon):
        action, state = policy.predict(obs, state, start, deterministic)
        start = np.zeros(n, bool)
        obs, reward, term, trunc, info = venv.step(action)
        valid[k] = alive
        for name in _SIGNALS:
            signals[name][k] = info[name]
        signals["reward"][k] = reward
        if treadmill:
            signals["belt_y"][k] = info["belt_y"]
            signals["off_belt"][k] = info["off_belt"]
        sat, rate = np.asarray(info["saturated"]), np.asarray(info["rate_limited"])
        signals["saturated_front"][k], signals["saturated_rear"][k] = sat[:, 0], sat[:, 1]
        signals["rate_limited_front"][k], signals["rate_limited_rear"][k] = rate[:, 0], rate[:, 1]
        terminated |= alive & np.asarray(term, dtype=bool)
        alive &= ~(np.asarray(term, dtype=bool) | np.asarray(trunc, dtype=bool))
        steps = k + 1
        if not alive.any():
            break
    signals = {name: value[:steps] for name, value in signals.items()}
    return Trajectory(
        signals=signals, valid=valid[:steps], terminated=terminated, treadmill=treadmill
    )


def _masked(x: NDArray, valid: NDArray[np.bool_]) -> np.ma.MaskedArray:
    return np.ma.masked_array(x, mask=~valid)


def episode_metrics(trajectory: Trajectory) -> list[dict[str, float | int | bool]]:
    """Compute the metrics of :data:`METRICS`, one dict per env.

    Parameters
    ----------
    trajectory : Trajectory
        A recorded episode.

    Returns
    -------
    list of dict
        Metric name -> value, per env.
    """
    s, valid = trajectory.signals, trajectory.valid
    err = _masked(s["yaw_rate"] - s["yaw_rate_ref"], valid)
    ref = _masked(s["yaw_rate_ref"], valid)

    def mean(name: str) -> NDArray:
        return np.ma.mean(_masked(s[name], valid), axis=0).filled(np.nan)

    columns: dict[str, NDArray] = {
        "nrmse": nrmse(_masked(s["yaw_rate"], valid), ref),
        "rms_error": rms(err),
        "peak_error": np.ma.max(np.abs(err), axis=0).filled(np.nan),
        "rear_cmd_rms": rms(_masked(s["rear_cmd"], valid)),
        "saturation_front": mean("saturated_front"),
        "saturation_rear": mean("saturated_rear"),
        "rate_limit_front": mean("rate_limited_front"),
        "rate_limit_rear": mean("rate_limited_rear"),
        "return": np.ma.sum(_masked(s["reward"], valid), axis=0).filled(0.0),
        "steps": valid.sum(axis=0),
    }
    n = trajectory.n_envs
    if trajectory.treadmill:
        columns["max_lateral_excursion"] = np.ma.max(
            np.abs(_masked(s["belt_y"], valid)), axis=0
        ).filled(np.nan)
        columns["belt_departures"] = np.ma.max(_masked(s["off_belt"], valid), axis=0).filled(0.0)
    else:
        columns["max_lateral_excursion"] = np.full(n, np.nan)
        columns["belt_departures"] = np.full(n, np.nan)
    rows = []
    for i in range(n):
        row: dict[str, float | int | bool] = {}
        for name in METRICS:
            if name == "terminated":
                row[name] = bool(trajectory.terminated[i])
            elif name == "steps":
                row[name] = int(columns[name][i])
            else:
                row[name] = float(columns[name][i])
        rows.append(row)
    return rows
