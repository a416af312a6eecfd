import numpy as np
import pytest

import baselines
import irs_gym
from baselines.adaptive_dac import MODES
from baselines.adaptive_parts import effective_parameters
from baselines.adaptive_study import parameter_error_history, plot_parameter_error
from baselines.dac import DACPolicy
from baselines.errors import InfeasibleDesignError
from baselines.estimation import bicycle_parameters

from .helpers import as_built_nrmse, make_env, nrmse, rollout

IRS2 = irs_gym.get_vehicle("irs2")
# A synthetic car whose parameters are known and which the reduced model represents
# exactly: chassis and servo gains changed, servo dynamics as the nominal car's.
SYNTHETIC = IRS2.replace(
    chassis=IRS2.chassis.scaled(
        mass=1.1, yaw_inertia=0.9, cornering_stiffness_front=0.88, cornering_stiffness_rear=1.12
    ),
    front_steer=IRS2.front_steer.scaled(gain=1.1),
    rear_steer=IRS2.rear_steer.scaled(gain=0.9),
)


def test_effective_parameters_scale_the_numerators_by_the_servo_gain_ratio():
    theta = effective_parameters(SYNTHETIC, IRS2, 3.0)
    bicycle = bicycle_parameters(SYNTHETIC, 3.0)
    np.testing.assert_allclose(theta[:2], bicycle[:2])
    np.testing.assert_allclose(theta[2:4], 1.1 * bicycle[2:4])
    np.testing.assert_allclose(theta[4:], 0.9 * bicycle[4:])


def test_estimate_converges_on_a_synthetic_car_with_known_parameters():
    history = parameter_error_history(
        1,
        env_options={"plant_vehicle": SYNTHETIC, "driver": "sine"},
        episode_length=21.0,
    )
    truth = effective_parameters(SYNTHETIC, IRS2, 3.0)
    np.testing.assert_allclose(history.truth[0], truth)
    start = np.max(np.abs(bicycle_parameters(IRS2, 3.0) / truth - 1.0))
    assert start > 0.1  # the nominal model is far from this car
    error = history.error_norm[:, 0]
    at = {t: error[round(t / 0.01) - 1] for t in (2.0, 10.0, 20.0)}
    assert at[2.0] > at[10.0] > at[20.0]
    final = np.abs(history.relative_error[round(20.0 / 0.01) - 1, 0])
    assert final.max() < 0.005
    assert history.modes[0] == MODES["adapted"]
    # Frozen after the window.
    np.testing.assert_array_equal(history.estimates[-1], history.estimates[round(20.0 / 0.01)])


def test_adaptive_dac_halves_the_fixed_dacs_median_error_on_as_built_cars():
    # The check: 20 cars, +-15 %, sensor arm, 0.01 rad/s noise, 0.5 Hz sine at
    # 3.0 m/s, 30 s episodes scored over the last 10 s (after the 20 s window).
    fixed = as_built_nrmse("dac")
    adaptive = as_built_nrmse("adaptive_dac")
    assert np.median(adaptive) <= 0.5 * np.median(fixed)
    assert np.max(adaptive) < np.max(fixed)


def test_redesigned_dac_for_the_true_car_tracks_like_the_nominal_dac_on_the_nominal_car():
    env = make_env(plant_vehicle=SYNTHETIC, speed=3.0, driver="sine")
    policy = baselines.make_policy("adaptive_dac", env)
    design = policy.design_from_estimate(effective_parameters(SYNTHETIC, IRS2, 3.0), 3.0)
    run = rollout(DACPolicy(policy.context, design), env)
    fixed = rollout(baselines.make_policy("dac", env), env)
    tail = slice(300, None)
    assert nrmse(run["yaw_rate"][tail], run["yaw_rate_ref"][tail]) < 0.005
    assert nrmse(fixed["yaw_rate"][tail], fixed["yaw_rate_ref"][tail]) > 0.05


def test_without_dither_the_estimate_is_rejected_and_the_design_kept():
    env = make_env(speed=3.0, driver="sine", yaw_rate_noise=0.01)
    policy = baselines.make_policy("adaptive_dac", env, dither=0.0, identification_window=5.0)
    run = rollout(policy, env, seed=1)
    final = run["state"][-1]
    assert final["mode"][0] == MODES["kept"]
    assert final["redesigns"][0] == 0
    assert final["uncertainty"][0] > policy.settings["pe_tolerance"]
    # The kept design is the fixed DAC: same actions after the window.
    dac = rollout(baselines.make_policy("dac", env), env, seed=1)
    np.testing.assert_allclose(run["action"], dac["action"], atol=1e-6)


def test_weak_input_does_not_destabilize():
    env = make_env(speed=3.5, driver="sine", driver_options={"amplitude": 0.05})
    policy = baselines.make_policy("adaptive_dac", env, identification_window=5.0)
    run = rollout(policy, env, seed=1)
    final = run["state"][-1]
    assert np.all(np.isfinite(run["action"]))
    assert final["mode"][0] != MODES["locked"]
    assert np.all(final["theta"][0] >= policy.bounds[0])
    assert np.all(final["theta"][0] <= policy.bounds[1])
    assert np.max(np.abs(run["yaw_rate"])) < 1.5 * np.max(np.abs(run["yaw_rate_ref"]))


