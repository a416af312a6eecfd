import numpy as np
import pytest

import baselines
from baselines.dac import DACPolicy
from irs_gym.validation import ParameterError

from .helpers import episode_nrmse, make_env, nrmse

SINE = {"driver": "sine", "driver_options": {"amplitude": 0.3, "frequency": 0.5}}
STEP = {"driver": "step", "driver_options": {"amplitude": 0.3, "start": 0.5}}


@pytest.mark.parametrize("maneuver", [SINE, STEP], ids=["sine", "step"])
@pytest.mark.parametrize("name", ["dac", "dac_inverse"])
def test_dac_follows_the_reference_in_the_linear_plant(maneuver, name):
    assert episode_nrmse(name, chain="linear", speed=3.0, **maneuver) < 0.01


def test_dac_is_the_papers_form_a_few_tenths_of_a_percent_from_the_reference():
    # The check: nominal car, 0.5 Hz sine at 3.0 m/s, 10 ms.
    assert 0.001 < episode_nrmse("dac", speed=3.0, **SINE) < 0.006


def test_dac_inverse_is_the_idealized_exact_inverse():
    assert episode_nrmse("dac_inverse", speed=3.0, **SINE) < 1e-4


def test_dac_beats_p_and_p_tuned_threefold_and_the_no_actuator_design_on_the_full_chain():
    dac = episode_nrmse("dac", speed=3.0, **SINE)
    assert dac <= episode_nrmse("p", speed=3.0, **SINE) / 3.0
    assert dac <= episode_nrmse("p_tuned", speed=3.0, **SINE) / 3.0
    assert dac < episode_nrmse("dac_no_actuator", speed=3.0, **SINE)


def test_dac_and_dac_inverse_run_one_design_in_two_realizations():
    env = make_env(speed=3.0)
    dac = baselines.make_policy("dac", env)
    inverse = baselines.make_policy("dac_inverse", env)
    assert (dac.realization, inverse.realization) == ("rst", "model_error")
    np.testing.assert_allclose(dac.design.r, inverse.design.r)
    np.testing.assert_allclose(dac.design.a0, np.poly([-20.4] * 3))


def test_dac_designed_at_3_degrades_at_3_5():
    at_design = episode_nrmse("dac", speed=3.0, **SINE)
    off_design = episode_nrmse("dac", speed=3.5, **SINE)
    assert off_design > at_design
    assert off_design > 0.01  # a serious degradation, not rounding


def test_dac_redesigned_at_the_true_speed_recovers():
    assert episode_nrmse("dac", {"design_speed": 3.5}, speed=3.5, **SINE) < 0.01


def test_dac_policy_exposes_its_design():
    env = make_env(speed=3.0)
    policy = baselines.make_policy("dac", env)
    assert isinstance(policy, DACPolicy)
    d = policy.design
    for name in ("r", "s", "t", "a0", "am", "b_plus", "b_minus", "closed_loop_poles"):
        assert np.all(np.isfinite(getattr(d, name)))
    assert d.control_period == env.unwrapped.config.control_period
    assert policy.design.model.delay == env.unwrapped.config.vehicle.delay


def test_dac_without_delay_or_servos_in_the_chain_designs_for_that_chain():
    # The ideal chain (no servo dynamics, no delay) scores against the ideal reference.
    error = episode_nrmse("dac", chain="ideal", speed=3.0, **SINE)
    assert error < 0.01


def test_dac_state_is_reset_by_episode_start():
    env = make_env(speed=3.0, **SINE)
    policy = baselines.make_policy("dac", env)
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(20):
        action, state = policy.predict(obs, state)
        obs, *_ = env.step(action)
    fresh, _ = policy.predict(obs, None)
    reset, _ = policy.predict(obs, state, episode_start=np.array([True]))
    kept, _ = policy.predict(obs, state, episode_start=np.array([False]))
    np.testing.assert_array_equal(reset, fresh)
    assert not np.array_equal(kept, fresh)


def test_dac_options_are_validated():
    env = make_env()
    with pytest.raises(ParameterError, match="unknown 'dac' policy option"):
        baselines.make_policy("dac", env, realization="model_error")
    with pytest.raises(ParameterError, match="design_speed"):
        baselines.make_policy("dac", env, design_speed=-1.0)
    with pytest.raises(ParameterError, match="unknown 'dac' policy option"):
        baselines.make_policy("dac", env, gain=1.0)
    with pytest.raises(baselines.CausalityError):
        baselines.make_policy("dac", env, observer_poles=[-10.0])


def test_nrmse_helper_is_relative_rms():
    ref = np.sin(np.linspace(0, 6, 50))
    assert nrmse(1.1 * ref, ref) == pytest.approx(0.1)
