"""Unstable drawn cars are never simulated: the as-built draw rejects and redraws them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym  # noqa: F401  (registers the envs)
from irs_gym.catalogue import get_vehicle
from irs_gym.envs.randomization import MAX_DRAWS, Randomization, is_stable_enough
from irs_gym.validation import ParameterError

IRS2 = get_vehicle("irs2")


def _inside(space: gym.spaces.Box, obs: np.ndarray) -> bool:
    return bool(np.all((obs >= space.low) & (obs <= space.high)))


def test_the_seed_46_car_at_10_mps_stays_inside_the_observation_space_all_episode() -> None:
    # Seed 46 drew a car that diverged (yaw rate 4e38, an inf observation, no termination).
    env = gym.make("IRS/YawTracking-v1", speed=10.0, randomize=0.9)
    obs, _ = env.reset(seed=46)
    assert is_stable_enough(env.unwrapped.plant_vehicle.chassis, 10.0, IRS2.chassis)
    steps = 0
    done = False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
        assert _inside(env.observation_space, obs), steps
        assert np.isfinite(reward)
        steps += 1
        done = terminated or truncated
    assert steps == 1000


@pytest.mark.parametrize("speed", [4.5, 10.0])
def test_randomize_0_9_episodes_stay_inside_the_observation_space(speed: float) -> None:
    # 64 seeds (0..63, with 46), whole episodes, zero and bang-bang rear commands.
    vec = gym.make_vec(
        "IRS/YawTracking-v1", 64, vectorization_mode="vector_entry_point", speed=speed,
        randomize=0.9,
    )  # fmt: skip
    space = vec.single_observation_space
    rng = np.random.default_rng(0)
    for bang_bang in (False, True):
        obs, _ = vec.reset(seed=0)
        for _ in range(1000):
            action = rng.choice([-1.0, 1.0], size=(64, 1)) if bang_bang else np.zeros((64, 1))
            obs, reward, *_ = vec.step(action.astype(np.float32))
            assert _inside(space, obs)
            assert np.isfinite(reward).all()


def test_an_unstable_draw_is_replaced_by_the_next_draw_of_the_same_generator() -> None:
    draw = Randomization.parse(0.9)
    speed = 10.0
    for seed in range(200):
        draws = np.random.default_rng(seed)
        first = draw.sample(IRS2, draws)
        if not is_stable_enough(first.chassis, speed, IRS2.chassis):
            break
    else:
        pytest.fail("no unstable first draw in 200 seeds")
    replay = np.random.default_rng(seed)
    candidates = [draw.sample(IRS2, replay) for _ in range(MAX_DRAWS)]
    expected = next(c for c in candidates if is_stable_enough(c.chassis, speed, IRS2.chassis))
    got = draw.sample(IRS2, np.random.default_rng(seed), max_speed=speed)
    assert got == expected
    assert got != first


def test_a_stable_first_draw_is_kept_unchanged() -> None:
    draw = Randomization.parse("as_built")
    for seed in range(20):
        plain = draw.sample(IRS2, np.random.default_rng(seed))
        checked = draw.sample(IRS2, np.random.default_rng(seed), max_speed=3.0)
        assert checked == plain


def test_a_randomization_that_draws_only_unstable_cars_raises_a_one_line_error() -> None:
    # A rear axle with a hundredth of its cornering stiffness oversteers far past 10 m/s.
    env = gym.make(
        "IRS/YawTracking-v1", speed=10.0, randomize={"cornering_stiffness_rear": (0.01, 0.011)}
    )
    with pytest.raises(ParameterError, match=f"randomize: {MAX_DRAWS} as-built cars") as err:
        env.reset(seed=0)
    assert "\n" not in str(err.value)
