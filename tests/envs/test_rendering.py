"""Rendering: RGB frames of the documented shape, one per step at ``render_fps``; real time."""

from __future__ import annotations

import copy
import sys
import types
from typing import ClassVar

import gymnasium as gym
import matplotlib
import numpy as np
import pytest
from gymnasium.wrappers import RecordVideo, RenderCollection

import irs_gym
from irs_gym.envs.rendering import FRAME_SHAPE, RealTimeClock


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_rgb_array_render_returns_a_uint8_frame_of_the_documented_shape(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([0.3], np.float32))
    frame = env.render()
    assert frame.shape == FRAME_SHAPE == (480, 640, 3)
    assert frame.dtype == np.uint8
    assert frame.std() > 10  # something is drawn
    env.step(np.array([-0.3], np.float32))
    assert not np.array_equal(env.render(), frame)  # and it moves
    env.close()


def test_treadmill_frame_shows_the_belt_and_the_car():
    env = gym.make("IRS/Treadmill-v1", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    grey = np.all(frame == [217, 217, 217], axis=-1)  # the belt's face colour
    blue = np.all(np.abs(frame.astype(int) - [111, 143, 196]) < 30, axis=-1)  # the car body
    assert grey.mean() > 0.05
    assert blue.sum() > 50


def test_vector_env_renders_one_frame_per_env():
    vec = gym.make_vec(
        "IRS/Treadmill-v1",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        render_mode="rgb_array",
    )
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2
    assert all(f.shape == FRAME_SHAPE for f in frames)
    vec.close()


def test_no_traces_are_kept_without_a_render_mode():
    env = gym.make("IRS/YawTracking-v1")
    assert env.unwrapped.core.keep_traces == 0
    assert not hasattr(env.unwrapped.core, "traces")


def test_render_without_mode_warns_and_returns_none():
    env = irs_gym.envs.YawTrackingEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None


@pytest.mark.skipif(
    matplotlib.get_backend().lower() not in {"agg"}, reason="a display is available"
)
def test_human_mode_headless_warns_once_and_keeps_running():
    env = gym.make("IRS/YawTracking-v1", render_mode="human")
    with pytest.warns(UserWarning, match="interactive matplotlib backend"):
        env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, np.float32))
    assert env.render() is None
    env.close()


# ------------------------------------------------------------ frame rate
@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
@pytest.mark.parametrize("control_period", [0.01, 0.02])
def test_render_fps_times_simulated_seconds_per_frame_is_one(env_id, control_period):
    env = RenderCollection(gym.make(env_id, render_mode="rgb_array", control_period=control_period))
    env.reset(seed=0)
    steps = 20
    for _ in range(steps):
        env.step(np.zeros(1, np.float32))
    frames = env.render()  # one per step, and one of the reset
    seconds = env.unwrapped.core.steps[0] * env.unwrapped.core.dt
    assert len(frames) == steps + 1
    per_frame = seconds / (len(frames) - 1)
    assert env.metadata["render_fps"] * per_frame == pytest.approx(1.0, rel=0.01)
    env.close()


def test_vector_env_render_fps_follows_the_control_period():
    vec = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        render_mode="rgb_array",
        control_period=0.02,
    )
    assert vec.metadata["render_fps"] * 0.02 == pytest.approx(1.0, rel=0.01)
    vec.close()


class _Clip:
    # Stands in for moviepy's ImageSequenceClip: keeps what RecordVideo would encode.
    written: ClassVar[list[tuple[int, float]]] = []

    def __init__(self, frames, fps):
        self.frames, self.fps = frames, fps

    def write_videofile(self, path, logger=None):
        _Clip.written.append((len(self.frames), self.fps))


def _record_two_seconds(folder, env_id="IRS/YawTracking-v1"):
    env = gym.make(env_id, render_mode="rgb_array")
    env = RecordVideo(
        env, str(folder / "videos"), episode_trigger=lambda _: True, disable_logger=True
    )
    env.reset(seed=0)
    seconds = 0.0
    while seconds < 2.0 - 1e-9:
        env.step(np.zeros(1, np.float32))
        seconds = env.unwrapped.core.steps[0] * env.unwrapped.core.dt
    env.close()
    return seconds


