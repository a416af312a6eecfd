import control
import numpy as np
import pytest
import scipy.optimize

import baselines
import irs_gym
from baselines.classic import zero_sideslip_filter, zero_sideslip_yaw_gain
from irs_gym.dynamics import BicycleModel, bicycle_matrices
from irs_gym.validation import ParameterError

from .helpers import episode_nrmse, make_env, rear_path_state_space, sampled_loop_eigenvalues

IRS2 = irs_gym.get_vehicle("irs2")
KF, KR = IRS2.front_steer.gain, IRS2.rear_steer.gain


def _obs(env, **entries):
    layout = env.unwrapped.observation_layout
    obs = np.zeros(layout.size, np.float32)
    for name, value in entries.items():
        obs[layout.slices[name]] = value
    return obs


@pytest.mark.parametrize("speed", [1.5, 3.0, 5.0])
def test_zero_sideslip_filter_keeps_the_lateral_velocity_at_zero(speed):
    k, h_inf, tau = zero_sideslip_filter(IRS2, speed)
    assert k == pytest.approx(BicycleModel(IRS2, speed).steady_state_sideslip_rear_ratio())
    A, B = bicycle_matrices(IRS2, speed)
    sys = control.ss(A[:2, :2], B[:2], [[1.0, 0.0]], [[0.0, 0.0]])  # v from [delta_f, delta_r]
    h = control.tf([h_inf * tau, k], [tau, 1.0])
    for w in (0.0, 0.5, 5.0, 50.0):
        g = sys(1j * w)
        v = g[0, 0] + g[0, 1] * complex(h(1j * w))
        assert abs(v) < 1e-9 * max(1.0, abs(g[0, 0]))


@pytest.mark.parametrize("speed", [1.5, 3.0, 5.0])
def test_zero_sideslip_yaw_gain_zeroes_steady_sideslip(speed):
    kr = zero_sideslip_yaw_gain(IRS2, speed)
    A, B = bicycle_matrices(IRS2, speed)
    # delta_r = kr r closes the loop on the yaw rate; steady state for a unit front angle.
    closed = A[:2, :2] + np.outer(B[:2, 1], [0.0, kr])
    v, r = np.linalg.solve(closed, -B[:2, 0])
    assert abs(v) < 1e-12
    assert r > 0


def test_open_loop_is_zero():
    env = make_env()
    policy = baselines.make_policy("open_loop", env)
    action, state = policy.predict(_obs(env, front_cmd=0.5, yaw_rate=1.0, speed=3.0))
    assert action.shape == (1,)
    assert action.dtype == np.float32
    assert action[0] == 0.0
    assert state is None


def test_feedforward_is_the_zero_sideslip_ratio_in_volts():
    env = make_env()
    policy = baselines.make_policy("feedforward", env)
    for speed in (2.0, 3.0, 4.5):
        action, _ = policy.predict(_obs(env, front_cmd=0.4, speed=speed))
        k = BicycleModel(IRS2, speed).steady_state_sideslip_rear_ratio()
        assert action[0] == pytest.approx(k * KF / KR * 0.4, rel=1e-6)


def test_feedforward_filtered_starts_at_h_inf_and_settles_at_k():
    env = make_env()
    policy = baselines.make_policy("feedforward_filtered", env)
    k, h_inf, tau = zero_sideslip_filter(IRS2, 3.0)
    obs = _obs(env, front_cmd=0.4, speed=3.0)
    first, state = policy.predict(obs)
    assert first[0] == pytest.approx(h_inf * KF / KR * 0.4, rel=1e-6)
    for _ in range(int(20 * tau / 0.01)):
        last, state = policy.predict(obs, state)
    assert last[0] == pytest.approx(k * KF / KR * 0.4, rel=1e-4)


def test_feedforward_filtered_overrides():
    env = make_env()
    policy = baselines.make_policy(
        "feedforward_filtered", env, time_constant=0.2, high_frequency_ratio=0.0
    )
    obs = _obs(env, front_cmd=0.4, speed=3.0)
    first, state = policy.predict(obs)
    assert first[0] == 0.0
    second, _ = policy.predict(obs, state)
    k = BicycleModel(IRS2, 3.0).steady_state_sideslip_rear_ratio()
    assert second[0] == pytest.approx(k * KF / KR * 0.4 * (1 - np.exp(-0.01 / 0.2)), rel=1e-5)


def test_yaw_feedback_default_and_override():
    env = make_env()
    policy = baselines.make_policy("yaw_feedback", env)
    gain = zero_sideslip_yaw_gain(IRS2, 3.0) / KR
    assert policy.gain_at(3.0) == pytest.approx(gain)
    action, _ = policy.predict(_obs(env, yaw_rate=0.5, speed=3.0))
    assert action[0] == pytest.approx(gain * 0.5, rel=1e-6)
    fixed = baselines.make_policy("yaw_feedback", env, gain=0.2)
    action, _ = fixed.predict(_obs(env, yaw_rate=0.5, speed=4.0))
    assert action[0] == pytest.approx(0.1, rel=1e-6)


