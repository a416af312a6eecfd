"""Env options on the command line and in run folders.

``--env-kwargs`` takes a YAML (or JSON) mapping: :func:`parse_env_kwargs`;
:func:`env_kwargs_from_mapping` reads the same options back from a loaded
YAML file (a run's ``config.yaml``, a sweep spec).
:func:`resolved_env_options` lists every option of an IRS env after its
defaults (what ``config.yaml`` records). :data:`POLICY_ENV_OPTIONS` are the
options that shape what a learned policy sees and does (observation layout,
control period, command scaling); evaluation carries them from the run into
every evaluation env, while the evaluation protocol sets the rest (speed,
driver, as-built car, sensor noise, episode length).
"""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import yaml

from irs_gym.envs.options import build_config
from irs_gym.envs.treadmill import treadmill_config
from irs_gym.validation import ParameterError
from train.common.files import load_yaml

__all__ = [
    "POLICY_ENV_OPTIONS",
    "PROTOCOL_ENV_OPTIONS",
    "env_kwargs_from_mapping",
    "parse_env_kwargs",
    "resolved_env_options",
]

PROTOCOL_ENV_OPTIONS: tuple[str, ...] = (
    "speed",
    "plant_vehicle",
    "randomize",
    "yaw_rate_noise",
    "driver",
    "driver_options",
    "episode_length",
    "speed_profile",
    "sensor_arm",
    "yaw_rate_filter",
    "privileged",
)
"""Options the evaluation protocol sets (a run's values are not carried over): the
speed, the maneuver, the as-built car and the sensor model, and ``privileged`` (only an
oracle observes the true car; a run trained with an asymmetric critic is evaluated on
the documented observation, which is all its actor reads)."""

POLICY_ENV_OPTIONS: tuple[str, ...] = (
    "vehicle",
    "history",
    "control_period",
    "chain",
    "rate_limit",
    "saturation",
    "reference",
    "reward",
    "tire_model",
    "tire_shape",
    "friction_coefficient",
    "sideslip_limit",
    "sideslip_penalty",
)
"""Options a learned policy depends on, carried from its run into evaluation envs
(the tire law is the plant it was trained on: a run trained on brush tires is
evaluated on brush tires, and a run whose episodes ended on spinning out is
evaluated with the same limit; the ``terminated`` column says where it fired)."""


def parse_env_kwargs(text: str | None, name: str = "--env-kwargs") -> dict[str, Any]:
    """Parse a YAML/JSON mapping of env options.

    Parameters
    ----------
    text : str or None
        E.g. ``"{history: 8, speed: [2.0, 4.5]}"``; None or empty gives ``{}``.
    name : str, optional
        Used in error messages.

    Returns
    -------
    dict
        The options (lists stay lists; the envs accept them for ranges).

    Raises
    ------
    ParameterError
        If the text is not a YAML mapping with string keys.
    """
    if text is None or not text.strip():
        return {}
    try:
        value = load_yaml(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0]
        raise ParameterError(f"{name} is not valid YAML/JSON: {first}") from None
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ParameterError(f"{name} must be a mapping of option names to values, got {text!r}")
    return _tuples(value)


def env_kwargs_from_mapping(data: Any, name: str = "env_kwargs") -> dict[str, Any]:
    """Env options read back from loaded YAML (lists become tuples, as in :func:`parse_env_kwargs`).

    Parameters
    ----------
    data : dict or None
        Option name -> value, as ``yaml.safe_load`` gives them (None: no options).
    name : str, optional
        Used in error messages.

    Returns
    -------
    dict
        The options, YAML lists turned into tuples (the envs' ``(low, high)``
        ranges), nested mappings included.

    Raises
    ------
    ParameterError
        If ``data`` is not a mapping with string keys.
    """
    if data is None:
        return {}
    if not isinstance(data, dict) or not all(isinstance(k, str) for k in data):
        raise ParameterError(f"{name} must be a mapping of option names to values, got {data!r}")
    return _tuples(data)


def _tuples(value: Any) -> Any:
    # YAML lists -> tuples for the envs' (low, high) options; dicts recursively.
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return tuple(_tuples(v) for v in value)
    return value


def _defaults(fn: Any) -> dict[str, Any]:
    return {
        name: p.default
        for name, p in inspect.signature(fn).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def resolved_env_options(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """Every option of an IRS env after defaults, the given ones on top.

    Parameters
    ----------
    env_id : str
        Registered IRS id.
    env_kwargs : dict
        Options given.

    Returns
    -------
    dict
        Option name -> value (the given value, or the env's default).
    """
    spec = gym.spec(env_id)
    out = _defaults(build_config)
    entry = spec.entry_point
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        entry = getattr(__import__(module, fromlist=[attr]), attr)
    out.update(getattr(entry, "DEFAULTS", {}) or {})
    if env_id == "IRS/Treadmill-v1":
        treadmill = _defaults(treadmill_config)
        out.update(treadmill)
    unknown = sorted(set(env_kwargs) - set(out) - {"render_mode"})
    if unknown:
        raise ParameterError(f"unknown {env_id} option(s) {unknown}; options: {sorted(out)}")
    out.update(env_kwargs)
    return out
