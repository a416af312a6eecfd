"""Training, validation and test cars come from disjoint seed sets."""

from __future__ import annotations

import pytest

from irs_gym.validation import ParameterError
from train.bench.config import full_config, quick_config
from train.evaluation.grid import EvalSettings
from train.evaluation.protocol import TEST_CAR_SEED, TRAINING_SEED_LIMIT, VALIDATION_CAR_SEED
from train.training.config import EVAL_SEED_OFFSET, TrainConfig
from train.training.residual_gate import ValidationGrid


def test_no_training_seed_is_a_validation_or_test_car_seed() -> None:
    # A run seeds env i with seed + i and its evaluation env with
    # seed + EVAL_SEED_OFFSET; the largest of those, for the largest allowed
    # seed and a generous 4096 envs, stays below the validation cars.
    highest_training = TRAINING_SEED_LIMIT - 1 + EVAL_SEED_OFFSET + 4096
    grid = ValidationGrid()
    highest_validation = VALIDATION_CAR_SEED + grid.cars - 1
    assert highest_training < VALIDATION_CAR_SEED <= highest_validation < TEST_CAR_SEED
    # The benchmark's trainings and its test grid.
    for config in (quick_config(), full_config()):
        seeds = {job.seed for job in config.jobs}
        assert max(seeds) < TRAINING_SEED_LIMIT
        settings = config.eval_settings()
        assert settings.seed == TEST_CAR_SEED
        test_cars = set(range(settings.seed, settings.seed + settings.seeds))
        assert not test_cars & set(range(highest_training + 1))
    assert EvalSettings().seed == TEST_CAR_SEED


def test_the_residual_gate_validates_on_drawn_cars_only() -> None:
    # The nominal car is one fixed car: its validation episodes would be the
    # test's nominal episodes, so the gain would be chosen on the test.
    assert ValidationGrid().conditions == ("as_built",)
    with pytest.raises(ParameterError, match=r"ValidationGrid.conditions: \['nominal'\]"):
        ValidationGrid(conditions=("nominal", "as_built"))
    with pytest.raises(ParameterError, match=r"\['as_built_ood'\] are held-out test conditions"):
        ValidationGrid(conditions=("as_built_ood",))
    with pytest.raises(ParameterError, match=r"at least one condition"):
        ValidationGrid(conditions=())


@pytest.mark.parametrize("seed", [TRAINING_SEED_LIMIT, TEST_CAR_SEED, -1])
def test_a_training_seed_in_the_car_seeds_is_refused(seed: int) -> None:
    with pytest.raises(ParameterError, match=r"seed must be an int in \[0, 1000000\)"):
        TrainConfig(seed=seed)


def test_the_quick_benchmark_tests_at_least_20_cars_per_as_built_condition() -> None:
    settings = quick_config().eval_settings()
    assert set(settings.conditions) == {"nominal", "as_built", "as_built_ood"}
    assert settings.cars_of("as_built") >= 20
    assert settings.cars_of("as_built_ood") >= 20
    assert settings.cars_of("nominal") == 1
    groups = {job.group for job in quick_config().jobs}
    for group in groups:
        assert sum(job.group == group for job in quick_config().jobs) >= 3
