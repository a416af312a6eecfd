"""
Add a car to the catalogue
==========================

Register a variant of the canonical IRS car (ballast on the rear axle), drive it in an env,
design the DAC for it, and see where it sits in the similitude table.
"""

# %%
# A new vehicle
# -------------
# Vehicles are frozen, validated dataclasses (:class:`~irs_gym.vehicles.Vehicle`); build
# one from scratch or change fields of a catalogue car. Every entry says where its numbers
# come from in ``source``.
import dataclasses

import gymnasium as gym
import numpy as np

import irs_gym
from irs_gym.analysis.similitude_tables import similitude_table, similitude_table_markdown
from irs_gym.catalogue import get_vehicle, list_vehicles, register_vehicle

base = get_vehicle("irs2")
# 0.4 kg of ballast 0.1 m behind the CG: the CG moves back along the fixed wheelbase, and
# the yaw inertia about the new CG adds the ballast as a point mass and the body's shift
# (parallel axes).
ballast, offset = 0.4, 0.1
mass = base.chassis.mass + ballast
shift = ballast * offset / mass
chassis = dataclasses.replace(
    base.chassis,
    mass=mass,
    cg_to_front=base.chassis.cg_to_front + shift,
    cg_to_rear=base.chassis.cg_to_rear - shift,
    yaw_inertia=base.chassis.yaw_inertia
    + base.chassis.mass * shift**2
    + ballast * (offset - shift) ** 2,
)
car = base.replace(
    name="irs2_ballast",
    chassis=chassis,
    source="irs2 with 0.4 kg of ballast 0.1 m behind its CG (the docs' tutorial).",
)
register_vehicle(car)
print([name for name in list_vehicles() if name.startswith("irs")])
print(get_vehicle("irs2_ballast").chassis)


def nrmse(error: list[float], reference: list[float]) -> float:
    """Return RMS(error) / RMS(reference) in %."""
    return 100 * float(np.sqrt(np.mean(np.square(error)) / np.mean(np.square(reference))))


# %%
# Drive it
# --------
# Any option that takes a car takes its catalogue name. Here the DAC is designed for the
# new car (the env's nominal ``vehicle``) and drives it on the paper's sine.
env = gym.make("IRS/YawTracking-v1", vehicle="irs2_ballast", driver="sine")
dac = irs_gym.make_policy("dac", env)
obs, info = env.reset(seed=0)
state, err, ref = None, [], []
terminated = truncated = False
while not (terminated or truncated):
    action, state = dac.predict(obs, state)
    obs, reward, terminated, truncated, info = env.step(action)
    err.append(info["yaw_rate"] - info["yaw_rate_ref"])
    ref.append(info["yaw_rate_ref"])
print(f"DAC on its own car: NRMSE {nrmse(err, ref):.2f} %")

# %%
# The same car as an as-built plant: the controller is designed for ``irs2`` (the nominal
# ``vehicle``) but the simulated car is the ballasted one (``plant_vehicle``).
env = gym.make("IRS/YawTracking-v1", vehicle="irs2", plant_vehicle="irs2_ballast", driver="sine")
dac = irs_gym.make_policy("dac", env)
obs, info = env.reset(seed=0)
state, err, ref = None, [], []
terminated = truncated = False
while not (terminated or truncated):
    action, state = dac.predict(obs, state)
    obs, reward, terminated, truncated, info = env.step(action)
    err.append(info["yaw_rate"] - info["yaw_rate_ref"])
    ref.append(info["yaw_rate_ref"])
print(f"irs2's DAC on the ballasted car: NRMSE {nrmse(err, ref):.2f} %")

# %%
# Its Pi groups
# -------------
# The similitude table places it beside the other scale cars.
rows = similitude_table([name for name in list_vehicles() if name.startswith("irs")])
print(similitude_table_markdown(rows))
