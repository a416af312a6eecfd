"""Every env option is either carried from a run or set by the evaluation protocol."""

from irs_gym.envs.options import OPTIONS
from train.training.env_options import POLICY_ENV_OPTIONS, PROTOCOL_ENV_OPTIONS


def test_every_env_option_is_classified_for_evaluation():
    classified = set(POLICY_ENV_OPTIONS) | set(PROTOCOL_ENV_OPTIONS)
    assert set(OPTIONS) - classified == set()


def test_no_option_is_both_carried_and_set_by_the_protocol():
    assert set(POLICY_ENV_OPTIONS) & set(PROTOCOL_ENV_OPTIONS) == set()
