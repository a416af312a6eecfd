"""The as-built draw: per-parameter ranges, a fixed wheelbase, a drawn delay."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.envs.randomization import AS_BUILT, AS_BUILT_OOD, Randomization
from irs_gym.validation import ParameterError

NOMINAL = irs_gym.get_vehicle("irs2")


def draws(randomization, n=400, seed=0):
    rng = np.random.default_rng(seed)
    return [randomization.sample(NOMINAL, rng) for _ in range(n)]


def test_a_drawn_car_keeps_its_wheelbase_and_moves_its_cg_along_it():
    cars = draws(Randomization.parse(0.15))
    wheelbase = NOMINAL.chassis.wheelbase
    a = np.array([c.chassis.cg_to_front for c in cars])
    np.testing.assert_allclose([c.chassis.wheelbase for c in cars], wheelbase, rtol=1e-15)
    assert a.min() >= 0.85 * 0.115
    assert a.max() <= 1.15 * 0.115
    assert a.max() - a.min() > 0.25 * 0.115  # the range is used
    with pytest.raises(ParameterError, match="fixed wheelbase"):
        Randomization.parse({"cg_to_rear": 0.1})


def test_each_parameter_stays_in_its_own_range_and_unlisted_ones_do_not_move():
    cars = draws(AS_BUILT)
    for field, (low, high) in AS_BUILT.ranges:
        if field.startswith(("front_", "rear_")):
            axle, name = field.split("_", 1)
            values = [getattr(getattr(c, f"{axle}_steer"), name) for c in cars]
            base = getattr(getattr(NOMINAL, f"{axle}_steer"), name)
        else:
            values = [getattr(c.chassis, field) for c in cars]
            base = getattr(NOMINAL.chassis, field)
        factors = np.array(values) / base
        assert factors.min() >= low * (1 - 1e-12)
        assert factors.max() <= high * (1 + 1e-12)
        assert factors.max() - factors.min() > 0.8 * (high - low), field
    assert {c.delay for c in cars} == {NOMINAL.delay}  # the delay is not part of AS_BUILT


def test_the_identification_ranges_are_the_documented_ones():
    ranges = dict(AS_BUILT.ranges)
    assert ranges["mass"] == pytest.approx((0.99, 1.01))
    assert ranges["cg_to_front"] == pytest.approx((0.97, 1.03))
    assert ranges["yaw_inertia"] == pytest.approx((0.95, 1.05))
    assert ranges["cornering_stiffness_rear"] == pytest.approx((0.85, 1.15))
    ood = dict(AS_BUILT_OOD.ranges)
    assert ood["mass"] == pytest.approx((0.75, 1.25))
    assert ood["delay"] == pytest.approx((1.0, 25 / 15))


def test_a_drawn_delay_is_whole_plant_steps_between_its_bounds():
    cars = draws(Randomization.parse({"delay": (1.0, 25 / 15)}))
    delays_ms = np.array([c.delay for c in cars]) * 1000
    np.testing.assert_allclose(delays_ms, np.round(delays_ms), atol=1e-9)
    assert delays_ms.min() == pytest.approx(15)
    assert delays_ms.max() == pytest.approx(25)


def test_envs_with_drawn_delays_run_each_car_at_its_own_delay():
    vec = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=6,
        vectorization_mode="vector_entry_point",
        randomize={"delay": (1.0, 25 / 15)},
        driver="step",
    )
    vec.reset(seed=3)
    plant = vec.unwrapped.core.plant
    assert plant.history == 3  # room for 25 ms at 10 ms periods
    expected = [round(v.delay * 1000) for v in plant.vehicles]
    assert plant.delays.tolist() == expected
    assert len(set(expected)) > 1
    for _ in range(30):
        vec.step(np.zeros((6, 1), np.float32))


def test_the_draw_stream_does_not_depend_on_which_fields_are_randomized():
    a = draws(Randomization.parse({"mass": 0.1}), n=5, seed=4)
    b = draws(Randomization.parse({"mass": 0.1, "rear_damping": 0.2}), n=5, seed=4)
    assert [c.chassis.mass for c in a] == [c.chassis.mass for c in b]


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"mass": (1.2, 1.1)}, r"low <= high"),
        ({"mass": (0.0, 1.1)}, r"randomize\['mass'\]\[0\]"),
        ({"mass": "lots"}, "fraction in"),
        ({"mas": 0.1}, "unknown randomize field 'mas'"),
    ],
)
def test_bad_ranges_are_refused_naming_the_field(value, message):
    with pytest.raises(ParameterError, match=message):
        Randomization.parse(value)


def test_the_presets_are_reachable_by_name_through_the_env_option():
    env = gym.make("IRS/YawTracking-v1", randomize="as_built_ood")
    assert env.unwrapped.config.randomize == AS_BUILT_OOD
    assert env.unwrapped.core.plant.history == 3  # 25 ms of delay fit
    assert Randomization.parse("as_built") == AS_BUILT
    with pytest.raises(ParameterError, match="as_built"):
        Randomization.parse("asbuilt")
