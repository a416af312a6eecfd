"""The ``privileged=True`` observation: the episode's true car, for training signals.

With ``privileged=True`` an env's observation is a :class:`gymnasium.spaces.Dict`:

- ``"observation"``: the usual ``Box`` (:class:`~irs_gym.observation.ObservationLayout`),
  bit-equal to the observation of the env without the option for the same seed;
- ``"privileged"``: ``Box(float32, (15,))``, what no real controller can
  measure: the as-built car simulated in this episode as factors of the
  nominal ``vehicle`` (car's value / nominal value), and the forward speed of
  the coming control period as a factor of the nominal car's design speed.
  On the nominal car at its design speed every entry is exactly 1.

The entries, in :data:`PRIVILEGED_FIELDS` order (the randomized fields of
:class:`~irs_gym.envs.randomization.Randomization`, then the speed):

=====  ===============================  ===================================================
index  name                             factor of
=====  ===============================  ===================================================
0      ``mass``                         mass m
1      ``yaw_inertia``                  yaw inertia Iz
2      ``cg_to_front``                  CG to front axle a (the wheelbase is kept)
3      ``cornering_stiffness_front``    front axle cornering stiffness Cf
4      ``cornering_stiffness_rear``     rear axle cornering stiffness Cr
5-8    ``front_gain`` ...               front servo gain, natural frequency, damping,
                                        rate limit
9-12   ``rear_gain`` ...                rear servo gain, natural frequency, damping,
                                        rate limit
13     ``delay``                        communication delay (1 when the nominal has none)
14     ``speed``                        forward speed U / nominal design speed
=====  ===============================  ===================================================

The car entries are set at every reset of an env (from the plant's as-built
vehicle, :attr:`irs_gym.dynamics.Plant.vehicles`); the speed entry at every
step (a treadmill speed profile changes it within an episode). Use it for
training signals (an asymmetric critic, a teacher policy) or for the
``dac_oracle`` bound; a controller that could run on the testbed reads only
``"observation"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from irs_gym.envs.randomization import Randomization
from irs_gym.validation import ParameterError
from irs_gym.vehicles import Vehicle

__all__ = [
    "OBSERVATION_KEY",
    "PRIVILEGED_FIELDS",
    "PRIVILEGED_KEY",
    "PrivilegedObservation",
    "car_from_factors",
    "check_factor_bounds",
]

PRIVILEGED_FIELDS: tuple[str, ...] = (*Randomization.FIELDS, "speed")
"""Names of the ``"privileged"`` entries, in order (see the module docs)."""

OBSERVATION_KEY = "observation"
"""Key of the usual observation in the ``Dict`` observation."""

PRIVILEGED_KEY = "privileged"
"""Key of the privileged factors in the ``Dict`` observation."""

FACTOR_BOUND = 100.0
"""Observation-space bound of every factor [-] (far beyond any randomization).

