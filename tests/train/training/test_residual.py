"""Residual policies: zero correction at the start, an authority that never hurts on validation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from irs_gym.validation import ParameterError
from train.training.authority import AuthoritySchedule
from train.training.residual import ResidualPolicy, make_base_policy, zero_correction
from train.training.residual_gate import choose_authority


@pytest.mark.parametrize("algo", ["ppo", "a2c", "sac", "td3"])
def test_zero_correction_makes_a_new_model_command_exactly_nothing(algo: str) -> None:
    from train.training.algos import algo_class

    env = gym.make("IRS/YawTracking-v1", episode_length=1.0)
    model = algo_class(algo)("MlpPolicy", env, seed=0, device="cpu")
    obs = np.random.default_rng(0).normal(size=(64, *env.observation_space.shape))
    before, _ = model.predict(obs.astype(np.float32), deterministic=True)
    assert np.abs(before).max() > 0  # a fresh network commands something
    zero_correction(model)
    after, _ = model.predict(obs.astype(np.float32), deterministic=True)
    np.testing.assert_array_equal(after, np.zeros_like(after))


class _Constant:
    """A correction policy with a fixed output (SB3's predict signature)."""

    def __init__(self, value: float) -> None:
        self.value = value

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full((np.asarray(obs).shape[0], 1), self.value, dtype=np.float32), state


def test_a_residual_with_zero_authority_is_its_base_to_the_bit() -> None:
    env = gym.make("IRS/YawTracking-v1", episode_length=2.0, driver="sine")
    base = make_base_policy("dac", env)
    residual = ResidualPolicy(_Constant(1.0), make_base_policy("dac", env), scale=0.0)
    nudged = ResidualPolicy(_Constant(1.0), make_base_policy("dac", env), scale=0.1)
    obs, _ = env.reset(seed=0)
    states = [None, None, None]
    for k in range(200):
        start = np.array([k == 0])
        a_base, states[0] = base.predict(obs, states[0], start)
        a_res, states[1] = residual.predict(obs, states[1], start)
        a_nudged, states[2] = nudged.predict(obs, states[2], start)
        np.testing.assert_array_equal(a_res, a_base)
        np.testing.assert_allclose(a_nudged, np.clip(a_base + 0.1, -1, 1), atol=1e-7)
        obs, *_ = env.step(a_res)


def test_a_negative_residual_scale_is_refused() -> None:
    env = gym.make("IRS/YawTracking-v1")
    with pytest.raises(ParameterError, match="residual scale"):
        ResidualPolicy(_Constant(0.0), make_base_policy("dac", env), scale=-0.1)


def test_the_authority_is_the_best_mean_among_those_nowhere_worse_than_the_base() -> None:
    scores = {
        0.0: {"nominal@3": 0.010, "as_built@3": 0.080},
        0.25: {"nominal@3": 0.009, "as_built@3": 0.070},  # better everywhere
        0.5: {"nominal@3": 0.0100, "as_built@3": 0.050},  # best mean, equal on nominal
        1.0: {"nominal@3": 0.030, "as_built@3": 0.010},  # best mean of all, worse on nominal
    }
    authority, candidates = choose_authority(scores, tolerance=1e-4)
    assert authority == 0.5
    assert [candidates[k]["safe"] for k in ("0", "0.25", "0.5", "1")] == [True, True, True, False]
    assert candidates["0.5"]["mean"] == pytest.approx(0.030)


def test_the_authority_falls_back_to_the_base_when_every_correction_hurts_somewhere() -> None:
    scores = {
        0.0: {"a": 0.01, "b": 0.02},
        0.5: {"a": 0.001, "b": 0.0203},  # much better on a, 3e-4 worse on b
    }
    assert choose_authority(scores, tolerance=1e-4)[0] == 0.0
    assert choose_authority(scores, tolerance=1e-3)[0] == 0.5


def test_the_authority_choice_needs_the_base_and_the_same_cells() -> None:
    with pytest.raises(ParameterError, match="authority 0"):
        choose_authority({0.5: {"a": 0.1}})
    with pytest.raises(ParameterError, match="other cells"):
        choose_authority({0.0: {"a": 0.1}, 0.5: {"b": 0.1}})


def test_the_authority_schedule_is_linear_between_its_speeds_and_held_past_them() -> None:
    schedule = AuthoritySchedule((2.0, 3.0, 4.5), (0.5, 0.0, 1.0))
    np.testing.assert_allclose(
        schedule.gain_at([1.0, 2.0, 2.5, 3.0, 3.75, 4.5, 9.0]), [0.5, 0.5, 0.25, 0.0, 0.5, 1.0, 1.0]
    )
    assert AuthoritySchedule.constant(0.25).gain_at(7.0) == 0.25
    for speeds, gains, needle in [
        ((2.0, 2.0), (0.1, 0.2), "increase strictly"),
        ((2.0,), (1.5,), r"in \[0, 1\]"),
        ((2.0, 3.0), (0.1,), "one gain per speed"),
    ]:
        with pytest.raises(ParameterError, match=needle):
            AuthoritySchedule(speeds, gains)


def test_a_run_without_a_choice_has_gain_one_and_a_damaged_choice_is_named(tmp_path) -> None:
    from train.training.authority import AUTHORITY_FILE, read_authority

    assert read_authority(tmp_path) == AuthoritySchedule.constant(1.0)
    (tmp_path / AUTHORITY_FILE).write_text('{"authority": 0.5}')
    with pytest.raises(ParameterError, match=r"residual_authority\.json"):
        read_authority(tmp_path)


def test_the_residual_reads_its_gain_off_the_observed_speed() -> None:
    schedule = AuthoritySchedule((3.0, 4.0), (0.0, 1.0))
    for speed, gain in [(3.0, 0.0), (3.5, 0.5), (4.5, 1.0)]:
        env = gym.make("IRS/YawTracking-v1", episode_length=1.0, driver="sine", speed=speed)
        base = make_base_policy("dac", env)
        residual = ResidualPolicy(_Constant(1.0), make_base_policy("dac", env), 0.2, schedule)
        obs, _ = env.reset(seed=0)
        s_base = s_res = None
        for k in range(30):
            start = np.array([k == 0])
            a_base, s_base = base.predict(obs, s_base, start)
            a_res, s_res = residual.predict(obs, s_res, start)
            expected = np.clip(a_base.astype(np.float64) + 0.2 * gain, -1, 1).astype(np.float32)
            np.testing.assert_array_equal(a_res, expected)
            obs, *_ = env.step(a_res)
