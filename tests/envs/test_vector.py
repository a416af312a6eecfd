"""Native vector envs: equal to N single envs to the bit, autoreset included."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import irs_gym
from irs_gym.envs import core as core_module
from irs_gym.envs import info as info_module
from irs_gym.envs.drivers import StepSequenceDriver, SumOfSinesDriver

N = 4

CASES = [
    ("IRS/YawTracking-v1", {"episode_length": 0.3}),
    (
        "IRS/YawTracking-v1",
        {
            "episode_length": 0.25,
            "speed": (2.5, 3.5),
            "randomize": 0.15,
            "yaw_rate_noise": 0.03,
            "sensor_arm": 8192,
            "history": 3,
        },
    ),
    ("IRS/BicycleYaw-v1", {"episode_length": 0.2, "driver": "multisine"}),
    ("IRS/YawTracking-v1", {"episode_length": 0.2, "driver": "sine", "yaw_rate_noise": 0.02}),
    ("IRS/YawTracking-v1", {"episode_length": 0.2, "driver": "step"}),
    ("IRS/YawTracking-v1", {"episode_length": 0.2, "driver": "chirp"}),
    ("IRS/YawTracking-v1", {"episode_length": 0.2, "driver": "lane_change"}),
    (
        "IRS/YawTracking-v1",
        {"episode_length": 0.2, "driver": "random", "driver_options": {"kinds": "steps"}},
    ),
    (
        "IRS/YawTracking-v1",
        {
            "episode_length": 0.2,
            "driver": SumOfSinesDriver((0.2, 0.5), (0.7, 2.0), (0.0, 1.0)),
            "sideslip_limit": 0.2,
        },
    ),
    (
        "IRS/YawTracking-v1",
        {"episode_length": 0.2, "driver": StepSequenceDriver((0.05, 0.1), (0.5, -0.5))},
    ),
    ("IRS/Treadmill-v1", {"episode_length": 0.3, "speed_profile": "ramp"}),
    (
        "IRS/Treadmill-v1",
        {"episode_length": 0.3, "driver_options": {"path": "lane_change"}, "yaw_rate_noise": 0.02},
    ),
    (
        "IRS/Treadmill-v1",
        {"episode_length": 0.3, "sensor_arm": True, "speed_profile": "steps"},
    ),
]


def _compare(vec: gym.vector.VectorEnv, sync: gym.vector.VectorEnv, steps: int, seed) -> int:
    obs_v, info_v = vec.reset(seed=seed)
    obs_s, info_s = sync.reset(seed=seed)
    np.testing.assert_array_equal(obs_v, obs_s)
    rng = np.random.default_rng(0)
    resets = 0
    for k in range(steps):
        actions = rng.uniform(-1.3, 1.3, (N, 1)).astype(np.float32)
        out_v = vec.step(actions)
        out_s = sync.step(actions)
        for a, b, what in zip(
            out_v[:4], out_s[:4], ("obs", "reward", "term", "trunc"), strict=True
        ):
            np.testing.assert_array_equal(a, b, err_msg=f"{what} at step {k}")
        info_v, info_s = out_v[4], out_s[4]
        assert set(info_v) == set(info_s)
        for key in info_s:
            np.testing.assert_array_equal(info_v[key], info_s[key], err_msg=f"{key} at {k}")
        resets += int(np.sum(out_v[2] | out_v[3]))
    return resets


@pytest.mark.parametrize(("env_id", "options"), CASES)
def test_vector_env_equals_single_envs_to_the_bit_with_autoreset(env_id, options):
    vec = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **options)
    sync = gym.make_vec(env_id, num_envs=N, vectorization_mode="sync", **options)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    resets = _compare(vec, sync, 70, seed=21)
    assert resets >= N  # every env went through at least one autoreset
    # A list of seeds, then unseeded resets that continue each generator.
    _compare(vec, sync, 10, seed=[5, 9, 2, 7])
    _compare(vec, sync, 10, seed=None)


@pytest.mark.parametrize(("env_id", "options"), CASES)
def test_a_period_writes_every_info_entry_of_every_env(env_id, options, monkeypatch):
    # After a step hands out its info, the core's next period writes a new,
    # unset info array (irs_gym.envs.core._own_info): NaN-filled here, the
    # vector env must still equal the single envs (which keep one array).
    def nan_filled(entries, n_envs, fill=True):
        out = info_module.entry_major(entries, n_envs)
        if not fill:
            out[:] = np.nan
        return out

    monkeypatch.setattr(core_module, "entry_major", nan_filled)
    vec = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **options)
    sync = gym.make_vec(env_id, num_envs=N, vectorization_mode="sync", **options)
    assert _compare(vec, sync, 40, seed=3) >= 1


def test_vector_env_spaces_layout_and_properties():
    vec = gym.make_vec(
        "IRS/YawTracking-v1", num_envs=3, vectorization_mode="vector_entry_point", speed=(2.0, 4.0)
    )
    single = gym.make("IRS/YawTracking-v1", speed=(2.0, 4.0))
    assert vec.single_observation_space == single.observation_space
    assert vec.observation_space.shape == (3, 7)
    assert vec.action_space.shape == (3, 1)
    assert vec.observation_layout == single.unwrapped.observation_layout
    vec.reset(seed=0)
    assert vec.speed.shape == (3,)
    assert np.all((vec.speed >= 2.0) & (vec.speed <= 4.0))
    assert vec.yaw_rate_scale.shape == (3,)
    assert isinstance(vec.unwrapped, irs_gym.envs.YawTrackingVectorEnv)


def test_vector_info_holds_per_env_arrays_and_masks():
    vec = gym.make_vec("IRS/Treadmill-v1", num_envs=3, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    _, _, _, _, info = vec.step(np.zeros((3, 1), np.float32))
    for key in (
        "yaw_rate",
        "yaw_rate_ref",
        "front_cmd",
        "rear_cmd",
        "speed",
        "belt_speed",
        "belt_x",
        "belt_y",
        "belt_heading",
        "off_belt",
        "reward_tracking",
    ):
        assert info[key].shape == (3,)
        assert info["_" + key].all()
    assert info["saturated"].shape == (3, 2)
    assert info["saturated"].dtype == bool
    assert info["rate_limited"].shape == (3, 2)


def test_actions_of_autoresetting_envs_are_ignored_others_must_be_finite():
    vec = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        episode_length=0.02,
    )
    vec.reset(seed=0)
    vec.step(np.zeros((2, 1), np.float32))
    _, _, _, truncated, _ = vec.step(np.zeros((2, 1), np.float32))
    assert truncated.all()
    _, reward, _, _, _ = vec.step(np.full((2, 1), np.nan, np.float32))  # both autoreset
    np.testing.assert_array_equal(reward, 0.0)
    with pytest.raises(ValueError, match="action must be finite"):
        vec.step(np.array([[0.0], [np.inf]], np.float32))


def test_vector_env_warns_when_max_episode_steps_cuts_the_episode_short():
    with pytest.warns(UserWarning, match="truncates episodes before"):
        irs_gym.envs.YawTrackingVectorEnv(num_envs=2, max_episode_steps=10)


@pytest.mark.parametrize("steps", [0, -3, 2.5, True, "10"])
def test_vector_env_rejects_a_bad_max_episode_steps_before_any_warning(steps):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (no "truncates episodes" warning first)
        with pytest.raises(ValueError, match=r"max_episode_steps must be an integer >= 1"):
            irs_gym.envs.YawTrackingVectorEnv(num_envs=2, max_episode_steps=steps)


def test_vector_env_takes_a_numpy_integer_max_episode_steps():
    vec = irs_gym.envs.YawTrackingVectorEnv(num_envs=2, max_episode_steps=np.int64(1000))
    assert vec.core.max_steps == 1000


def test_vector_env_rejects_bad_options_and_seeds():
    with pytest.raises(ValueError, match="unknown IRS/YawTracking-v1 option"):
        irs_gym.envs.YawTrackingVectorEnv(num_envs=2, sped=3.0)
    with pytest.raises(ValueError, match="num_envs must be"):
        irs_gym.envs.YawTrackingVectorEnv(num_envs=0)
    vec = irs_gym.envs.YawTrackingVectorEnv(num_envs=2)
    with pytest.raises(ValueError, match="2 seeds"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"seed must be an int, None or 2 seeds .*got 1\.0"):
        vec.reset(seed=1.0)


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
@pytest.mark.parametrize("env_id", ["IRS/YawTracking-v1", "IRS/Treadmill-v1"])
def test_other_autoreset_modes_equal_sync_vector_env_to_the_bit(env_id, mode):
    options = {"episode_length": 0.1, "yaw_rate_noise": 0.01}
    vec = gym.make_vec(
        env_id, num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=mode, **options
    )
    sync = gym.make_vec(
        env_id,
        num_envs=N,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **options,
    )
    assert vec.metadata["autoreset_mode"] == mode
    vec.reset(seed=3)
    sync.reset(seed=3)
    rng = np.random.default_rng(1)
    finals = 0
    for k in range(35):
        actions = rng.uniform(-1, 1, (N, 1)).astype(np.float32)
        out_v, out_s = vec.step(actions), sync.step(actions)
        for a, b in zip(out_v[:4], out_s[:4], strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"step {k}")
        info_v, info_s = out_v[4], out_s[4]
        assert set(info_v) == set(info_s)
        for key in info_s:
            if key == "final_obs":
                for x, y in zip(info_v[key], info_s[key], strict=True):
                    assert (x is None) == (y is None)
                    if x is not None:
                        np.testing.assert_array_equal(x, y)
                finals += sum(x is not None for x in info_v[key])
            elif key == "final_info":
                for sub in info_s[key]:
                    np.testing.assert_array_equal(info_v[key][sub], info_s[key][sub])
            else:
                np.testing.assert_array_equal(info_v[key], info_s[key], err_msg=f"{key} {k}")
        done = out_v[2] | out_v[3]
        if mode is AutoresetMode.DISABLED and done.any():
            obs_v, ri_v = vec.reset(options={"reset_mask": done})
            obs_s, ri_s = sync.reset(options={"reset_mask": done})
            np.testing.assert_array_equal(obs_v, obs_s)
            for key in ri_s:
                np.testing.assert_array_equal(ri_v[key], ri_s[key], err_msg=key)
            finals += int(done.sum())
    assert finals >= N * 3


def test_bad_autoreset_mode_and_reset_mask_raise():
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        irs_gym.envs.YawTrackingVectorEnv(num_envs=2, autoreset_mode="sometimes")
    vec = irs_gym.envs.YawTrackingVectorEnv(num_envs=2)
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(seed=0, options={"reset_mask": np.zeros(2, bool)})
    with pytest.raises(ValueError, match="only the 'reset_mask' option"):
        vec.reset(seed=0, options={"speed": 3.0})
