"""Hyperparameter files in the rl-baselines3-zoo format, and their safe loader.

One YAML file per algorithm (``train/hyperparams/<algo>.yml``), one entry per
env id, as in rl-baselines3-zoo::

    IRS/YawTracking-v1:
      n_timesteps: !!float 3e5
      policy: MlpPolicy
      n_envs: 8
      normalize: "{'norm_obs': True, 'norm_reward': False}"
      learning_rate: lin_3e-4
      policy_kwargs: "dict(log_std_init=-2, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
      env_kwargs: {history: 8}

Keys the loader handles (everything else goes to the algorithm's
constructor as is):

==================  ===============================================================
``n_timesteps``     training budget [env steps] (``--timesteps`` overrides)
``policy``          SB3 policy name (``MlpPolicy``, ``MlpLstmPolicy``)
``n_envs``          number of envs (``--n-envs`` overrides)
``normalize``       ``VecNormalize``: bool, or a dict / dict string of its
                    keyword arguments (:data:`NORMALIZE_KEYS`: ``norm_obs``,
                    ``norm_reward``, ``clip_obs``, ``clip_reward``, ``gamma``,
                    ``epsilon``; any other key is refused)
``policy_kwargs``   dict or dict string; names allowed: ``nn.<Module>`` and
                    ``th.optim.<Optimizer>`` / ``optim.<Optimizer>`` (torch)
``env_kwargs``      the env's options (irs-gym extension; ``--env-kwargs``
                    and the convenience flags are merged on top)
``env_wrapper``     dotted path, or list of paths / ``{path: kwargs}``, of
                    Gymnasium wrappers applied to each env (not with the
                    native vector env): each must name a subclass of
                    ``gymnasium.Wrapper`` whose constructor takes those
                    kwargs, or it is refused when the entry is resolved
``noise_type``,     action noise of off-policy algorithms: ``normal`` or
``noise_std``       ``ornstein-uhlenbeck`` with that std (per unit action)
``lin_<x>``         any value written ``lin_<x>`` (``learning_rate``,
                    ``clip_range``...) is a linear schedule from ``x`` to 0
==================  ===============================================================

``frame_stack`` and ``callback`` are not supported (they raise): use the
env's ``history`` option for memory.

Strings are parsed by :func:`parse_expression`, a small evaluator of Python
literals and ``dict(...)`` calls over :mod:`ast`: nothing else is executed.
"""

from __future__ import annotations

import ast
import copy
import functools
import importlib
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from irs_gym.validation import ParameterError

__all__ = [
    "HYPERPARAMS_DIR",
    "NORMALIZE_KEYS",
    "Hyperparams",
    "load_hyperparams",
    "parse_expression",
    "resolve_hyperparams",
]

HYPERPARAMS_DIR = Path(__file__).resolve().parents[1] / "hyperparams"
"""The shipped hyperparameter files, one ``<algo>.yml`` per algorithm."""

NORMALIZE_KEYS: tuple[str, ...] = (
    "norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon",
)  # fmt: skip
"""The ``VecNormalize`` keyword arguments ``normalize`` may set (``training`` is irs-train's)."""

_UNSUPPORTED = ("frame_stack", "callback", "vec_env_wrapper")
_NOISE_TYPES = ("normal", "ornstein-uhlenbeck")


# --------------------------------------------------------------------- parse


def _torch_name(parts: list[str]) -> Any:
    # nn.<Module>, th.nn.<Module>, th.optim.<Optimizer>, optim.<Optimizer>.
    import torch

    if parts[:1] in (["th"], ["torch"]):
        parts = parts[1:]
    if len(parts) == 2 and parts[0] == "nn":
        value = getattr(torch.nn, parts[1], None)
        if isinstance(value, type) and issubclass(value, torch.nn.Module):
            return value
    if len(parts) == 2 and parts[0] == "optim":
        value = getattr(torch.optim, parts[1], None)
        if isinstance(value, type) and issubclass(value, torch.optim.Optimizer):
            return value
    return None


def _dotted(node: ast.expr) -> list[str] | None:
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else [*base, node.attr]
    return None


