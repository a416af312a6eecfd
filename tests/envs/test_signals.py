"""The counter-based stream and the compiled drivers and paths of irs_gym.envs.signals."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registration)
from irs_gym.dynamics import random_stream as rs
from irs_gym.envs import drivers as d
from irs_gym.envs import lateral_driver as ld
from irs_gym.envs import signals as s
from irs_gym.envs.driver_base import OpenLoopDriver
from irs_gym.envs.lateral_driver import LaneChangePath, RandomLanePath


def _streams(program: s.DriverProgram, n: int, path: np.ndarray | None = None) -> rs.Streams:
    params = np.zeros((n, program.width))
    if int(program.spec[0]) == s.FIXED:
        params[:] = program.spec[1:]
    return rs.Streams(
        keys=np.arange(1, n + 1, dtype=np.uint64) * np.uint64(7919),
        episodes=np.zeros(n, np.int64),
        spec=program.spec,
        params=params,
        cursor=np.zeros((n, program.cursor_columns)),
        path=np.zeros(len(ld.PATH_ROW)) if path is None else path,
        table=np.zeros((1, 1)),
    )


def _start(rows: np.ndarray, streams: rs.Streams) -> None:
    # A reset: the cursors, and a randomized driver's draw.
    s.start_episodes(rows, streams)
    if int(streams.spec[0]) in (s.DRAW_MULTISINE, s.DRAW_RANDOM):
        s.draw_drivers(rows, streams)


def _fronts(streams: rs.Streams, e: int, steps: int, dt: float = 0.01) -> np.ndarray:
    # Env e's open-loop commands at steps 0 .. steps - 1, in order.
    n = streams.params.shape[0]
    rows, at, out = np.array([e], np.int64), np.zeros(n, np.int64), np.zeros((n, 2))
    values = []
    for k in range(steps):
        at[e] = k
        s.open_loop_fronts(rows, at, dt, streams, out, 1)
        values.append(out[e, 1])
    return np.array(values)


def test_uniforms_are_in_the_unit_interval_and_look_uniform():
    keys, eps = np.array([12345], np.uint64), np.zeros(1, np.int64)
    out = np.empty((1, 20000))
    rs.uniforms(keys, eps, np.zeros(1, np.int64), rs.STREAM_SPEED, 0, out)
    u = out[0]
    assert u.min() >= 0.0 and u.max() < 1.0  # noqa: PT018
    assert abs(u.mean() - 0.5) < 0.01 and abs(u.var() - 1 / 12) < 0.003  # noqa: PT018
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.03


def test_normals_have_zero_mean_and_unit_variance():
    z = np.array([rs.normal(np.uint64(99), 3, rs.STREAM_NOISE, k) for k in range(20000)])
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03  # noqa: PT018


def test_each_part_of_the_counter_changes_the_draw():
    base = rs.uniform(np.uint64(5), 2, rs.STREAM_NOISE, 10)
    assert base == rs.uniform(np.uint64(5), 2, rs.STREAM_NOISE, 10)
    for other in (
        rs.uniform(np.uint64(6), 2, rs.STREAM_NOISE, 10),
        rs.uniform(np.uint64(5), 3, rs.STREAM_NOISE, 10),
        rs.uniform(np.uint64(5), 2, rs.STREAM_SPEED, 10),
        rs.uniform(np.uint64(5), 2, rs.STREAM_NOISE, 11),
    ):
        assert other != base


def test_the_uniform_stream_serves_randomization_draws_in_order():
    keys, eps = np.array([1, 2], np.uint64), np.array([0, 4], np.int64)
    a, b = rs.UniformStream(keys, eps, 1), rs.UniformStream(keys, eps, 1)
    first = a.uniform(0.0, 1.0, size=3)
    np.testing.assert_array_equal(first, b.uniform(0.0, 1.0, size=3))
    assert a.uniform(2.0, 4.0) == 2.0 + 2.0 * b.uniform()
    assert a.random() == b.random(size=1)[0]  # (the same counter for both methods)
    assert not np.array_equal(first, rs.UniformStream(keys, eps, 0).uniform(0.0, 1.0, size=3))


@pytest.mark.parametrize(
    "driver",
    [
        d.SineDriver(amplitude=0.4, frequency=1.3, phase=0.2, start=0.5),
        d.StepDriver(amplitude=-0.7, start=1.0),
        d.ChirpDriver(amplitude=0.5, start_frequency=0.2, end_frequency=3.0, duration=2.0),
        d.LaneChangeDriver(),
        d.LaneChangeDriver(double=False),
        d.SumOfSinesDriver((0.1, 0.3), (0.5, 2.0), (0.0, 1.0)),
        d.StepSequenceDriver((0.0, 0.55, 1.2), (0.3, -0.5, 0.9)),
    ],
)
def test_a_fixed_driver_compiles_to_its_own_command(driver):
    streams = _streams(s.driver_program(driver), 1)
    t = np.arange(400) * 0.01
    _start(np.zeros(1, np.int64), streams)
    # (Sines by rotation: rounding, a few units in the last place per step.)
    np.testing.assert_allclose(_fronts(streams, 0, 400), driver.command(t), rtol=0, atol=1e-12)


@pytest.mark.parametrize("driver", [d.MultisineDriver(), d.RandomDriver()])
def test_randomized_drivers_draw_per_episode_within_their_ranges(driver):
    program = s.driver_program(driver)
    streams = _streams(program, 40)
    rows = np.arange(40, dtype=np.int64)
    _start(rows, streams)
    first = np.array([_fronts(streams, e, 300) for e in rows])
    high = driver.amplitude[1]
    assert np.abs(first).max() <= high + 1e-12
    assert len({row.tobytes() for row in first}) == 40  # every env its own maneuver
    streams.episodes[:] = 1
    _start(rows, streams)
    second = np.array([_fronts(streams, e, 300) for e in rows])
    assert not np.array_equal(first, second)
    streams.episodes[:] = 0
    _start(rows, streams)
    np.testing.assert_array_equal(np.array([_fronts(streams, e, 300) for e in rows]), first)


def test_the_random_driver_draws_every_kind():
    streams = _streams(s.driver_program(d.RandomDriver()), 200)
    _start(np.arange(200, dtype=np.int64), streams)
    kinds = set(streams.params[:, 0].astype(int).tolist())
    assert kinds == {s.SUM_OF_SINES, s.RANDOM_STEPS, s.SINE, s.CHIRP}


def test_the_random_step_sequence_holds_levels_for_the_drawn_times():
    driver = d.RandomDriver(kinds=("steps",), hold=(0.3, 0.5))
    streams = _streams(s.driver_program(driver), 1)
    _start(np.zeros(1, np.int64), streams)
    u = _fronts(streams, 0, 3000)  # 30 s: no end to the sequence
    switches = np.flatnonzero(np.diff(u)) + 1
    holds = np.diff(switches) * 0.01
    assert holds.min() >= 0.3 - 0.011 and holds.max() <= 0.5 + 0.011  # noqa: PT018
    assert switches[-1] > 2900


def test_the_fixed_lane_path_compiles_to_its_own_position():
    path = LaneChangePath(offset=0.2, interval=1.0, transition=1.5, start=0.5)  # overlapping
    streams = _streams(s.driver_program(d.StepDriver()), 1, ld.path_program(path))
    _start(np.zeros(1, np.int64), streams)
    got = ld.path_samples(streams, 0, np.arange(800), 0.01)
    want = np.stack(path.position(np.arange(800) * 0.01), 1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_the_random_lane_path_stays_within_its_offset_and_is_smooth():
    path = RandomLanePath(max_offset=0.25)
    streams = _streams(s.driver_program(d.StepDriver()), 1, ld.path_program(path))
    _start(np.zeros(1, np.int64), streams)
    dt = 0.01
    got = ld.path_samples(streams, 0, np.arange(6000), dt)
    y, rate = got[:, 0], got[:, 1]
    assert np.abs(y).max() <= 0.25 and np.ptp(y) > 0.1  # noqa: PT018
    np.testing.assert_allclose(np.diff(y) / dt, 0.5 * (rate[1:] + rate[:-1]), atol=0.01)


@dataclass(frozen=True)
class _Ramp(OpenLoopDriver):
    slope: float = 0.1

    def command(self, t):
        return self.slope * np.asarray(t, dtype=float)


def test_a_driver_class_the_kernel_does_not_know_is_tabulated():
    env = gym.make("IRS/YawTracking-v1", driver=_Ramp(), episode_length=0.2)
    obs, _ = env.reset(seed=0)
    fronts = [obs[3]]
    for _ in range(5):
        obs, *_ = env.step(np.zeros(1, np.float32))
        fronts.append(obs[3])
    np.testing.assert_allclose(fronts, 0.1 * np.arange(6) * 0.01, rtol=1e-6)