An env whose configuration could pass it (:func:`check_factor_bounds`) is
rejected when it is made, so every privileged observation is inside its space.
"""

_SPEED = len(PRIVILEGED_FIELDS) - 1


def check_factor_bounds(
    vehicle: Vehicle, plant_vehicle: Vehicle, randomize: Randomization, max_speed: float
) -> None:
    """Raise unless every factor an env of this configuration observes is within the bound.

    The highest factor of a car field is the ``plant_vehicle``'s factor of
    ``vehicle`` times the top of its randomization range; the speed's is the
    highest speed over ``vehicle``'s design speed. Each must be at most
    :data:`FACTOR_BOUND`, the ``"privileged"`` space's upper bound (factors
    are positive, so its lower bound 0 holds).

    Parameters
    ----------
    vehicle : Vehicle
        The nominal car (the env's ``vehicle``).
    plant_vehicle : Vehicle
        The simulated car before randomization (the env's ``plant_vehicle``).
    randomize : Randomization
        The per-episode factor ranges.
    max_speed : float
        The highest forward speed of an episode [m/s].

    Raises
    ------
    ParameterError
        Naming the field (or the speed), its highest factor and the bound.
    """
    car = Randomization.factors_of(plant_vehicle, vehicle)
    for name in Randomization.FIELDS:
        high = car[name] * randomize.factor_range(name)[1]
        if not high <= FACTOR_BOUND:
            raise ParameterError(
                f"privileged=True: the simulated car's {name} can reach {high:.4g} x the "
                f"nominal vehicle's (plant_vehicle times the top of randomize), beyond the "
                f"privileged space's bound of {FACTOR_BOUND:g} x; use a plant_vehicle and "
                f"randomize within {FACTOR_BOUND:g} x of vehicle"
            )
    speed = max_speed / float(vehicle.design_speed)
    if not speed <= FACTOR_BOUND:
        raise ParameterError(
            f"privileged=True: the highest speed, {max_speed:g} m/s, is {speed:.4g} x the "
            f"nominal vehicle's design speed ({float(vehicle.design_speed):g} m/s), beyond the "
            f"privileged space's bound of {FACTOR_BOUND:g} x"
        )


class PrivilegedObservation:
    """The privileged entries of ``n_envs`` envs, and the ``Dict`` they form with the observation.

    Parameters
    ----------
    nominal : Vehicle
        The nominal car (the env's ``vehicle``): the factors are of its values.
    n_envs : int
        Number of envs.

    Attributes
    ----------
    factors : ndarray, shape (n_envs, 15)
        The current factors (float64), columns :data:`PRIVILEGED_FIELDS`.
    """

    def __init__(self, nominal: Vehicle, n_envs: int) -> None:
        self.nominal = nominal
        self.design_speed = float(nominal.design_speed)
        self.factors = np.ones((int(n_envs), len(PRIVILEGED_FIELDS)))

    @staticmethod
    def space(observation: spaces.Box) -> spaces.Dict:
        """Return the ``Dict`` space of one env around its observation ``Box``.

        Parameters
        ----------
        observation : gymnasium.spaces.Box
            The env's usual observation space.

        Returns
        -------
        gymnasium.spaces.Dict
            ``{"observation": observation, "privileged": Box(0, 100, (15,), float32)}``.
        """
        privileged = spaces.Box(0.0, FACTOR_BOUND, (len(PRIVILEGED_FIELDS),), dtype=np.float32)
        return spaces.Dict({OBSERVATION_KEY: observation, PRIVILEGED_KEY: privileged})

    def reset(self, vehicles: Sequence[Vehicle], envs: Sequence[int] | NDArray[np.intp]) -> None:
        """Set the car factors of the envs that reset.

        Parameters
        ----------
        vehicles : sequence of Vehicle
            Every env's simulated (as-built) car (``core.plant.vehicles``).
        envs : sequence of int
            The envs that reset.
        """
        for i in envs:
            car = Randomization.factors_of(vehicles[int(i)], self.nominal)
            self.factors[int(i), :_SPEED] = [car[name] for name in Randomization.FIELDS]

    def observe(
        self, observation: NDArray[np.float32], speeds: NDArray[np.float64]
    ) -> dict[str, NDArray[np.float32]]:
        """Return the ``Dict`` observation of a batch (or of one env).

        Parameters
        ----------
        observation : ndarray of float32, shape (n_envs, size) or (size,)
            The usual observation(s) (kept, not copied).
        speeds : ndarray, shape (n_envs,) or (1,)
            Forward speed of the coming control period [m/s].

        Returns
        -------
        dict
            ``"observation"`` and ``"privileged"`` (float32, a new array; one
            row for a single observation).
        """
        self.factors[:, _SPEED] = speeds / self.design_speed
        privileged = self.factors.astype(np.float32)
        if observation.ndim == 1:
            privileged = privileged[0]
        return {OBSERVATION_KEY: observation, PRIVILEGED_KEY: privileged}


def car_from_factors(
    nominal: Vehicle, factors: Sequence[float] | NDArray[Any], plant_step: float = 0.001
) -> Vehicle:
    """Return the car that a ``"privileged"`` entry describes.

    Parameters
    ----------
    nominal : Vehicle
        The env's nominal car.
    factors : sequence of float
        The first 14 entries of a ``"privileged"`` row (:data:`PRIVILEGED_FIELDS`
        without the speed), or all 15 (the speed is ignored).
    plant_step : float, optional
        The plant step [s]: the delay is rounded to whole steps, as the
        randomization draws it. Default 0.001.

    Returns
    -------
    Vehicle
        ``nominal`` with every field whose factor is not exactly 1 scaled (the
        CG moves along the fixed wheelbase); ``nominal`` itself when every
        factor is 1.
    """
    values = dict(zip(Randomization.FIELDS, (float(f) for f in factors), strict=False))
    changed = {name: f for name, f in values.items() if f != 1.0}
    if not changed:
        return nominal
    cfg = {name: (f, f) for name, f in changed.items()}
    # (Randomization draws low + (high - low) u = f exactly for a zero-width range.)
    return Randomization(tuple(cfg.items())).sample(nominal, np.random.default_rng(0), plant_step)