def _evaluate(node: ast.expr, text: str) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        value = _evaluate(node.operand, text)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.List | ast.Tuple):
        items = [_evaluate(e, text) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise ParameterError(f"'**' unpacking is not allowed in {text!r}")
        return {
            _evaluate(k, text): _evaluate(v, text)  # type: ignore[arg-type]
            for k, v in zip(node.keys, node.values, strict=True)
        }
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args or any(k.arg is None for k in node.keywords):
            raise ParameterError(f"dict(...) takes keyword arguments only in {text!r}")
        return {k.arg: _evaluate(k.value, text) for k in node.keywords}
    dotted = _dotted(node)
    if dotted is not None:  # (True, False and None are constants, handled above)
        value = _torch_name(dotted)
        if value is not None:
            return value
        raise ParameterError(
            f"name {'.'.join(dotted)!r} is not allowed in {text!r}; allowed: literals, dict(...), "
            "nn.<Module>, th.optim.<Optimizer>"
        )
    raise ParameterError(
        f"cannot evaluate {ast.unparse(node)!r} in {text!r}: only literals, dict(...), "
        "nn.<Module> and th.optim.<Optimizer> are allowed"
    )


def parse_expression(text: str) -> Any:
    """Evaluate a hyperparameter string safely (literals, ``dict(...)``, torch names).

    Parameters
    ----------
    text : str
        E.g. ``"dict(log_std_init=-2, activation_fn=nn.Tanh, net_arch=[64, 64])"``.

    Returns
    -------
    object
        The value: numbers, strings, bools, None, lists, tuples, dicts, and
        the classes ``nn.<Module>`` / ``th.optim.<Optimizer>``.

    Raises
    ------
    ParameterError
        For a syntax error or any construct outside that set (function calls
        other than ``dict``, names, operators, comprehensions...).
    """
    if not isinstance(text, str):
        raise ParameterError(f"expression must be a str, got {text!r}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ParameterError(f"cannot parse {text!r}: {exc.msg}") from None
    return _evaluate(tree.body, text)


# ------------------------------------------------------------------- load


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """Read the raw entry of ``env_id`` from an algorithm's YAML file.

    Parameters
    ----------
    algo : str
        Algorithm name (``"ppo"``...): the file ``<algo>.yml`` in
        :data:`HYPERPARAMS_DIR` unless ``path`` is given.
    env_id : str
        Entry to read.
    path : str or Path, optional
        Another YAML file in the same format. A relative path that is not
        there from the working directory is looked up where the package is
        installed: ``train/hyperparams/ppo_big_batch.yml`` (as the docs
        write it) or ``ppo_big_batch.yml`` finds the shipped file from a
        wheel install too.

    Returns
    -------
    dict
        The entry, unparsed (a copy).

    Raises
    ------
    ParameterError
        If the file or the entry does not exist.
    """
    file = _hyperparams_file(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    from train.common.files import load_yaml  # aliases refused

    with file.open() as handle:
        try:
            data = load_yaml(handle) or {}
        except yaml.YAMLError as exc:
            raise ParameterError(
                f"hyperparameter file {str(file)!r} is not valid YAML: {exc}"
            ) from None
    if not isinstance(data, dict) or env_id not in data:
        known = sorted(data) if isinstance(data, dict) else []
        raise ParameterError(f"{str(file)!r} has no entry for {env_id!r}; entries: {known}")
    entry = data[env_id]
    if not isinstance(entry, dict):
        raise ParameterError(f"{str(file)!r} entry {env_id!r} must be a mapping, got {entry!r}")
    return copy.deepcopy(entry)


def _hyperparams_file(path: str | Path) -> Path:
    # The file as given, else (a relative path) the installed package's copy.
    file = Path(path)
    if file.is_file():
        return file
    if not file.is_absolute():
        for shipped in (HYPERPARAMS_DIR.parents[1] / file, HYPERPARAMS_DIR / file):
            if shipped.is_file():
                return shipped
    names = sorted(f.name for f in HYPERPARAMS_DIR.glob("*.yml"))
    raise ParameterError(
        f"hyperparameter file {str(file)!r} does not exist (the shipped files, in "
        f"{str(HYPERPARAMS_DIR)!r}: {names})"
    )


def _linear_schedule(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    schedule.__qualname__ = f"linear_schedule({initial!r})"
    return schedule


def _parse_linear(key: str, value: str) -> Callable[[float], float]:
    # "lin_<x>" -> the linear schedule from x to 0.
    try:
        initial = float(value[4:])
    except ValueError:
        raise ParameterError(f"{key}: {value!r} is not lin_<number>") from None
    return _linear_schedule(initial)


def _as_dict(value: Any, key: str) -> dict[str, Any]:
    if isinstance(value, str):
        value = parse_expression(value)
    if not isinstance(value, dict):
        raise ParameterError(f"{key} must be a dict (or a dict string), got {value!r}")
    return dict(value)


def _import(path: str) -> type[Any]:
    # The Gymnasium wrapper class a dotted path names; anything else is refused.
    import gymnasium

    if not isinstance(path, str):
        raise ParameterError(f"env_wrapper must be a dotted path module.Class, got {path!r}")
    module, _, name = path.rpartition(".")
    if not module or not all(part.isidentifier() for part in path.split(".")):
        raise ParameterError(f"env_wrapper {path!r} must be a dotted path module.Class")
    try:
        value = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        raise ParameterError(f"env_wrapper {path!r} cannot be imported") from None
    if not (isinstance(value, type) and issubclass(value, gymnasium.Wrapper)):
        raise ParameterError(
            f"env_wrapper {path!r} is not a gymnasium.Wrapper subclass (got "
            f"{type(value).__name__} {value!r:.60}); only Gymnasium wrapper classes are accepted"
        )
    return value


def _check_wrapper_kwargs(path: str, cls: type[Any], kwargs: dict[str, Any]) -> None:
    try:
        signature = inspect.signature(cls)
    except (TypeError, ValueError):  # no signature to check against
        return
    try:
        signature.bind(None, **kwargs)
    except TypeError as exc:
        raise ParameterError(f"env_wrapper {path!r} does not take {kwargs!r}: {exc}") from None


def _wrappers(value: Any) -> list[tuple[str, dict[str, Any]]]:
    items = value if isinstance(value, list) else [value]
    out = []
    for item in items:
        if isinstance(item, str):
            path, kwargs = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            ((path, kwargs),) = item.items()
            if kwargs is not None and not isinstance(kwargs, dict):
                raise ParameterError(
                    f"env_wrapper {path!r}: kwargs must be a mapping, got {kwargs!r}"
                )
            kwargs = dict(kwargs or {})
        else:
            raise ParameterError(
                f"env_wrapper entries must be 'module.Class' or {{'module.Class': kwargs}}, "
                f"got {item!r}"
            )
        _check_wrapper_kwargs(path, _import(path), kwargs)
        out.append((path, kwargs))
    return out


def _check_normalize(normalize: dict[str, Any], key: str) -> dict[str, Any]:
    # Only VecNormalize's user keys, each of its type and range.
    for name, value in normalize.items():
        if name not in NORMALIZE_KEYS:
            raise ParameterError(
                f"{key} has unknown key {name!r}; allowed: {', '.join(NORMALIZE_KEYS)}"
            )
        if name in ("norm_obs", "norm_reward"):
            if not isinstance(value, bool):
                raise ParameterError(f"{key}.{name} must be True or False, got {value!r}")
            continue
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if name == "gamma":
            if not (number and 0 < value <= 1):
                raise ParameterError(f"{key}.gamma must be a number in (0, 1], got {value!r}")
        elif not (number and math.isfinite(value) and value > 0):
            raise ParameterError(f"{key}.{name} must be a finite number > 0, got {value!r}")
    return normalize


@dataclass(frozen=True)
class Hyperparams:
    """A resolved hyperparameter entry.

    Attributes
    ----------
    n_timesteps : int or None
        Training budget [env steps].
    policy : str
        SB3 policy name.
    n_envs : int
        Number of envs.
    normalize : dict or None
        ``VecNormalize`` keyword arguments, or None for no normalization.
    env_kwargs : dict
        Env options from the file.
    env_wrappers : list of (str, dict)
        Gymnasium wrappers (dotted path, kwargs).
    algo_kwargs : dict
        Everything else for the algorithm's constructor (schedules as
        callables, ``policy_kwargs`` parsed, ``action_noise`` built).
    raw : dict
        The entry as written (for ``config.yaml``).
    """

    n_timesteps: int | None
    policy: str
    n_envs: int
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    env_wrappers: list[tuple[str, dict[str, Any]]]
    algo_kwargs: dict[str, Any]
    raw: dict[str, Any] = field(default_factory=dict)

    def make_wrappers(self) -> list[Callable[[Any], Any]]:
        """Return the wrappers as callables ``env -> wrapped env``."""
        out = []
        for path, kwargs in self.env_wrappers:
            cls = _import(path)
            out.append(functools.partial(cls, **kwargs))
        return out


def resolve_hyperparams(
    entry: dict[str, Any], n_actions: int = 1, overrides: dict[str, Any] | None = None
) -> Hyperparams:
    """Turn a raw entry (plus overrides) into constructor arguments.

    Parameters
    ----------
    entry : dict
        A raw entry (:func:`load_hyperparams`).
    n_actions : int, optional
        Action dimension, for the action noise. Default 1.
    overrides : dict, optional
        Keys replacing the entry's (``--hyperparams key=value``), same syntax.

    Returns
    -------
    Hyperparams
        The resolved entry.
    """
    raw = {**entry, **dict(overrides or {})}
    hp = dict(raw)
    for key in _UNSUPPORTED:
        if key in hp:
            raise ParameterError(
                f"hyperparameter {key!r} is not supported by irs-train "
                "(use the env's history option for memory)"
            )
    n_timesteps = hp.pop("n_timesteps", None)
    if n_timesteps is not None:
        n_timesteps = _budget(n_timesteps)
    policy = hp.pop("policy", "MlpPolicy")
    if not isinstance(policy, str):
        raise ParameterError(f"policy must be an SB3 policy name, got {policy!r}")
    n_envs = hp.pop("n_envs", 1)
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ParameterError(f"n_envs must be an int >= 1, got {n_envs!r}")
    normalize_value = hp.pop("normalize", False)
    normalize: dict[str, Any] | None
    if isinstance(normalize_value, bool):
        normalize = {} if normalize_value else None
    else:
        normalize = _as_dict(normalize_value, "normalize")
    if normalize is not None:
        _check_normalize(normalize, "normalize")
    normalize_kwargs = hp.pop("normalize_kwargs", None)
    if normalize_kwargs is not None:
        extra = _check_normalize(_as_dict(normalize_kwargs, "normalize_kwargs"), "normalize_kwargs")
        normalize = {**(normalize or {}), **extra}
    env_kwargs = _as_dict(hp.pop("env_kwargs", {}) or {}, "env_kwargs")
    wrappers = _wrappers(hp.pop("env_wrapper")) if "env_wrapper" in hp else []
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = _as_dict(hp["policy_kwargs"], "policy_kwargs")
    noise_type = hp.pop("noise_type", None)
    noise_std = hp.pop("noise_std", None)
    if noise_type is not None:
        hp["action_noise"] = _action_noise(noise_type, noise_std, n_actions)
    elif noise_std is not None:
        raise ParameterError("noise_std needs noise_type ('normal' or 'ornstein-uhlenbeck')")
    for key, value in list(hp.items()):
        if isinstance(value, str) and value.startswith("lin_"):
            hp[key] = _parse_linear(key, value)
        elif key == "train_freq" and isinstance(value, list):
            hp[key] = tuple(value)
    return Hyperparams(
        n_timesteps=n_timesteps,
        policy=policy,
        n_envs=n_envs,
        normalize=normalize,
        env_kwargs=env_kwargs,
        env_wrappers=wrappers,
        algo_kwargs=hp,
        raw=raw,
    )


def _budget(value: Any) -> int:
    # n_timesteps as written in zoo files (3e5, "3e5", 300000) -> an int >= 1.
    try:
        steps = int(float(value))
    except (TypeError, ValueError, OverflowError):
        steps = 0
    if steps < 1:
        raise ParameterError(f"n_timesteps must be a number >= 1 [env steps], got {value!r}")
    return steps


def _action_noise(noise_type: Any, noise_std: Any, n_actions: int) -> Any:
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    if noise_type not in _NOISE_TYPES:
        raise ParameterError(f"noise_type must be one of {list(_NOISE_TYPES)}, got {noise_type!r}")
    try:
        std = float(0.1 if noise_std is None else noise_std)
    except (TypeError, ValueError):
        raise ParameterError(f"noise_std must be a number, got {noise_std!r}") from None
    if std <= 0:
        raise ParameterError(f"noise_std must be > 0, got {std!r}")
    mean, sigma = np.zeros(n_actions), std * np.ones(n_actions)
    if noise_type == "normal":
        return NormalActionNoise(mean=mean, sigma=sigma)
    return OrnsteinUhlenbeckActionNoise(mean=mean, sigma=sigma)
