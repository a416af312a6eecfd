"""The adaptive DAC's identification study: long episodes, the NRMSE after its window.

The adaptive DAC (``baselines`` ``"adaptive_dac"``) identifies the car it
drives during a window (20 s by default) and then redesigns itself. A 10 s
benchmark episode ends inside that window, so :func:`evaluate_adaptation`
runs it, and the fixed ``dac`` beside it, on the ``as_built`` test cars for
30 s episodes of the paper's sine at the design speed, and scores both over
the whole episode and after the window. The parameter estimates over time
(:func:`baselines.adaptive_study.parameter_error_history`) give the figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from irs_gym.analysis.tracking import nrmse
from train.evaluation.protocol import DESIGN_SPEED, TEST_CAR_SEED, get_condition, get_maneuver
from train.evaluation.results import write_csv

__all__ = ["ADAPTATION_COLUMNS", "AdaptationSettings", "evaluate_adaptation", "write_adaptation"]

ADAPTATION_COLUMNS = ("policy", "condition", "speed", "seed", "nrmse_episode", "nrmse_after_window")
"""Columns of ``adaptation.csv``."""


@dataclass(frozen=True)
class AdaptationSettings:
    """What the study runs.

    Parameters
    ----------
    cars : int
        Test cars (seeds ``seed ..``).
    seed : int
        First car seed.
    speed : float
        Forward speed [m/s].
    episode_length : float
        Episode duration [s].
    condition : str
        Plant condition of the cars.
    policies : tuple of str
        Controllers scored (the adaptive one first).
    """

    cars: int = 20
    seed: int = TEST_CAR_SEED
    speed: float = DESIGN_SPEED
    episode_length: float = 30.0
    condition: str = "as_built"
    policies: tuple[str, ...] = ("adaptive_dac", "dac")

    def env_options(self) -> dict[str, Any]:
        """Return the study's env options (condition, sine, length, time limit)."""
        return {
            **get_condition(self.condition).env_kwargs(),
            **get_maneuver("sine").env_kwargs,
            "episode_length": self.episode_length,
        }


@dataclass
class AdaptationResult:
    """The study's rows and the adaptive DAC's estimate history.

    Attributes
    ----------
    rows : list of dict
        ``adaptation.csv`` rows.
    history : baselines.adaptive_study.ParameterErrorHistory
        The adaptive DAC's estimates over time.
    settings : AdaptationSettings
        The settings.
    """

    rows: list[dict[str, Any]]
    history: Any
    settings: AdaptationSettings


def evaluate_adaptation(settings: AdaptationSettings | None = None) -> AdaptationResult:
    """Run the study.

    Parameters
    ----------
    settings : AdaptationSettings, optional
        The settings.

    Returns
    -------
    AdaptationResult
        Per controller and car the NRMSE over the episode and after the
        adaptive DAC's window; the adaptive DAC's estimate history.
    """
    import baselines
    from baselines.adaptive_study import parameter_error_history

    s = settings or AdaptationSettings()
    options = s.env_options()
    history = parameter_error_history(
        s.cars, seed=s.seed, speed=s.speed, episode_length=s.episode_length, env_options=options
    )
    rows: list[dict[str, Any]] = []
    ident = {"condition": s.condition, "speed": s.speed}
    for i in range(s.cars):
        rows.append(
            {
                "policy": s.policies[0],
                **ident,
                "seed": s.seed + i,
                "nrmse_episode": float(history.nrmse_episode[i]),
                "nrmse_after_window": float(history.nrmse_after_window[i]),
            }
        )
    from irs_gym.envs.config import YawTrackingConfig

    period = float(options.get("control_period", YawTrackingConfig.control_period))
    steps = round(s.episode_length / period)  # the whole episode, past the registered limit
    for name in s.policies[1:]:
        venv = gym.make_vec(
            "IRS/YawTracking-v1",
            num_envs=s.cars,
            vectorization_mode="vector_entry_point",
            max_episode_steps=steps,
            **{**options, "speed": s.speed},
        )
        policy = baselines.make_policy(name, venv)
        obs, _ = venv.reset(seed=s.seed)
        state, yaw, ref = None, [], []
        for k in range(steps):
            start = np.full(s.cars, k == 0)
            action, state = policy.predict(obs, state, episode_start=start)
            obs, _, _, _, info = venv.step(action)
            yaw.append(info["yaw_rate"])
            ref.append(info["yaw_rate_ref"])
        venv.close()
        y, r = np.array(yaw), np.array(ref)
        after = history.time > history.window + 1e-9
        whole, late = nrmse(y, r), nrmse(y[after], r[after])
        for i in range(s.cars):
            rows.append(
                {
                    "policy": name,
                    **ident,
                    "seed": s.seed + i,
                    "nrmse_episode": float(whole[i]),
                    "nrmse_after_window": float(late[i]),
                }
            )
    return AdaptationResult(rows=rows, history=history, settings=s)


def write_adaptation(result: AdaptationResult, out: str | Path) -> Path:
    """Write ``adaptation.csv`` and ``figures/adaptation_parameter_error.png``.

    Parameters
    ----------
    result : AdaptationResult
        The study.
    out : str or Path
        Output folder.

    Returns
    -------
    Path
        The CSV file.
    """
    from baselines.adaptive_study import plot_parameter_error

    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    path = out / "adaptation.csv"
    write_csv(path, result.rows, ADAPTATION_COLUMNS)
    plot_parameter_error(result.history, out / "figures" / "adaptation_parameter_error.png")
    return path
