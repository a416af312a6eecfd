import numpy as np
import pytest

import baselines
from baselines.adaptive_dac import MODES
from baselines.errors import InfeasibleDesignError
from baselines.estimation import bicycle_parameters

from .helpers import make_env, nrmse, rollout

RICH = {
    "driver": "multisine",
    "driver_options": {"n_sines": 6, "amplitude": (0.5, 0.5), "frequency": (0.2, 3.0)},
}
WEAK = {"driver": "sine", "driver_options": {"amplitude": 0.05, "frequency": 0.5}}


def _relative_error(theta, speed, env):
    truth = bicycle_parameters(env.unwrapped.config.vehicle, speed)
    return np.max(np.abs(theta / truth - 1.0))


@pytest.mark.parametrize(("speed", "initial_speed"), [(3.5, None), (3.0, 2.0)])
def test_estimates_converge_from_a_wrong_speeds_model_on_a_rich_input(speed, initial_speed):
    env = make_env(speed=speed, **RICH)
    options = {} if initial_speed is None else {"initial_speed": initial_speed}
    policy = baselines.make_policy("adaptive_dac", env, **options)
    start = _relative_error(policy.initial_theta, speed, env)
    run = rollout(policy, env, seed=1)
    final = run["state"][-1]
    assert start > 0.15
    assert _relative_error(final["theta"][0], speed, env) < 0.05
    assert final["mode"][0] == MODES["adapted"]
    # The redesigned DAC tracks better than the DAC of the wrong speed.
    fixed = baselines.make_policy("dac", env, design_speed=initial_speed or 3.0)
    ref = rollout(fixed, env, seed=1)
    half = slice(500, None)
    adaptive_error = nrmse(run["yaw_rate"][half], run["yaw_rate_ref"][half])
    fixed_error = nrmse(ref["yaw_rate"][half], ref["yaw_rate_ref"][half])
    assert adaptive_error < 0.6 * fixed_error
    # Bumpless redesigns: no jump of the command larger than the maneuver's own steps.
    jumps = np.abs(np.diff(run["action"]))
    assert jumps.max() < 5 * np.abs(np.diff(ref["action"])).max()


def test_weak_input_does_not_destabilize():
    env = make_env(speed=3.5, **WEAK)
    policy = baselines.make_policy("adaptive_dac", env)
    run = rollout(policy, env, seed=1)
    final = run["state"][-1]
    assert np.all(np.isfinite(run["action"]))
    assert final["mode"][0] != MODES["locked"]
    assert np.all(final["theta"][0] >= policy.bounds[0])
    assert np.all(final["theta"][0] <= policy.bounds[1])
    assert np.max(np.abs(run["yaw_rate"])) < 1.5 * np.max(np.abs(run["yaw_rate_ref"]))
    assert nrmse(run["yaw_rate"], run["yaw_rate_ref"]) < 0.1


def test_without_dither_the_pe_monitor_keeps_the_design():
    # Closed-loop model following leaves the regression without excitation in one
    # direction: the monitor sees it and no redesign happens.
    env = make_env(speed=3.5, **RICH)
    policy = baselines.make_policy("adaptive_dac", env, dither=0.0)
    final = rollout(policy, env, steps=400, seed=1)["state"][-1]
    assert final["redesigns"][0] == 0
    assert final["mode"][0] == MODES["initial"]
    assert final["pe_ratio"][0] < policy.settings["pe_threshold"] or (
        final["uncertainty"][0] > policy.settings["pe_tolerance"]
    )


def _due_state(policy, env, steps=5):
    run = rollout(policy, env, steps=steps, seed=1)
    state = {k: v.copy() for k, v in run["state"][-1].items()}
    state["clock"][:] = policy._redesign_steps - 1
    state["elapsed"][:] = 10_000
    state["information"][:] = np.eye(6)
    state["residual_power"][:] = 0.0
    state["mode"][:] = MODES["adapted"]
    return state, env.unwrapped.observation_layout


def test_estimate_on_the_projection_box_falls_back_to_the_nominal_design():
    env = make_env(speed=3.5, **RICH)
    policy = baselines.make_policy("adaptive_dac", env)
    state, layout = _due_state(policy, env)
    state["theta"][0, 1] = 1e6  # d0 far above the box: projected onto it
    obs = np.zeros(layout.size, np.float32)
    _, new = policy.predict(obs, state)
    assert new["theta"][0, 1] == pytest.approx(policy.bounds[1, 1])
    assert new["mode"][0] == MODES["nominal"]
    np.testing.assert_array_equal(new["controller"][0], policy._nominal_flat)


def test_infeasible_redesign_falls_back_to_the_nominal_design(monkeypatch):
    env = make_env(speed=3.5, **RICH)
    policy = baselines.make_policy("adaptive_dac", env)
    state, layout = _due_state(policy, env)

    def refuse(theta):
        raise InfeasibleDesignError("test")

    monkeypatch.setattr(policy, "design_from_estimate", refuse)
    _, new = policy.predict(np.zeros(layout.size, np.float32), state)
    assert new["mode"][0] == MODES["nominal"]


def test_failure_detection_locks_the_rear_at_zero():
    env = make_env(speed=3.0, **RICH)
    policy = baselines.make_policy("adaptive_dac", env)
    layout = env.unwrapped.observation_layout
    obs = np.zeros(layout.size, np.float32)
    obs[layout.slices["tracking_error"]] = 5.0
    obs[layout.slices["front_cmd"]] = 0.3
    state = None
    for _ in range(100):
        action, state = policy.predict(obs, state)
    assert state["mode"][0] == MODES["locked"]
    assert action[0] == 0.0
    obs[layout.slices["tracking_error"]] = 0.0
    _, reset = policy.predict(obs, state, episode_start=np.array([True]))
    assert reset["mode"][0] == MODES["initial"]


def test_design_from_the_nominal_estimate_is_the_nominal_design():
    env = make_env(speed=3.0)
    policy = baselines.make_policy("adaptive_dac", env)
    design = policy.design_from_estimate(policy.nominal_theta)
    w = [0.0, 2.0, 20.0]
    for name in ("feedforward_filter", "feedback_filter"):
        np.testing.assert_allclose(
            getattr(design, name).frequency_response(w),
            getattr(policy.nominal_design, name).frequency_response(w),
            rtol=1e-7,
        )


def test_adaptive_options_are_validated():
    env = make_env()
    with pytest.raises(ValueError, match="forgetting"):
        baselines.make_policy("adaptive_dac", env, forgetting=1.5)
    with pytest.raises(ValueError, match="bound_factor"):
        baselines.make_policy("adaptive_dac", env, bound_factor=0.5)
    with pytest.raises(ValueError, match="trace_max"):
        baselines.make_policy("adaptive_dac", env, trace_max=1.0)
