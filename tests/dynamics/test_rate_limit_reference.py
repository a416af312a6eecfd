"""The rate-limited, saturated, delayed chain against an independent fine-step simulation.

The other plant tests check that the limits hold, that the response mirrors
and that the lifted period equals ten single plant steps: each side of those
comparisons is the project's own code. Here the reference is written from the
physics alone: the bicycle model from its slip angles, each servo as a
second-order system whose angle rate is held at the rate limit (a projected
ODE: at the limit, the rate stops growing outward), the command saturated
and delayed 15 ms on a 1 ms clock, integrated with RK4 at 10 us. The plant
clamps the rate at the end of each 1 ms step; the two agree to the accuracy
that clamp allows (a few parts in 10 000), and each trajectory spends a good part of its time
rate-limited, so a change to the limiter shows here.
"""

from __future__ import annotations

import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import Plant

FINE_STEP = 1e-5  # [s]
PLANT_STEP = 1e-3  # [s]
CONTROL_PERIOD = 0.01  # [s]


def chain_derivative(vehicle: irs_gym.Vehicle, speed: float):
    """Return f(x, u) of the states [v, r, front angle, front rate, rear angle, rear rate].

    ``u`` is the delayed, saturated command pair [V]; the angle rates are
    projected onto the rate limit.
    """
    c = vehicle.chassis
    servos = (vehicle.front_steer, vehicle.rear_steer)

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        v, r, front, front_rate, rear, rear_rate = x
        slip_front = front - (v + c.cg_to_front * r) / speed
        slip_rear = rear - (v - c.cg_to_rear * r) / speed
        force_front = c.cornering_stiffness_front * slip_front
        force_rear = c.cornering_stiffness_rear * slip_rear
        d = np.empty(6)
        d[0] = (force_front + force_rear) / c.mass - speed * r
        d[1] = (c.cg_to_front * force_front - c.cg_to_rear * force_rear) / c.yaw_inertia
        for i, (servo, angle, rate) in enumerate(((servos[0], front, front_rate),
                                                  (servos[1], rear, rear_rate))):  # fmt: skip
            wn, zeta = servo.natural_frequency, servo.damping
            accel = wn**2 * (servo.gain * u[i] - angle) - 2 * zeta * wn * rate
            at_limit = abs(rate) >= servo.rate_limit and accel * rate > 0
            d[2 + 2 * i] = rate
            d[3 + 2 * i] = 0.0 if at_limit else accel
        return d

    return f


def fine_reference(vehicle: irs_gym.Vehicle, speed: float, commands: np.ndarray) -> np.ndarray:
    """States [v, r, front, front rate, rear, rear rate] at the end of each control period."""
    f = chain_derivative(vehicle, speed)
    limits = np.array([vehicle.front_steer.rate_limit, vehicle.rear_steer.rate_limit])
    per_plant = round(PLANT_STEP / FINE_STEP)
    delay = round(vehicle.delay / PLANT_STEP)
    held = np.repeat(np.clip(commands, -1.0, 1.0), round(CONTROL_PERIOD / PLANT_STEP), axis=0)
    delayed = np.vstack([np.zeros((delay, 2)), held])[: len(held)]
    x, h = np.zeros(6), FINE_STEP
    out = []
    for n, u in enumerate(delayed):
        for _ in range(per_plant):
            k1 = f(x, u)
            k2 = f(x + h / 2 * k1, u)
            k3 = f(x + h / 2 * k2, u)
            k4 = f(x + h * k3, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            x[[3, 5]] = np.clip(x[[3, 5]], -limits, limits)
        if (n + 1) % round(CONTROL_PERIOD / PLANT_STEP) == 0:
            out.append(x.copy())
    return np.array(out)


def bang_bang(periods: int) -> np.ndarray:
    """Full-scale reversals on both axles, past the front's saturation: the rate limit rules."""
    t = np.arange(periods) * CONTROL_PERIOD
    front = np.where(t < 0.15, 1.5, np.where(t < 0.3, -1.0, 0.6))
    rear = np.where(t < 0.1, -1.0, np.where(t < 0.25, 1.0, -0.4))
    return np.column_stack([front, rear])


@pytest.mark.parametrize("speed", [2.0, 3.0, 4.0])
def test_rate_limited_chain_matches_a_fine_step_projected_simulation(speed):
    vehicle = irs_gym.get_vehicle("irs2")
    commands = bang_bang(45)
    plant = Plant(vehicle, speeds=speed)
    states, limited = [], []
    for c in commands:
        flags = plant.step(c[None, :])
        steer = np.column_stack([plant.steer_angles[0], plant.steer_rates[0]]).ravel()
        states.append(np.concatenate([[plant.lateral_velocity[0], plant.yaw_rate[0]], steer]))
        limited.append(flags.rate_limited[0].copy())
    states, limited = np.array(states), np.array(limited)
    reference = fine_reference(vehicle, speed, commands)

    assert limited.mean(axis=0).min() > 0.1  # each axle spends a tenth of the run rate-limited
    scale = np.abs(reference).max(axis=0)
    error = np.abs(states - reference).max(axis=0)
    # Every state within 0.2 % of its range (the end-of-step clamp gives about 0.03 %;
    # a front rate limit of 6.3 instead of 6 rad/s gives 3 to 10 %).
    np.testing.assert_array_less(error, 2e-3 * scale)
