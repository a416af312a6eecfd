"""A frame of every env, rendered with ``render_mode="rgb_array"`` while the docs build."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib.image
import numpy as np

__all__ = ["FRAME_SETTINGS", "FrameSetting", "render_frame"]


@dataclass(frozen=True)
class FrameSetting:
    """What runs before the frame is taken."""

    options: dict[str, Any]
    steps: int
    policy: str = "dac"
    seed: int = 0

    def describe(self, env_id: str, control_period: float) -> str:
        """One sentence for the caption."""
        options = ", ".join(f"{k}={v!r}" for k, v in self.options.items())
        return (
            f'`gymnasium.make("{env_id}", render_mode="rgb_array", {options})`, reset with '
            f"seed {self.seed}, the rear steered by `irs_gym.make_policy('{self.policy}', "
            f"env)`, {self.steps * control_period:g} s simulated; rendered when these docs "
            "were built."
        )


FRAME_SETTINGS: dict[str, FrameSetting] = {
    "IRS/YawTracking-v1": FrameSetting({"driver": "sine"}, steps=250),
    "IRS/BicycleYaw-v1": FrameSetting({"driver": "sine"}, steps=250),
    "IRS/Treadmill-v1": FrameSetting({"driver_options": {"path": "lane_change"}}, steps=400),
}
"""Per env id: its options, steps and controller; an id not listed runs its defaults."""


def render_frame(env_id: str, path: Path) -> tuple[tuple[int, ...], str]:
    """Run an env for a while under the DAC and write its ``rgb_array`` frame as PNG.

    Parameters
    ----------
    env_id : str
        Registered id.
    path : Path
        PNG file to write.

    Returns
    -------
    shape : tuple of int
        The frame's shape.
    caption : str
        How it was made.
    """
    import baselines

    setting = FRAME_SETTINGS.get(env_id, FrameSetting({}, steps=200))
    env = gym.make(env_id, render_mode="rgb_array", **setting.options)
    try:
        policy = baselines.make_policy(setting.policy, env)
        obs, _ = env.reset(seed=setting.seed)
        state = None
        for _ in range(setting.steps):
            action, state = policy.predict(obs, state)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        frame = env.render()
        control_period = env.unwrapped.config.control_period
    finally:
        env.close()
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.dtype != np.uint8:
        raise TypeError(f"{env_id} rendered {type(frame).__name__}, not an RGB uint8 frame")
    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, frame)
    return frame.shape, setting.describe(env_id, control_period)
