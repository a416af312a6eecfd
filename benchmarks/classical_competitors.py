"""Classical competitors: the scripted rear-steer controllers on the nominal and as-built cars.

Prints the yaw-rate NRMSE [%] against the env's reference model of every
controller on

- the nominal car, the paper's 0.5 Hz sine (0.3 V), 10 s episodes, at 2.0,
  3.0, 3.5 and 4.5 m/s (every controller designed at 3.0 m/s except the
  scheduled DAC; the adaptive DAC stays inside its 20 s identification window
  here, so it is the DAC plus its dither);
- the as-built protocol at 3.0 m/s: 20 cars (env seeds 0-19, every chassis and
  servo parameter off by up to 15 %, ``randomize=0.15``), the sensor arm and
  0.01 rad/s of noise, the 0.5 Hz sine, 30 s episodes scored over the last
  10 s (after the adaptive DAC's window), median and worst car; and the
  adaptive DAC's NRMSE over the whole episode.

Options add the studies behind the defaults: ``--observer`` the DAC observer
scan (the worst nominal sensitivity peak over 2.0-4.5 m/s per ``w0``),
``--robust-bandwidth`` the robust DAC's bandwidth scan on 20 *design* cars
(seeds 1000-1019), ``--robust-stability N`` the sampled loop of the robust DAC
on N more random cars, ``--figure PATH`` the adaptive DAC's parameter error
over time on the 20 cars.

Usage::

    OPENBLAS_NUM_THREADS=1 python benchmarks/classical_competitors.py [--observer]
        [--robust-bandwidth] [--robust-stability 400] [--figure adaptive.png]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np

import baselines
import irs_gym
from baselines.adaptive_study import AS_BUILT, parameter_error_history, plot_parameter_error
from baselines.dac_design import SampledModel
from baselines.discrete_lti import sampled_loop_poles
from baselines.observer import best_observer_bandwidth
from irs_gym.analysis.tracking import nrmse
from irs_gym.dynamics.chain import plant_transfer_function
from irs_gym.envs import Randomization

CONTROLLERS = (
    "open_loop",
    "p",
    "p_tuned",
    "dac",
    "dac_inverse",
    "dac_no_actuator",
    "scheduled_dac",
    "adaptive_dac",
    "robust_dac",
)
NOMINAL_SPEEDS = (2.0, 3.0, 3.5, 4.5)
PERIOD = 0.01


def episode_nrmse(
    name: str,
    n_envs: int,
    seed: int,
    episode_length: float,
    scored: float,
    policy_options: dict | None = None,
    **env_options: object,
) -> np.ndarray:
    """NRMSE per env of one episode of a vector env, over its last ``scored`` seconds [-]."""
    steps = round(episode_length / PERIOD)
    venv = gym.make_vec(
        "IRS/YawTracking-v1",
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        episode_length=episode_length,
        max_episode_steps=steps,
        **env_options,
    )
    policy = baselines.make_policy(name, venv, **(policy_options or {}))
    obs, _ = venv.reset(seed=seed)
    state, yaw, ref = None, [], []
    for k in range(steps):
        action, state = policy.predict(obs, state, episode_start=np.full(n_envs, k == 0))
        obs, _, _, _, info = venv.step(action)
        yaw.append(info["yaw_rate"])
        ref.append(info["yaw_rate_ref"])
    venv.close()
    last = slice(steps - round(scored / PERIOD), steps)
    y, r = np.array(yaw)[last], np.array(ref)[last]
    return nrmse(y, r)


def as_built(name: str, seed: int = 0, scored: float = 10.0, **options: object) -> np.ndarray:
    """The as-built protocol at 3.0 m/s: NRMSE per car [-]."""
    return episode_nrmse(name, 20, seed, 30.0, scored, options or None, speed=3.0, **AS_BUILT)


def table() -> None:
    """Print the NRMSE table of every controller."""
    header = [f"nominal {u:g}" for u in NOMINAL_SPEEDS] + ["as-built median", "as-built worst"]
    print("| controller | " + " | ".join(header) + " |")
    print("|---" * (len(header) + 1) + "|")
    for name in CONTROLLERS:
        nominal = [
            100 * episode_nrmse(name, 1, 0, 10.0, 10.0, speed=u, driver="sine")[0]
            for u in NOMINAL_SPEEDS
        ]
        cars = 100 * as_built(name)
        cells = [f"{x:.3g}" for x in nominal] + [f"{np.median(cars):.3g}", f"{cars.max():.3g}"]
        print(f"| `{name}` | " + " | ".join(cells) + " |", flush=True)
    whole = 100 * as_built("adaptive_dac", scored=30.0)
    print(
        f"\nadaptive_dac over the whole 30 s episode (window included): median "
        f"{np.median(whole):.3g} %, worst {whole.max():.3g} %"
    )


def observer_scan() -> None:
    """Print the worst nominal sensitivity peak over 2.0-4.5 m/s per observer bandwidth."""
    vehicle = irs_gym.get_vehicle("irs2")
    grid = np.round(
        np.concatenate(
            [[16, 17, 18, 19], np.arange(19.5, 21.51, 0.05), [23, 25, 30, 40, 60, 80, 100, 150]]
        ),
        3,
    )
    best, worst = best_observer_bandwidth(vehicle, PERIOD, grid)
    print("observer bandwidth w0 [rad/s] -> worst nominal sensitivity peak over 2.0-4.5 m/s")
    for w0, peak in zip(grid, worst, strict=True):
        print(f"  {w0:7.2f}  {peak:.4f}")
    print(f"minimizer: {best} rad/s")


def robust_bandwidth_scan(bandwidths: tuple[float, ...] = (10, 12, 14, 16, 18, 20, 28, 40)) -> None:
    """Print the robust DAC's NRMSE on the design cars (seeds 1000-1019) per bandwidth."""
    print("robust_dac bandwidth w_b [rad/s] -> as-built NRMSE on design cars (seeds 1000-1019) [%]")
    for wb in bandwidths:
        cars = 100 * as_built("robust_dac", seed=1000, bandwidth=float(wb))
        print(f"  {wb:5.1f}  median {np.median(cars):.3g}  worst {cars.max():.3g}", flush=True)


