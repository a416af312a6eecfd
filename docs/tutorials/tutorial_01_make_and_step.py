"""
Make an env and step it
=======================

Make ``IRS/YawTracking-v1``, look at its spaces and its observation layout, drive one
episode with a constant rear command, and step a native vector env of several cars at once.
"""

# %%
# Make the env
# ------------
# ``import irs_gym`` registers the three ids. Options go to ``gymnasium.make`` and are
# validated: here the driver steers the paper's sinusoid (0.3 V at 0.5 Hz) and the car
# runs at its design speed, 3.0 m/s.
import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import irs_gym

env = gym.make("IRS/YawTracking-v1", driver="sine", speed=3.0)
print(env.action_space)
print(env.observation_space.shape)

# %%
# The observation is laid out by an :class:`~irs_gym.observation.ObservationLayout`:
# every entry by name, with its indices. Scripted controllers read the env only through it.
# An entry that the env's options leave out (no history, say) has no indices.
layout = env.unwrapped.observation_layout
for name, indices in layout.slices.items():
    where = "(off)" if indices.stop <= indices.start else f"{indices.start}..{indices.stop - 1}"
    print(f"{name:>18}: {where}")

# %%
# One episode
# -----------
# The action is the rear command over its 1 V limit. With the rear wheels held straight
# (``open_loop``) the yaw rate is the car's own response to the driver, not the
# reference model's: the reward measures the gap.
obs, info = env.reset(seed=0)
times, yaw, ref, rewards = [], [], [], []
terminated = truncated = False
while not (terminated or truncated):
    obs, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    times.append(info["time"])
    yaw.append(info["yaw_rate"])
    ref.append(info["yaw_rate_ref"])
    rewards.append(reward)
print(f"{len(rewards)} steps, mean reward {np.mean(rewards):.3f}")
nrmse = np.sqrt(np.mean(np.square(np.subtract(yaw, ref))) / np.mean(np.square(ref)))
print(f"NRMSE of the yaw rate against the reference model: {100 * nrmse:.1f} %")

fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(times, ref, label="reference model r_ref")
ax.plot(times, yaw, label="yaw rate r (rear at 0)")
ax.set_xlabel("time [s]")
ax.set_ylabel("yaw rate [rad/s]")
ax.legend()
fig.tight_layout()

# %%
# A frame
# -------
# ``render_mode="rgb_array"`` returns the frame each env page shows, an RGB image.
env = gym.make("IRS/YawTracking-v1", driver="sine", render_mode="rgb_array")
env.reset(seed=0)
for _ in range(150):
    env.step(np.zeros(1, dtype=np.float32))
frame = env.render()
print(frame.shape, frame.dtype)

fig, ax = plt.subplots(figsize=(6.4, 4.8))
ax.imshow(frame)
ax.set_axis_off()
fig.tight_layout(pad=0)

# %%
# A native vector env
# -------------------
# Every id has a batched vector env: N cars in one core, equal to N single envs with the
# same seeds. Here four cars, each at a speed drawn from 2.0-4.5 m/s per episode.
vec = gym.make_vec(
    "IRS/YawTracking-v1", num_envs=4, vectorization_mode="vector_entry_point", speed=(2.0, 4.5)
)
obs, info = vec.reset(seed=0)
print(obs.shape, info["speed"])
obs, reward, terminated, truncated, info = vec.step(np.zeros((4, 1), dtype=np.float32))
print(reward)
print(irs_gym.ENV_IDS)