def test_record_video_of_two_simulated_seconds_lasts_two_seconds(tmp_path, monkeypatch):
    # RecordVideo's own frame capture and fps, with the encoder replaced by a stand-in
    # (moviepy is optional): the video's duration is frames / fps.
    module = types.ModuleType("moviepy.video.io.ImageSequenceClip")
    module.ImageSequenceClip = _Clip
    for name in ("moviepy", "moviepy.video", "moviepy.video.io"):
        monkeypatch.setitem(sys.modules, name, types.ModuleType(name))
    monkeypatch.setitem(sys.modules, module.__name__, module)
    _Clip.written.clear()
    seconds = _record_two_seconds(tmp_path)
    ((frames, fps),) = _Clip.written
    assert seconds == pytest.approx(2.0)
    assert frames / fps == pytest.approx(2.0, rel=0.05)


def test_record_video_mp4_lasts_two_seconds(tmp_path):
    pytest.importorskip("moviepy")
    from moviepy import VideoFileClip

    _record_two_seconds(tmp_path)
    (video,) = (tmp_path / "videos").glob("*.mp4")
    clip = VideoFileClip(str(video))
    assert clip.duration == pytest.approx(2.0, rel=0.05)
    clip.close()


# ------------------------------------------------------ content and cost
@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_frames_are_deterministic_and_depend_only_on_the_state(env_id):
    # The blitted frame after rendering every step equals the frame of an env that
    # renders only at the end (so no cached background leaks an earlier frame).
    every, once = (gym.make(env_id, render_mode="rgb_array") for _ in range(2))
    every.reset(seed=3)
    once.reset(seed=3)
    seen = []
    for k in range(60):
        action = np.array([0.5 * np.sin(0.1 * k)], np.float32)
        every.step(action)
        once.step(action)
        seen.append(every.render())
    last = once.render()
    assert last.shape == FRAME_SHAPE
    assert last.dtype == np.uint8
    np.testing.assert_array_equal(seen[-1], last)
    assert len({f.tobytes() for f in seen}) > 30  # the frames move
    every.close()
    once.close()


