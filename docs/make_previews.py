"""Write the animated previews of the envs: ``docs/_static/previews/<env name>.gif``.

Each GIF is made from the env's own ``rgb_array`` frames: the env is reset
with a fixed seed, the paper's DAC steers the rear wheels, and every
:data:`STRIDE`-th step of :data:`SECONDS` seconds of simulated time (after
:data:`WARM_UP` seconds, so that the traces are filled) becomes a frame,
shown at ``1 / (STRIDE * control_period)`` frames per second (25 at the
default 10 ms): the GIF plays in simulated real time. The frames are scaled
by :data:`SCALE` and share one palette, which keeps each GIF under about
1 MB.

Run it with no arguments from anywhere (it takes well under a minute)::

    python docs/make_previews.py

It writes one GIF per id of ``irs_gym.ENV_IDS``; the README and the env list
(``docs/environments/index.md``) show them.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import baselines
import irs_gym

OUT = Path(__file__).resolve().parent / "_static" / "previews"
"""Folder the GIFs are written to."""

SEED = 0
"""Seed of each env's episode."""

WARM_UP = 5.0
"""Simulated time skipped before the first frame [s]."""

SECONDS = 4.0
"""Simulated time shown [s]."""

STRIDE = 4
"""Control steps per GIF frame (4 x 10 ms: 25 frames per second)."""

SCALE = 0.75
"""Frame scale (480 x 640 frames become 360 x 480)."""

KEY_COLOURS = (
    "#ffffff",
    "#000000",
    "#4c72b0",  # car body (blended below)
    "#708ec0",  # car body over white (alpha 0.8)
    "#6887b8",  # car body over the belt
    "#dd8452",  # reference yaw rate, target path
    "#55a868",  # front command, sensor arm
    "#c44e52",  # rear command
    "#d9d9d9",  # belt
    "#bdbdbd",  # belt stripes
)
"""Colours the renderer draws with, kept exact in the GIF palette."""


def file_name(env_id: str) -> str:
    """File name of an env's preview: ``IRS/YawTracking-v1`` -> ``YawTracking.gif``.

    Without the version, so that the README and the docs keep their links when
    an env's version changes.

    Parameters
    ----------
    env_id : str
        A registered env id.

    Returns
    -------
    str
        The GIF's file name in :data:`OUT`.
    """
    return env_id.split("/")[-1].rsplit("-v", 1)[0] + ".gif"


def frames(env_id: str) -> tuple[list[np.ndarray], float]:
    """Render the preview frames of one env.

    Parameters
    ----------
    env_id : str
        A registered env id.

    Returns
    -------
    list of ndarray of uint8, shape (480, 640, 3)
        The frames, one every :data:`STRIDE` control steps.
    float
        Simulated time per frame [s].
    """
    env = gym.make(env_id, render_mode="rgb_array")
    policy = baselines.make_policy("dac", env)
    dt = env.unwrapped.config.control_period
    obs, _ = env.reset(seed=SEED)
    state = None
    warm, total = round(WARM_UP / dt), round((WARM_UP + SECONDS) / dt)
    out = []
    for step in range(1, total + 1):
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, _ = env.step(action)
        if step > warm and (step - warm) % STRIDE == 0:
            out.append(env.render())
        if terminated or truncated:
            break
    env.close()
    return out, STRIDE * dt


def write_gif(images: list[np.ndarray], seconds_per_frame: float, path: Path) -> None:
    """Write frames as a looping GIF with one shared palette.

    Parameters
    ----------
    images : list of ndarray of uint8, shape (H, W, 3)
        The frames.
    seconds_per_frame : float
        Display time of each frame [s] (GIF stores whole 10 ms).
    path : Path
        The GIF to write.
    """
    height, width, _ = images[0].shape
    size = (round(width * SCALE), round(height * SCALE))
    scaled = [Image.fromarray(f).resize(size, Image.Resampling.LANCZOS) for f in images]
    # One palette: the renderer's own colours exactly, the rest (their antialiased blends)
    # from frames spread over the clip.
    sample = scaled[:: max(1, len(scaled) // 6)]
    montage = Image.new("RGB", (size[0], size[1] * len(sample)))
    for k, im in enumerate(sample):
        montage.paste(im, (0, k * size[1]))
    blends = montage.quantize(colors=256 - len(KEY_COLOURS), method=Image.Quantize.MEDIANCUT)
    palette = Image.new("P", (1, 1))
    keys = [int(c[i : i + 2], 16) for c in KEY_COLOURS for i in (1, 3, 5)]
    palette.putpalette(keys + blends.getpalette()[: 3 * (256 - len(KEY_COLOURS))])
    gif = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in scaled]
    gif[0].save(
        path,
        save_all=True,
        append_images=gif[1:],
        duration=round(seconds_per_frame * 1000),
        loop=0,
        optimize=True,
    )


def main() -> None:
    """Write the preview of every env id and print its size."""
    OUT.mkdir(parents=True, exist_ok=True)
    for env_id in irs_gym.ENV_IDS:
        start = time.perf_counter()
        images, seconds_per_frame = frames(env_id)
        path = OUT / file_name(env_id)
        write_gif(images, seconds_per_frame, path)
        print(
            f"{path}: {len(images)} frames at {1 / seconds_per_frame:.0f} fps, "
            f"{path.stat().st_size / 1e6:.2f} MB ({time.perf_counter() - start:.1f} s)"
        )


if __name__ == "__main__":
    main()
