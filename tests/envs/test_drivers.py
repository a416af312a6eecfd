"""Drivers: the fixed maneuvers' formulas, reproducibility, the training driver's reach."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.integrate

from irs_gym.envs import YawTrackingEnv
from irs_gym.envs import drivers as d

T = np.arange(0, 20.0, 0.01)


def test_sine_driver_is_the_paper_sine_at_its_amplitude_and_frequency():
    drv = d.SineDriver(amplitude=0.4, frequency=0.5)
    np.testing.assert_allclose(drv.command(T), 0.4 * np.sin(2 * np.pi * 0.5 * T), atol=1e-15)
    late = d.SineDriver(amplitude=0.4, frequency=2.0, start=1.0)
    assert np.all(late.command(T[T < 1.0]) == 0.0)
    # The dominant FFT bin is the requested frequency.
    spectrum = np.abs(np.fft.rfft(late.command(T)))
    freqs = np.fft.rfftfreq(T.size, 0.01)
    assert freqs[np.argmax(spectrum)] == pytest.approx(2.0, abs=0.05)


def test_step_driver_steps_at_its_start():
    c = d.StepDriver(amplitude=-0.3, start=0.5).command(T)
    assert np.all(c[T < 0.5] == 0.0)
    assert np.all(c[T >= 0.5] == -0.3)


def test_chirp_phase_is_the_integral_of_a_linear_frequency_sweep():
    # Independent reference: integrate f(t) = f0 + (f1 - f0) t / D (then f1) numerically.
    drv = d.ChirpDriver(amplitude=0.7, start_frequency=0.2, end_frequency=2.0, duration=10.0)
    t = np.linspace(0, 14, 140001)
    freq = np.where(t <= 10.0, 0.2 + 0.18 * t, 2.0)
    cycles = scipy.integrate.cumulative_trapezoid(freq, t, initial=0.0)
    np.testing.assert_allclose(drv.command(t), 0.7 * np.sin(2 * np.pi * cycles), atol=1e-6)


def test_double_lane_change_is_two_mirrored_sine_periods():
    drv = d.LaneChangeDriver(amplitude=0.3, duration=1.5, start=1.0, hold=1.0)
    c = drv.command(T)
    assert np.all(c[T < 1.0] == 0.0)
    first = (T >= 1.0) & (T < 2.5)
    second = (T >= 3.5) & (T < 5.0)
    np.testing.assert_allclose(c[second], -c[first], atol=1e-12)
    # One full sine period: zero mean, so the heading returns.
    assert abs(c[first].sum()) < 1e-9
    assert np.all(c[T >= 5.0] == 0.0)
    single = d.LaneChangeDriver(double=False).command(T)
    assert np.all(single[T >= 2.5] == 0.0)


def test_step_sequence_and_sum_of_sines_evaluate_their_definition():
    seq = d.StepSequenceDriver(times=(0.5, 1.0), levels=(0.2, -0.1))
    assert seq.command(np.array([0.0, 0.5, 0.99, 1.0, 5.0])).tolist() == [0.0, 0.2, 0.2, -0.1, -0.1]
    sos = d.SumOfSinesDriver((0.1, 0.2), (0.5, 1.5), (0.0, 1.0))
    expect = 0.1 * np.sin(np.pi * T) + 0.2 * np.sin(3 * np.pi * T + 1.0)
    np.testing.assert_allclose(sos.command(T), expect, atol=1e-15)


@pytest.mark.parametrize("driver", [d.MultisineDriver(), d.RandomDriver(), d.RandomLanePath()])
def test_randomized_drivers_are_reproducible_from_the_generator(driver):
    a = driver.episode(np.random.default_rng(5))
    b = driver.episode(np.random.default_rng(5))
    c = driver.episode(np.random.default_rng(6))
    assert a == b
    assert a != c
    assert driver.randomized


@pytest.mark.parametrize("driver", [d.RandomDriver(), d.MultisineDriver(n_sines=3)])
def test_drawn_drivers_are_what_their_validated_constructor_builds(driver):
    # The drawn fixed drivers skip their checks; rebuilding one through its
    # constructor (which checks every field) gives an equal driver.
    for seed in range(200):
        drawn = driver.episode(np.random.default_rng(seed))
        rebuilt = dataclasses.replace(drawn)
        assert rebuilt == drawn
        for f in dataclasses.fields(drawn):
            assert type(getattr(rebuilt, f.name)) is type(getattr(drawn, f.name))


def test_batched_commands_equal_each_drivers_command_to_the_bit():
    t = np.arange(1002) * 0.01
    drawn = [d.RandomDriver().episode(np.random.default_rng(seed)) for seed in range(80)]
    drawn += [d.SumOfSinesDriver((0.2, 0.1), (0.5, 2.0), (0.0, 1.0)), d.LaneChangeDriver()]
    drawn += [d.SineDriver(start=2.0), d.ChirpDriver(start=1.5, duration=3.0), d.StepDriver()]
    kinds = {type(x) for x in drawn}
    assert len(kinds) == 6
    for cls in kinds:
        group = [x for x in drawn if type(x) is cls]
        batch = cls.commands(group, t)
        assert batch.shape == (t.size, len(group))
        for column, driver in zip(batch.T, group, strict=True):
            assert column.tobytes() == driver.command(t).tobytes(), cls.__name__
    assert d.SineDriver.commands([], t).shape == (t.size, 0)
    steps = [x for x in drawn if isinstance(x, d.StepSequenceDriver)]
    backwards = t[::-1]  # (the batched step sequence counts switches in sorted times)
    np.testing.assert_array_equal(
        d.StepSequenceDriver.commands(steps, backwards)[:, 0], steps[0].command(backwards)
    )


@pytest.mark.parametrize(
    "driver",
    [d.SineDriver(), d.StepDriver(), d.ChirpDriver(), d.LaneChangeDriver(), d.LaneChangePath()],
)
def test_fixed_drivers_ignore_the_generator(driver):
    assert driver.episode(np.random.default_rng(1)) is driver
    assert not driver.randomized


def test_multisine_total_amplitude_stays_in_its_range():
    drv = d.MultisineDriver(n_sines=5, amplitude=(0.2, 0.5), frequency=(0.5, 2.0))
    for seed in range(20):
        sos = drv.episode(np.random.default_rng(seed))
        assert 0.2 <= sum(sos.amplitudes) <= 0.5 + 1e-12
        assert all(0.5 <= f <= 2.0 for f in sos.frequencies)


def test_random_driver_draws_every_kind():
    kinds = {type(d.RandomDriver().episode(np.random.default_rng(s))) for s in range(40)}
    assert kinds == {d.SumOfSinesDriver, d.StepSequenceDriver, d.SineDriver, d.ChirpDriver}


def test_training_driver_engages_saturation_and_the_rate_limits():
    # The plant's own flags, over a few default-driver episodes.
    env = YawTrackingEnv(episode_length=5.0)
    saturated = np.zeros(2, bool)
    rate_limited = np.zeros(2)
    for seed in range(6):
        env.reset(seed=seed)
        for _ in range(500):
            _, _, _, _, info = env.step(np.zeros(1, np.float32))
            saturated |= info["saturated"]
            rate_limited += info["rate_limited"]
    assert saturated[0]  # the driver's front command passes +-1 V
    assert rate_limited[0] > 0  # and the front servo hits its 6 rad/s


def test_lateral_driver_command_is_the_documented_pd_law():
    drv = d.LateralPositionDriver(path="lane_change", natural_frequency=2.0, damping=0.5)
    cmd = drv.command(
        *(np.array([x]) for x in (0.3, 0.1, 0.05, 0.1, 0.02, 3.0, 5.0)),
    )
    expect = (0.05 + 4.0 * 0.2 + 2 * 0.5 * 2.0 * (0.1 - 3.0 * 0.02)) / 5.0
    assert cmd[0] == pytest.approx(expect)


def test_lane_change_path_alternates_lanes_smoothly():
    path = d.LaneChangePath(offset=0.25, interval=3.0, transition=1.0, start=1.0)
    y, _, _ = path.position(T)
    assert np.all(y[T < 1.0] == 0.0)
    assert y[np.searchsorted(T, 2.5)] == pytest.approx(0.25)
    assert y[np.searchsorted(T, 5.5)] == pytest.approx(-0.25)
    fine = np.arange(0, 20.0, 0.0005)
    y_fine, rate_fine, accel_fine = path.position(fine)
    np.testing.assert_allclose(np.gradient(y_fine, fine)[1:-1], rate_fine[1:-1], atol=2e-3)
    # The raised cosine's acceleration jumps where a change starts and ends.
    edges = np.concatenate([1.0 + 3.0 * np.arange(7), 2.0 + 3.0 * np.arange(7)])
    smooth = np.min(np.abs(fine[:, None] - edges[None, :]), axis=1) > 0.001
    np.testing.assert_allclose(np.gradient(rate_fine, fine)[smooth], accel_fine[smooth], atol=2e-2)
    assert path.max_offset == 0.25


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: d.SineDriver(frequency=0.0), "sine frequency"),
        (lambda: d.ChirpDriver(duration=-1.0), "chirp duration"),
        (lambda: d.StepSequenceDriver((1.0, 0.5), (0.1, 0.2)), "times must increase"),
        (lambda: d.SumOfSinesDriver((0.1,), (1.0, 2.0), (0.0,)), "one equal length"),
        (lambda: d.MultisineDriver(amplitude=(0.5, 0.1)), "low <= high"),
        (lambda: d.RandomDriver(kinds=("sine", "square")), "random kinds"),
        (lambda: d.LateralPositionDriver(path="spiral"), "unknown path 'spiral'"),
        (lambda: d.make_driver("sine", {"amplitud": 0.1}), "unknown 'sine' driver option"),
        (lambda: d.make_driver(d.SineDriver(), {"amplitude": 0.1}), "driver_options apply"),
        (lambda: d.make_driver(3), "driver must be a Driver"),
    ],
)
def test_bad_driver_options_raise(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_random_lane_path_must_be_drawn_before_use():
    with pytest.raises(ValueError, match="episode"):
        d.RandomLanePath().position(T)