def _due_state(policy, env):
    # A state one step before the end of the window, with a well-excited information matrix.
    run = rollout(policy, env, steps=5, seed=1)
    state = {k: v.copy() for k, v in run["state"][-1].items()}
    state["elapsed"][:] = policy.window_steps - 1
    state["information"][:] = np.eye(6)
    state["cross"][:] = state["theta"] / policy.scale
    state["output_power"][:] = np.sum(np.square(state["theta"] / policy.scale), axis=1)
    return state, env.unwrapped.observation_layout


def test_estimate_on_the_projection_box_keeps_the_initial_design():
    env = make_env(speed=3.5, driver="sine")
    policy = baselines.make_policy("adaptive_dac", env)
    state, layout = _due_state(policy, env)
    state["theta"][0, 1] = 1e6  # d0 far above the box: projected onto it
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["speed"]] = 3.5
    _, new = policy.predict(obs, state)
    assert new["theta"][0, 1] == pytest.approx(policy.bounds[1, 1])
    assert new["mode"][0] == MODES["kept"]
    np.testing.assert_array_equal(new["controller"][0], state["controller"][0])


def test_infeasible_redesign_keeps_the_initial_design(monkeypatch):
    env = make_env(speed=3.5, driver="sine")
    policy = baselines.make_policy("adaptive_dac", env)
    state, layout = _due_state(policy, env)

    def refuse(theta, speed):
        raise InfeasibleDesignError("test")

    monkeypatch.setattr(policy, "design_from_estimate", refuse)
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["speed"]] = 3.5
    _, new = policy.predict(obs, state)
    assert new["mode"][0] == MODES["kept"]


def test_accepted_estimate_installs_a_redesign_without_a_jump():
    env = make_env(speed=3.5, driver="sine")
    policy = baselines.make_policy("adaptive_dac", env, dither=0.0)  # compare commands alone
    state, layout = _due_state(policy, env)
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["speed"]] = 3.5
    obs[layout.slices["front_cmd"]] = 0.2
    before, _ = baselines.make_policy("dac", env).predict(obs, {"controller": state["x"]})
    action, new = policy.predict(obs, state)
    assert new["mode"][0] == MODES["adapted"]
    assert new["redesigns"][0] == 1
    assert not np.array_equal(new["controller"][0], state["controller"][0])
    assert action[0] == pytest.approx(before[0], abs=1e-6)  # bumpless


def test_failure_detection_locks_the_rear_at_zero():
    env = make_env(speed=3.0, driver="sine")
    policy = baselines.make_policy("adaptive_dac", env)
    layout = env.unwrapped.observation_layout
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["tracking_error"]] = 5.0
    obs[layout.slices["front_cmd"]] = 0.3
    obs[layout.slices["speed"]] = 3.0
    state = None
    for _ in range(100):
        action, state = policy.predict(obs, state)
    assert state["mode"][0] == MODES["locked"]
    assert action[0] == 0.0
    obs[layout.slices["tracking_error"]] = 0.0
    _, reset = policy.predict(obs, state, episode_start=np.array([True]))
    assert reset["mode"][0] == MODES["identifying"]


def test_design_from_the_nominal_estimate_is_the_nominal_design():
    env = make_env(speed=3.0)
    policy = baselines.make_policy("adaptive_dac", env)
    design = policy.design_from_estimate(policy.nominal_theta, 3.0)
    w = [0.0, 2.0, 20.0]
    np.testing.assert_allclose(
        design.rst_controller.frequency_response(w),
        policy.initial_design.rst_controller.frequency_response(w),
        rtol=1e-7,
    )


def test_parameter_error_history_and_its_figure(tmp_path):
    history = parameter_error_history(
        2, episode_length=3.0, policy_options={"identification_window": 2.0}
    )
    assert history.estimates.shape == (300, 2, 6)
    assert history.error_norm.shape == (300, 2)
    assert np.all(np.isfinite(history.nrmse_after_window))
    path = plot_parameter_error(history, tmp_path / "error.png")
    assert path.stat().st_size > 10_000


def test_adaptive_options_are_validated():
    env = make_env()
    with pytest.raises(ValueError, match="forgetting"):
        baselines.make_policy("adaptive_dac", env, forgetting=1.5)
    with pytest.raises(ValueError, match="bound_factor"):
        baselines.make_policy("adaptive_dac", env, bound_factor=0.5)
    with pytest.raises(ValueError, match="trace_max"):
        baselines.make_policy("adaptive_dac", env, trace_max=1.0)
    with pytest.raises(ValueError, match="identification_window"):
        baselines.make_policy("adaptive_dac", env, identification_window=0.0)


def test_adaptive_dac_runs_with_one_rear_command_inside_the_delay():
    # At a 20 ms period the 15 ms delay holds one past rear command: a history of length 1.
    env = make_env(control_period=0.02, speed=3.0, driver="sine")
    policy = baselines.make_policy("adaptive_dac", env, identification_window=1.0)
    run = rollout(policy, env, steps=100)
    assert np.all(np.isfinite(run["action"]))
    assert run["state"][-1]["mode"][0] in (MODES["adapted"], MODES["kept"])