def robust_stability(count: int) -> None:
    """Print the largest sampled-loop pole radius of the robust DAC over random cars."""
    vehicle = irs_gym.get_vehicle("irs2")
    env = gym.make("IRS/YawTracking-v1", speed=3.0)
    policy = baselines.make_policy("robust_dac", env)
    controller = policy.design.discrete
    rng = np.random.default_rng(12345)
    randomization = Randomization.parse(0.15)
    radii = []
    for _ in range(count):
        car = randomization.sample(vehicle, rng)
        tf = plant_transfer_function(car, 3.0, "rear", True, None)
        model = SampledModel.from_transfer_function(
            np.asarray(tf.num[0][0]), np.asarray(tf.den[0][0]), car.delay, 0.001, 10
        )
        gammas = [model.gamma[:, i] for i in range(model.gamma.shape[1])]
        poles = sampled_loop_poles(model.phi, gammas, model.output, controller, measured_input=1)
        radii.append(np.max(np.abs(poles)))
    radii = np.array(radii)
    print(
        f"robust_dac on {count} random as-built cars (+-15 %): largest closed-loop |z| "
        f"{radii.max():.5f}, unstable loops {int(np.sum(radii >= 1.0))}"
    )


def figure(path: str) -> None:
    """Write the adaptive DAC's parameter error over time on the 20 cars."""
    history = parameter_error_history(20)
    plot_parameter_error(history, path)
    norm = 100 * history.error_norm
    for t in (1.0, 5.0, 10.0, 20.0):
        k = round(t / PERIOD) - 1
        print(
            f"  t = {t:4.1f} s: RMS relative parameter error median {np.median(norm[k]):.3g} %, "
            f"worst {norm[k].max():.3g} %"
        )
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    """Run the table and the requested studies."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--observer", action="store_true", help="the DAC observer scan")
    parser.add_argument("--robust-bandwidth", action="store_true", help="the robust bandwidth scan")
    parser.add_argument("--robust-stability", type=int, metavar="N", help="N random cars")
    parser.add_argument("--figure", metavar="PATH", help="adaptive DAC parameter-error PNG")
    parser.add_argument("--no-table", action="store_true", help="skip the NRMSE table")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if not args.no_table:
        table()
    if args.observer:
        observer_scan()
    if args.robust_bandwidth:
        robust_bandwidth_scan()
    if args.robust_stability:
        robust_stability(args.robust_stability)
    if args.figure:
        figure(args.figure)
    print(f"({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
