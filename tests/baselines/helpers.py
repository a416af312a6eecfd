"""Shared helpers of the baseline tests: rollouts, the NRMSE metric, independent loop checks."""

from __future__ import annotations

from typing import Any

import control
import gymnasium as gym
import numpy as np

import baselines
import irs_gym  # noqa: F401  (registers the envs)


def nrmse(yaw_rate: np.ndarray, reference: np.ndarray) -> float:
    """RMS(r - r_ref) / RMS(r_ref) over a maneuver."""
    r, ref = np.asarray(yaw_rate), np.asarray(reference)
    return float(np.sqrt(np.mean((r - ref) ** 2) / np.mean(ref**2)))


def make_env(**options: Any) -> gym.Env:
    """``IRS/YawTracking-v1`` with the given options."""
    return gym.make("IRS/YawTracking-v1", **options)


def rollout(
    policy: baselines.Policy, env: gym.Env, steps: int | None = None, seed: int = 0
) -> dict[str, np.ndarray]:
    """Run one episode (or ``steps`` steps): true and reference yaw rates, actions, states."""
    obs, _ = env.reset(seed=seed)
    state = None
    out: dict[str, list] = {"yaw_rate": [], "yaw_rate_ref": [], "action": [], "state": []}
    n = steps if steps is not None else env.unwrapped.config.max_episode_steps
    for k in range(n):
        action, state = policy.predict(obs, state, episode_start=np.array([k == 0]))
        obs, _, terminated, truncated, info = env.step(action)
        out["yaw_rate"].append(info["yaw_rate"])
        out["yaw_rate_ref"].append(info["yaw_rate_ref"])
        out["action"].append(float(action[0]))
        out["state"].append(state)
        if terminated or truncated:
            break
    return {k: (v if k == "state" else np.asarray(v)) for k, v in out.items()}


def episode_nrmse(name: str, policy_options: dict | None = None, **env_options: Any) -> float:
    """NRMSE of a registered policy over one episode of an env built from the options."""
    env = make_env(**env_options)
    policy = baselines.make_policy(name, env, **(policy_options or {}))
    run = rollout(policy, env)
    return nrmse(run["yaw_rate"], run["yaw_rate_ref"])


def rear_path_state_space(car: Any, speed: float) -> control.StateSpace:
    """Rear command [V] -> yaw rate [rad/s] of a car, written out by hand (delay excluded).

    States ``[v, r, delta_r, delta_r_rate]``: the linear bicycle model (a positive
    rear angle yaws the car right) driven by the rear servo
    ``delta'' = wn^2 (k u - delta) - 2 zeta wn delta'``.
    """
    c, servo = car.chassis, car.rear_steer
    m, iz, a, b = c.mass, c.yaw_inertia, c.cg_to_front, c.cg_to_rear
    cf, cr, u = c.cornering_stiffness_front, c.cornering_stiffness_rear, speed
    wn, zeta, k = servo.natural_frequency, servo.damping, servo.gain
    A = np.array(
        [
            [-(cf + cr) / (m * u), -u - (a * cf - b * cr) / (m * u), cr / m, 0.0],
            [
                -(a * cf - b * cr) / (iz * u),
                -(a * a * cf + b * b * cr) / (iz * u),
                -b * cr / iz,
                0.0,
            ],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, -wn * wn, -2.0 * zeta * wn],
        ]
    )
    B = np.array([[0.0], [0.0], [0.0], [wn * wn * k]])
    return control.ss(A, B, [[0.0, 1.0, 0.0, 0.0]], [[0.0]])


def sampled_loop_eigenvalues(
    car: Any,
    speed: float,
    controller: control.StateSpace,
    control_period: float = 0.01,
    plant_step: float = 0.001,
) -> np.ndarray:
    """Eigenvalues of a discrete controller's yaw-rate loop around a car, as the env samples it.

    The car's rear path is discretized with python-control (zero-order hold at
    the plant step), its delay is a shift register of plant steps, the command
    is held over the control period and the yaw rate sampled at its end. The
    controller's last input is the yaw rate (its other inputs are zero), its
    output the rear command.
    """
    fast = control.c2d(rear_path_state_space(car, speed), plant_step, "zoh")
    phi, gamma, out = np.asarray(fast.A), np.asarray(fast.B)[:, 0], np.asarray(fast.C)[0]
    n, d = phi.shape[0], round(car.delay / plant_step)
    # Fast state [x, q_1..q_d] with q_i the command i plant steps ago.
    F = np.zeros((n + d, n + d))
    G = np.zeros(n + d)
    F[:n, :n] = phi
    if d:
        F[:n, n + d - 1] = gamma
        F[n, :] = 0.0
        G[n] = 1.0
        for i in range(1, d):
            F[n + i, n + i - 1] = 1.0
    else:
        G[:n] = gamma
    substeps = round(control_period / plant_step)
    F_period = np.linalg.matrix_power(F, substeps)
    G_period = sum(np.linalg.matrix_power(F, j) @ G for j in range(substeps))
    C = np.concatenate([out, np.zeros(d)])
    ak, bk = np.asarray(controller.A), np.asarray(controller.B)[:, -1]
    ck, dk = np.asarray(controller.C)[0], float(np.asarray(controller.D)[0, -1])
    size = n + d + ak.shape[0]
    M = np.zeros((size, size))
    M[: n + d, : n + d] = F_period + dk * np.outer(G_period, C)
    M[: n + d, n + d :] = np.outer(G_period, ck)
    M[n + d :, : n + d] = np.outer(bk, C)
    M[n + d :, n + d :] = ak
    return np.linalg.eigvals(M)


def as_built_cars(count: int = 20, **options: Any) -> list[Any]:
    """The as-built cars that env seeds ``0 .. count - 1`` draw (``randomize=0.15`` by default)."""
    env = make_env(**{"randomize": 0.15, **options})
    cars = []
    for seed in range(count):
        env.reset(seed=seed)
        cars.append(env.unwrapped.plant_vehicle)
    return cars


def as_built_nrmse(
    name: str,
    policy_options: dict | None = None,
    *,
    count: int = 20,
    speed: float = 3.0,
    episode_length: float = 30.0,
    scored: float = 10.0,
) -> np.ndarray:
    """The issue's as-built check: NRMSE over the last ``scored`` seconds, one per car.

    20 cars (env seeds 0-19, every chassis and servo parameter off by up to 15 %),
    the sensor arm, 0.01 rad/s of noise, the 0.5 Hz sine, one native vector env.
    """
    steps = round(episode_length / 0.01)
    venv = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=count,
        vectorization_mode="vector_entry_point",
        randomize=0.15,
        sensor_arm=True,
        yaw_rate_noise=0.01,
        driver="sine",
        speed=speed,
        episode_length=episode_length,
        max_episode_steps=steps,
    )
    policy = baselines.make_policy(name, venv, **(policy_options or {}))
    obs, _ = venv.reset(seed=0)
    state, yaw, ref = None, [], []
    for k in range(steps):
        action, state = policy.predict(obs, state, episode_start=np.full(count, k == 0))
        obs, _, _, _, info = venv.step(action)
        yaw.append(info["yaw_rate"])
        ref.append(info["yaw_rate_ref"])
    venv.close()
    last = slice(steps - round(scored / 0.01), steps)
    y, r = np.array(yaw)[last], np.array(ref)[last]
    return np.sqrt(np.mean((y - r) ** 2, axis=0) / np.mean(r**2, axis=0))