def test_p_gain_is_the_dac_feedback_dc_gain_with_negative_feedback_sign():
    env = make_env()
    policy = baselines.make_policy("p", env)
    dac = baselines.make_policy("dac", env)
    assert policy.gain == pytest.approx(abs(dac.design.feedback_dc_gain))
    assert policy.gain == pytest.approx(0.0920, abs=5e-4)
    assert policy.signed_gain < 0  # the rear path's yaw gain is negative
    action, _ = policy.predict(_obs(env, yaw_rate_ref=0.5, yaw_rate=0.3))
    assert action[0] == pytest.approx(policy.signed_gain * 0.2, rel=1e-6)
    manual = baselines.make_policy("p", env, gain=0.05)
    assert manual.signed_gain == -0.05
    assert manual.rule_design is None


def _rear_dc_gain(car, speed):
    # Independent: the steady state of the hand-written rear path.
    sys = rear_path_state_space(car, speed)
    return float(np.real(control.dcgain(sys)))


OBSERVERS = [
    {"observer_bandwidth": w0}
    for w0 in (18.0, 19.0, 20.0, 20.4, 21.0, 21.5, 21.7, 22.0, 25.0, 30.0, 50.0, 80.0, 150.0)
] + [
    {"observer_poles": [-15.0, -25.0, -40.0]},
    {"observer_poles": [-20.0, -30.0 + 10.0j, -30.0 - 10.0j]},
    {"observer_poles": [-60.0, -70.0, -80.0, -90.0]},
]


@pytest.mark.parametrize("observer", OBSERVERS, ids=lambda o: str(next(iter(o.values()))))
def test_p_gain_is_negative_feedback_for_every_observer(observer):
    # The DAC's own DC feedback S(0)/R(0) changes sign with the observer (positive above
    # about 21.6 rad/s); the P gain keeps the sign of the rear path: loop gain K G_r(0) > 0.
    env = make_env(speed=3.0)
    policy = baselines.make_policy("p", env, **observer)
    loop_dc_gain = policy.signed_gain * _rear_dc_gain(IRS2, 3.0)
    assert loop_dc_gain > 0
    assert policy.gain == pytest.approx(abs(policy.rule_design.feedback_dc_gain))
    # And the nominal loop u = -K r is stable (sampled as the env runs it).
    controller = control.ss([], [], [], [[0.0, -policy.signed_gain]], 0.01)
    assert np.max(np.abs(sampled_loop_eigenvalues(IRS2, 3.0, controller))) < 1.0


def test_an_observer_without_dc_feedback_gives_no_p_gain_and_is_refused():
    from baselines.dac_design import design_dac

    w0 = scipy.optimize.brentq(
        lambda w: design_dac(IRS2, 3.0, 0.01, observer_bandwidth=w).feedback_dc_gain, 21.0, 22.0
    )
    with pytest.raises(ParameterError, match="no P gain"):
        baselines.make_policy("p", make_env(), observer_bandwidth=w0)


def test_p_tuned_gain_is_the_least_nrmse_within_a_6_db_gain_margin():
    env = make_env(speed=3.0, driver="sine")
    policy = baselines.make_policy("p_tuned", env)
    gain, score, limit = policy.tuning
    assert policy.signed_gain == -gain
    # The stability limit, independently: the sampled loop with python-control.
    for factor, stable in ((0.999, True), (1.001, False)):
        controller = control.ss([], [], [], [[0.0, factor * limit]], 0.01)
        radius = np.max(np.abs(sampled_loop_eigenvalues(IRS2, 3.0, controller)))
        assert (radius < 1.0) == stable
    assert gain <= limit / 2.0
    assert gain == pytest.approx(0.565, abs=2e-3)
    # The search's score is the episode NRMSE, and smaller gains do worse.
    nrmse_at = {
        g: episode_nrmse("p", {"gain": g}, speed=3.0, driver="sine") for g in (gain, 0.8 * gain)
    }
    assert nrmse_at[gain] == pytest.approx(score, rel=1e-9)
    assert nrmse_at[0.8 * gain] > score
    assert score == pytest.approx(0.0707, abs=1e-3)


def test_p_tuned_without_a_margin_goes_to_the_stability_limit():
    policy = baselines.make_policy("p_tuned", make_env(speed=3.0), gain_margin=1.0)
    gain, score, limit = policy.tuning
    assert gain == pytest.approx(limit, rel=1e-3)
    assert score < 0.05
    with pytest.raises(ParameterError, match="gain_margin"):
        baselines.make_policy("p_tuned", make_env(), gain_margin=0.5)


def test_p_control_with_a_large_gain_is_negative_feedback():
    sine = {"driver": "sine", "speed": 3.0}
    open_loop = episode_nrmse("open_loop", **sine)
    strong = episode_nrmse("p", {"gain": 1.0}, **sine)
    assert strong < 0.5 * open_loop


def test_classic_policies_refuse_nonpositive_speeds_in_the_observation():
    env = make_env()
    policy = baselines.make_policy("feedforward", env)
    with pytest.raises(ValueError, match="speed"):
        policy.predict(_obs(env, speed=0.0))


def test_p_rule_is_refused_on_the_ideal_chain_where_the_dac_has_no_dc_feedback():
    # Without servos and delay, S(0) = A_m(0) - D(0) = 0: the reference keeps the car's wn.
    env = make_env(chain="ideal")
    with pytest.raises(ParameterError, match="pass gain="):
        baselines.make_policy("p", env)
    assert baselines.make_policy("p", env, gain=0.1).signed_gain == -0.1