def test_a_frame_updates_the_artists_of_one_figure():
    env = gym.make("IRS/Treadmill-v1", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    renderer = env.unwrapped._renderer
    figure, patches = renderer.figure, list(renderer.view.patches)
    lines = list(renderer.trace_axes.lines)
    for _ in range(5):
        env.step(np.zeros(1, np.float32))
        env.render()
    assert renderer.figure is figure
    assert list(renderer.view.patches) == patches
    assert list(renderer.trace_axes.lines) == lines
    env.close()


def test_treadmill_frame_has_unclipped_tick_labels_and_labelled_belt_axes():
    env = gym.make("IRS/Treadmill-v1", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    renderer = env.unwrapped._renderer
    view = renderer.view
    assert "[m]" in view.get_xlabel()
    assert "[m]" in view.get_ylabel()
    canvas_renderer = renderer.canvas.get_renderer()
    bbox = renderer.figure.bbox
    for axes in (view, renderer.trace_axes, renderer.command_axes):
        labels = [*axes.get_xticklabels(), *axes.get_yticklabels(), axes.yaxis.label]
        for label in labels:
            if not label.get_visible() or not label.get_text():
                continue
            extent = label.get_window_extent(canvas_renderer)
            assert bbox.x0 <= extent.x0, label.get_text()
            assert extent.x1 <= bbox.x1, label.get_text()
            assert bbox.y0 <= extent.y0, label.get_text()
            assert extent.y1 <= bbox.y1, label.get_text()
    env.close()


# ------------------------------------------------------------- real time
class _FakeTime:
    def __init__(self):
        self.now = 0.0

    def clock(self):
        return self.now

    def wait(self, seconds):
        self.now += seconds


def test_real_time_clock_paces_fast_steps_to_simulated_time():
    fake = _FakeTime()
    clock = RealTimeClock(0.01, clock=fake.clock, wait=fake.wait)
    for k in range(101):  # steps that cost 1 ms of wall time
        assert clock.due(k * 0.01)
        fake.now += 0.001
        clock.wait_for(k * 0.01)
    assert fake.now == pytest.approx(1.0, abs=0.002)  # 1 s simulated in 1 s wall


def test_real_time_clock_drops_frames_it_has_no_time_for():
    fake = _FakeTime()
    clock = RealTimeClock(0.01, clock=fake.clock, wait=fake.wait)
    drawn = 0
    for k in range(101):
        if clock.due(k * 0.01):
            fake.now += 0.025  # a window update that costs 25 ms
            drawn += 1
        fake.now += 0.001  # the step
        clock.wait_for(k * 0.01)
    assert fake.now == pytest.approx(1.0, abs=0.04)  # still about real time
    assert 25 <= drawn <= 50  # about one frame in three drawn
    # A reset (simulated time going back) restarts the clock.
    assert clock.due(0.0)


def test_vector_env_frames_equal_the_single_envs_frames():
    # One renderer draws every env of the batch: each frame is still its env's own.
    vec = gym.make_vec(
        "IRS/Treadmill-v1",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        render_mode="rgb_array",
    )
    singles = [gym.make("IRS/Treadmill-v1", render_mode="rgb_array") for _ in range(2)]
    vec.reset(seed=[5, 6])
    for env, seed in zip(singles, (5, 6), strict=True):
        env.reset(seed=seed)
    for k in range(40):
        action = np.full((2, 1), 0.4 * np.sin(0.2 * k), np.float32)
        vec.step(action)
        for env in singles:
            env.step(action[0])
        if k % 13 == 0:
            frames = vec.render()
    for frame, env in zip(frames, singles, strict=True):
        np.testing.assert_array_equal(frame, env.render())
    vec.close()


@pytest.mark.filterwarnings("ignore:FigureCanvasAgg is non-interactive")
def test_human_mode_plays_in_simulated_real_time(monkeypatch):
    # The window path on Agg (treated as interactive here): one simulated second takes
    # at least one second of wall time, and the window shows the env's frame.
    import time

    import matplotlib.pyplot as plt

    from irs_gym.envs import rendering

    monkeypatch.setattr(rendering, "_NON_INTERACTIVE", set())
    env = gym.make("IRS/YawTracking-v1", render_mode="human")
    start = time.perf_counter()
    env.reset(seed=0)
    for _ in range(100):  # 1 s of simulated time
        env.step(np.zeros(1, np.float32))
    wall = time.perf_counter() - start
    renderer = env.unwrapped._renderer
    shown = renderer._image.get_array()
    assert shown.shape == FRAME_SHAPE
    assert wall >= 1.0
    assert wall < 5.0  # (a loose bound: the machine may be busy)
    env.close()
    plt.close("all")


@pytest.mark.parametrize("env_id", ["IRS/YawTracking-v1", "IRS/Treadmill-v1"])
def test_an_env_that_rendered_deep_copies_and_the_copy_draws_its_own_frames(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(1, np.float32))
    frame = env.render()
    twin = copy.deepcopy(env)
    np.testing.assert_array_equal(twin.render(), frame)
    twin.step(np.ones(1, np.float32))
    env.step(np.ones(1, np.float32))
    np.testing.assert_array_equal(twin.render(), env.render())
    assert twin.unwrapped._renderer is not env.unwrapped._renderer


def test_a_vector_env_that_rendered_deep_copies():
    venv = gym.make_vec(
        "IRS/YawTracking-v1", 2, vectorization_mode="vector_entry_point", render_mode="rgb_array"
    )
    venv.reset(seed=0)
    venv.step(np.zeros((2, 1), np.float32))
    frames = venv.render()
    for mine, theirs in zip(copy.deepcopy(venv).render(), frames, strict=True):
        np.testing.assert_array_equal(mine, theirs)
