"""
Evaluate the DAC at an off-design speed
=======================================

The testbed paper's DAC is designed at the car's 3.0 m/s. Here it drives the paper's
sinusoidal steer at its design speed and at 3.5 m/s, the paper's off-design check, and the
velocity-scheduled DAC, which redesigns at the measured speed, does the same.
"""

# %%
# One episode, one NRMSE
# ----------------------
# The score is the NRMSE of the true yaw rate against the reference model the env
# scores with, ``RMS(r - r_ref) / RMS(r_ref)``.
import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import irs_gym  # registers the ids; irs_gym.make_policy builds a scripted controller


def run(controller: str, speed: float) -> dict[str, np.ndarray]:
    """Drive one 10 s sine episode; return the time series."""
    env = gym.make("IRS/YawTracking-v1", speed=speed, driver="sine")
    policy = irs_gym.make_policy(controller, env)
    obs, info = env.reset(seed=0)
    state, rows = None, []
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        rows.append((info["time"], info["yaw_rate"], info["yaw_rate_ref"], info["rear_cmd"]))
    return dict(zip(("time", "r", "r_ref", "rear"), np.array(rows).T, strict=True))


def nrmse(trace: dict[str, np.ndarray]) -> float:
    """NRMSE [%] of the yaw rate against the reference."""
    error = trace["r"] - trace["r_ref"]
    return 100 * float(np.sqrt(np.mean(error**2) / np.mean(trace["r_ref"] ** 2)))


traces = {}
for controller in ("open_loop", "p", "dac", "scheduled_dac"):
    for speed in (3.0, 3.5):
        traces[controller, speed] = run(controller, speed)
        print(f"{controller:>14} at {speed} m/s: NRMSE {nrmse(traces[controller, speed]):7.3f} %")

# %%
# What the numbers say
# --------------------
# At 3.0 m/s the DAC follows its reference model closely; at 3.5 m/s the car's dynamics
# have moved away from its design model and the reference has moved too, so its error
# grows. The scheduled DAC runs a bank of designs and interpolates on the measured speed,
# so it follows the reference at both. The plot shows the tracking error at 3.5 m/s.
fig, ax = plt.subplots(figsize=(7, 3))
for controller in ("p", "dac", "scheduled_dac"):
    t = traces[controller, 3.5]
    ax.plot(t["time"], t["r"] - t["r_ref"], label=controller)
ax.set_xlabel("time [s]")
ax.set_ylabel("r - r_ref [rad/s]")
ax.set_title("tracking error at 3.5 m/s (design speed 3.0 m/s)")
ax.legend()
fig.tight_layout()

# %%
# The design behind ``dac``
# -------------------------
# ``policy.design`` holds the polynomials and the poles of the design
# (:class:`~baselines.dac_design.DACDesign`).
env = gym.make("IRS/YawTracking-v1")
dac = irs_gym.make_policy("dac", env)
design = dac.design
print("observer A0:", np.round(design.a0, 1))
print("closed-loop poles [1/s]:", np.round(design.closed_loop_poles, 2))
print(f"feedback DC gain S(0)/R(0): {design.feedback_dc_gain:.4f} V/(rad/s)")
