"""A run's files that load with no code run: the policy's weights and description, its statistics.

SB3's own files are pickles: ``vecnormalize.pkl`` is one, and ``model.zip``
holds cloudpickled entries (the spaces, the schedules). Unpickling a file
runs whatever code it names, so a run folder from elsewhere could run code
on load. Every save therefore also writes three files that hold only data
(:func:`write_safe_files`, called by :func:`train.training.build.save_model`):

======================  ==========================================================
``policy.pt``           the policy's weights (a torch state dict, read back with
                        ``torch.load(..., weights_only=True)``)
``policy.json``         what rebuilds the policy around them: the algorithm, the
                        policy name and its keyword arguments, the observation
                        space (a Box, or a Dict of Boxes: its keys in order and
                        each Box) and the action space, the step count
``vecnormalize.npz``    the ``VecNormalize`` statistics as plain arrays (read with
                        ``allow_pickle=False``), when the run normalizes: for a
                        Dict observation one mean and variance per key of
                        ``norm_obs_keys`` (``obs_keys``, ``obs_mean_<i>``...)
======================  ==========================================================

The policy name is an SB3 alias of the algorithm (``MlpPolicy``,
``MultiInputPolicy``...) or one of irs-train's own classes, looked up in the
allow-list :data:`train.training.algos.POLICIES`
(``AsymmetricMultiInputPolicy``); ``policy.json`` never names a module to
import.

:func:`load_safe_model` and :func:`load_safe_normalizer` read them back:
evaluation (:func:`train.evaluation.learned.load_run`) loads a run from them,
with the run's ``config.yaml`` (YAML, read safely), and unpickles nothing.
The rebuilt policy is the algorithm's own policy class with the same
weights, so it acts as SB3's full load does, to the bit. A folder without
these files, and ``irs-train --resume`` (which needs SB3's full load,
optimizer and all), use :mod:`train.training.loading` after its one-line
warning that the folder must be trusted.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import ParameterError
from train.common.files import atomic_replace, atomic_write_text

__all__ = [
    "POLICY_META_FILE",
    "POLICY_WEIGHTS_FILE",
    "SAFE_FORMAT",
    "SAFE_NORMALIZER_FILE",
    "SafeDictNormalizer",
    "SafeModel",
    "SafeNormalizer",
    "has_safe_files",
    "load_safe_model",
    "load_safe_normalizer",
    "write_safe_files",
]

POLICY_WEIGHTS_FILE = "policy.pt"
"""The policy's weights: a torch state dict (``torch.load(..., weights_only=True)``)."""

POLICY_META_FILE = "policy.json"
"""What rebuilds the policy around its weights (algorithm, policy, its kwargs, spaces)."""

SAFE_NORMALIZER_FILE = "vecnormalize.npz"
"""The ``VecNormalize`` statistics as plain arrays."""

SAFE_FORMAT = 1
"""Version of :data:`POLICY_META_FILE`'s layout."""


def _reason(exc: BaseException) -> str:
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


class _Unencodable(Exception):
    # A policy keyword argument that plain data cannot describe.
    pass


def _torch_class_name(value: type) -> str | None:
    import torch

    for prefix, namespace in (("nn", torch.nn), ("optim", torch.optim)):
        if getattr(namespace, value.__name__, None) is value:
            return f"{prefix}.{value.__name__}"
    return None


def _encode(value: Any) -> Any:
    # Policy keyword arguments as JSON: tuples and torch classes marked.
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else {"__float__": repr(value)}
    if isinstance(value, list):
        return [_encode(v) for v in value]
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v) for v in value]}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, type):
        name = _torch_class_name(value)
        if name is not None:
            return {"__torch__": name}
    raise _Unencodable(repr(value))


def _decode(value: Any, where: str) -> Any:
    from train.training.hyperparams import parse_expression

    if isinstance(value, list):
        return [_decode(v, where) for v in value]
    if isinstance(value, dict):
        if set(value) == {"__tuple__"}:
            return tuple(_decode(v, where) for v in value["__tuple__"])
        if set(value) == {"__torch__"}:
            # nn.<Module> / optim.<Optimizer> only (parse_expression refuses the rest).
            return parse_expression(str(value["__torch__"]))
        if set(value) == {"__float__"}:
            return float(str(value["__float__"]))
        return {str(k): _decode(v, where) for k, v in value.items()}
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise ParameterError(f"{where!r} holds {value!r}, which no policy argument can be")


def _encode_box(space: Any) -> dict[str, Any]:
    from gymnasium import spaces

    if type(space) is not spaces.Box:
        raise _Unencodable(repr(space))
    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": [_encode(float(x)) for x in space.low.reshape(-1)],
        "high": [_encode(float(x)) for x in space.high.reshape(-1)],
    }


def _encode_space(space: Any) -> dict[str, Any]:
    # A Box, or a Dict of Boxes (the privileged=True observation): its keys in order.
    from gymnasium import spaces

    if type(space) is spaces.Dict:
        keys = list(space.spaces)
        if not all(isinstance(k, str) for k in keys):
            raise _Unencodable(repr(space))
        return {"type": "Dict", "keys": keys, "spaces": {k: _encode_box(space[k]) for k in keys}}
    return _encode_box(space)


def _decode_box(data: Any, where: str) -> Any:
    from gymnasium import spaces

    if data["type"] != "Box" or data["dtype"] not in ("float32", "float64"):
        raise ValueError(f"type {data['type']!r} of dtype {data['dtype']!r}")
    shape = tuple(int(n) for n in data["shape"])
    low = np.asarray([_decode(x, where) for x in data["low"]], np.float64).reshape(shape)
    high = np.asarray([_decode(x, where) for x in data["high"]], np.float64).reshape(shape)
    return spaces.Box(low.astype(data["dtype"]), high.astype(data["dtype"]), dtype=data["dtype"])


def _decode_space(data: Any, where: str, name: str) -> Any:
    from gymnasium import spaces

    try:
        if data["type"] != "Dict":
            return _decode_box(data, where)
        keys = [str(k) for k in data["keys"]]
        if len(set(keys)) != len(keys) or set(keys) != set(data["spaces"]):
            raise ValueError(f"keys {keys!r} and spaces {sorted(data['spaces'])!r} differ")
        boxes = {k: _decode_box(data["spaces"][k], where) for k in keys}
        space = spaces.Dict(boxes)
        if list(space.spaces) != keys:  # gymnasium sorts a mapping's keys
            raise ValueError(f"keys {keys!r} out of gymnasium's order {list(space.spaces)!r}")
        return space
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ParameterError(
            f"{where!r} holds no readable {name} (a Box space, or a Dict of Box spaces): "
            f"{_reason(exc)}"
        ) from None


def _algo_name(model: Any) -> str | None:
    from train.training.algos import ALGOS

    return next((name for name, cls in ALGOS.items() if type(model) is cls), None)


def _policy_name(model: Any) -> str | None:
    # The SB3 alias of the model's policy class, or its name in irs-train's allow-list
    # (train.training.algos.POLICIES); None for any other class.
    from train.training.algos import POLICIES, policy_class

    aliases = getattr(model, "policy_aliases", {})
    alias = next((k for k, v in aliases.items() if v is model.policy_class), None)
    if alias is None:
        alias = next((k for k in POLICIES if policy_class(k) is model.policy_class), None)
    return alias


def _policy_meta(model: Any, normalizes: bool) -> dict[str, Any] | None:
    # What policy.json holds, or None when plain data cannot describe the policy.
    import torch
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    algo = _algo_name(model)
    alias = _policy_name(model)
    if algo is None or alias is None:
        return None
    kwargs = dict(model.policy_kwargs)
    if isinstance(model, OnPolicyAlgorithm):  # SB3 passes use_sde beside the kwargs
        kwargs["use_sde"] = bool(model.use_sde)
    try:
        meta = {
            "format": SAFE_FORMAT,
            "algo": algo,
            "policy": alias,
            "policy_kwargs": _encode(kwargs),
            "observation_space": _encode_space(model.observation_space),
            "action_space": _encode_space(model.action_space),
        }
    except _Unencodable:
        return None
    import stable_baselines3

    meta.update(
        num_timesteps=int(model.num_timesteps),
        weights=POLICY_WEIGHTS_FILE,
        normalizer=SAFE_NORMALIZER_FILE if normalizes else None,
        versions={"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
    )
    return meta


def _normalizer_arrays(venv: Any) -> dict[str, Any]:
    # The npz's arrays. A Dict observation's statistics (one RunningMeanStd per key
    # of norm_obs_keys) are obs_mean_<i>, obs_var_<i>, obs_count_<i> for the i-th of
    # obs_keys; a Box's are obs_mean, obs_var, obs_count.
    ret = venv.ret_rms
    arrays: dict[str, Any] = {}
    if isinstance(venv.obs_rms, dict):
        keys = list(venv.norm_obs_keys or [])
        arrays["obs_keys"] = np.asarray(keys, dtype=np.str_).reshape(len(keys))
        for i, key in enumerate(keys):
            rms = venv.obs_rms[key]
            arrays[f"obs_mean_{i}"] = np.asarray(rms.mean, np.float64)
            arrays[f"obs_var_{i}"] = np.asarray(rms.var, np.float64)
            arrays[f"obs_count_{i}"] = np.float64(rms.count)
    else:
        obs = venv.obs_rms
        arrays["obs_mean"] = np.asarray(obs.mean, np.float64)
        arrays["obs_var"] = np.asarray(obs.var, np.float64)
        arrays["obs_count"] = np.float64(obs.count)
    arrays.update(
        ret_mean=np.asarray(ret.mean, np.float64),
        ret_var=np.asarray(ret.var, np.float64),
        ret_count=np.float64(ret.count),
        clip_obs=np.float64(venv.clip_obs),
        clip_reward=np.float64(venv.clip_reward),
        gamma=np.float64(venv.gamma),
        epsilon=np.float64(venv.epsilon),
        norm_obs=np.bool_(venv.norm_obs),
        norm_reward=np.bool_(venv.norm_reward),
    )
    return arrays


def write_safe_files(model: Any, venv: Any, run_dir: str | Path) -> bool:
    """Write a run's files that load with no code run: ``policy.pt``, ``policy.json``, the npz.

    See the module docs. Each file is written whole
    (:func:`~train.common.files.atomic_replace`); ``policy.json`` last, so a
    folder whose ``policy.json`` matches its weights is complete.

    Parameters
    ----------
    model : BaseAlgorithm
        The model.
    venv : VecEnv
        Its training env (statistics written when it is a ``VecNormalize``).
    run_dir : str or Path
        The run folder.

    Returns
    -------
    bool
        Whether they were written: False (and any older ``policy.json``
        removed) for a policy that plain data cannot describe (a custom
        class in its keyword arguments, a space other than a Box or a Dict
        of Boxes, a policy class neither SB3's nor one of
        :data:`train.training.algos.POLICIES`); such a run loads only
        through SB3's pickles.
    """
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    run_dir = Path(run_dir)
    normalizes = isinstance(venv, VecNormalize)
    meta = _policy_meta(model, normalizes)
    if meta is None:
        (run_dir / POLICY_META_FILE).unlink(missing_ok=True)
        return False
    state = {k: v.detach().cpu() for k, v in model.policy.state_dict().items()}
    atomic_replace(run_dir / POLICY_WEIGHTS_FILE, lambda tmp: torch.save(state, tmp))
    if normalizes:
        arrays = _normalizer_arrays(venv)

        def write_npz(tmp: Path) -> None:
            with tmp.open("wb") as handle:
                np.savez(handle, **arrays)

        atomic_replace(run_dir / SAFE_NORMALIZER_FILE, write_npz)
    atomic_write_text(run_dir / POLICY_META_FILE, json.dumps(meta, indent=2) + "\n")
    return True


def has_safe_files(run_dir: str | Path, *, normalizes: bool) -> bool:
    """Whether a run folder holds the files that load with no code run (see the module docs).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    normalizes : bool
        The run normalizes its observations (the npz is needed too).

    Returns
    -------
    bool
        ``policy.json`` and ``policy.pt`` exist, and ``vecnormalize.npz`` when
        ``normalizes``.
    """
    run_dir = Path(run_dir)
    names = [POLICY_META_FILE, POLICY_WEIGHTS_FILE] + ([SAFE_NORMALIZER_FILE] if normalizes else [])
    return all((run_dir / name).is_file() for name in names)


class SafeNormalizer:
    """Frozen ``VecNormalize`` observation statistics, read from plain arrays.

    ``normalize_obs`` computes what ``VecNormalize.normalize_obs`` does, with
    the same numpy operations (so the same numbers to the bit).

    Parameters
    ----------
    mean, var : ndarray
        Running mean and variance of each observation entry.
    clip_obs : float
        Clip of the normalized observation.
    epsilon : float
        Added to the variance.
    norm_obs : bool
        Normalize observations (False: ``normalize_obs`` is the identity).
    """

    def __init__(
        self,
        mean: NDArray[np.float64],
        var: NDArray[np.float64],
        clip_obs: float,
        epsilon: float,
        norm_obs: bool = True,
    ) -> None:
        self.mean = np.asarray(mean, np.float64)
        self.var = np.asarray(var, np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.norm_obs = bool(norm_obs)
        self.training = False

    @property
    def shape(self) -> tuple[int, ...]:
        """Observation shape the statistics are for."""
        return tuple(self.mean.shape)

    def normalize_obs(self, obs: NDArray) -> NDArray:
        """Return ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` as float32."""
        if not self.norm_obs:
            return np.array(obs, copy=True)
        scaled = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)


class SafeDictNormalizer:
    """Frozen ``VecNormalize`` statistics of a ``Dict`` observation, one set per key.

    ``normalize_obs`` computes what ``VecNormalize.normalize_obs`` does for a
    dict (each key of ``norm_obs_keys`` normalized, float32; the other keys
    copied), with the same numpy operations (so the same numbers to the bit).

    Parameters
    ----------
    mean, var : dict of str to ndarray
        Running mean and variance of each entry of each normalized key.
    clip_obs : float
        Clip of the normalized observation.
    epsilon : float
        Added to the variance.
    norm_obs : bool
        Normalize observations (False: ``normalize_obs`` copies).
    """

    def __init__(
        self,
        mean: dict[str, NDArray[np.float64]],
        var: dict[str, NDArray[np.float64]],
        clip_obs: float,
        epsilon: float,
        norm_obs: bool = True,
    ) -> None:
        self.norm_obs_keys = list(mean)
        self.mean = {k: np.asarray(v, np.float64) for k, v in mean.items()}
        self.var = {k: np.asarray(var[k], np.float64) for k in mean}
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.norm_obs = bool(norm_obs)
        self.training = False

    @property
    def shape(self) -> dict[str, tuple[int, ...]]:
        """Shape of each normalized key's observation."""
        return {k: tuple(v.shape) for k, v in self.mean.items()}

    def normalize_obs(self, obs: dict[str, NDArray]) -> dict[str, NDArray]:
        """Return ``obs`` with each normalized key as :meth:`SafeNormalizer.normalize_obs`."""
        out = {k: np.array(v, copy=True) for k, v in obs.items()}
        if self.norm_obs:
            for key in self.norm_obs_keys:
                scaled = (obs[key] - self.mean[key]) / np.sqrt(self.var[key] + self.epsilon)
                out[key] = np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)
        return out


def _check_statistics(path: Path, what: str, mean: NDArray, var: NDArray) -> None:
    if mean.shape != var.shape or not (np.all(np.isfinite(mean)) and np.all(var >= 0)):
        raise ParameterError(
            f"{str(path)!r} holds no usable normalization statistics{what} (a mean of shape "
            f"{mean.shape}, a variance of shape {var.shape}, each finite, the variance >= 0)"
        )


def load_safe_normalizer(
    path: str | Path,
    observation_shape: tuple[int, ...] | dict[str, tuple[int, ...]] | None = None,
) -> SafeNormalizer | SafeDictNormalizer:
    """Read ``vecnormalize.npz`` (no pickle), or say in one line which file is bad and why.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file.
    observation_shape : tuple of int, or dict of str to tuple of int, optional
        The observation shape the statistics must have (the policy's): a
        ``Dict`` observation's as key -> shape (each normalized key must be
        one of them, with its shape).

    Returns
    -------
    SafeNormalizer or SafeDictNormalizer
        The statistics (per key for a ``Dict`` observation's).

    Raises
    ------
    ParameterError
        If the file is missing, unreadable, lacks an array, holds a non-finite
        or negative variance, or is for another observation shape.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    keys: list[str] | None = None
    try:
        with path.open("rb") as handle, np.load(handle, allow_pickle=False) as data:
            if "obs_keys" in data.files:
                keys = [str(k) for k in np.asarray(data["obs_keys"]).reshape(-1)]
                numbered = list(enumerate(keys))
                means = {k: np.asarray(data[f"obs_mean_{i}"], np.float64) for i, k in numbered}
                vars_ = {k: np.asarray(data[f"obs_var_{i}"], np.float64) for i, k in numbered}
            else:
                mean = np.asarray(data["obs_mean"], np.float64)
                var = np.asarray(data["obs_var"], np.float64)
            clip_obs = float(data["clip_obs"])
            epsilon = float(data["epsilon"])
            norm_obs = bool(data["norm_obs"])
    except Exception as exc:  # zipfile, numpy and key errors of a bad file
        raise ParameterError(
            f"{str(path)!r} holds no readable normalization statistics (truncated or corrupt: "
            f"{_reason(exc)})"
        ) from None
    if keys is None:
        _check_statistics(path, "", mean, var)
        if observation_shape is not None and mean.shape != tuple(observation_shape):
            raise ParameterError(
                f"{str(path)!r} holds statistics of observations of shape {mean.shape}, the policy "
                f"reads {observation_shape}: it belongs to another run"
            )
        return SafeNormalizer(mean, var, clip_obs, epsilon, norm_obs)
    if len(set(keys)) != len(keys):
        raise ParameterError(f"{str(path)!r} names an observation key twice: {keys}")
    for key in keys:
        _check_statistics(path, f" of {key!r}", means[key], vars_[key])
    if observation_shape is not None:
        wanted = (
            {str(k): tuple(v) for k, v in observation_shape.items()}
            if isinstance(observation_shape, dict)
            else None
        )
        got = {k: means[k].shape for k in keys}
        if wanted is None or any(k not in wanted or wanted[k] != got[k] for k in keys):
            raise ParameterError(
                f"{str(path)!r} holds statistics of observations {got}, the policy reads "
                f"{wanted if wanted is not None else tuple(observation_shape)}: it belongs to "
                "another run"
            )
    return SafeDictNormalizer(means, vars_, clip_obs, epsilon, norm_obs)


class SafeModel:
    """A run's policy rebuilt from ``policy.json`` and its weights, with no SB3 model around it.

    It offers what evaluation uses of an SB3 model: ``policy``,
    ``observation_space``, ``action_space``, ``num_timesteps`` and
    ``predict`` (SB3's own ``BaseAlgorithm.predict`` calls the policy's).

    Parameters
    ----------
    policy : stable_baselines3.common.policies.BasePolicy
        The policy, weights loaded, in evaluation mode.
    num_timesteps : int
        Env steps it was trained.
    algo : str
        The algorithm's command-line name.
    """

    def __init__(self, policy: Any, num_timesteps: int = 0, algo: str = "") -> None:
        self.policy = policy
        self.algo = algo
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space
        self.num_timesteps = int(num_timesteps)

    def predict(
        self,
        observation: NDArray,
        state: Any = None,
        episode_start: NDArray | None = None,
        deterministic: bool = False,
    ) -> tuple[NDArray, Any]:
        """Return the policy's action(s) and state, as ``BaseAlgorithm.predict`` does."""
        return self.policy.predict(observation, state, episode_start, deterministic)


def _read_meta(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ParameterError(f"{str(path)!r} is not readable JSON: {_reason(exc)}") from None
    if not isinstance(meta, dict) or meta.get("format") != SAFE_FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else meta
        raise ParameterError(
            f"{str(path)!r} is not a policy description of format {SAFE_FORMAT} (got {got!r})"
        )
    for key in ("algo", "policy"):
        if not isinstance(meta.get(key), str):
            raise ParameterError(f"{str(path)!r}: {key!r} must be a name, got {meta.get(key)!r}")
    if not isinstance(meta.get("policy_kwargs"), dict):
        raise ParameterError(f"{str(path)!r}: 'policy_kwargs' must be a mapping")
    return meta


def _read_weights(path: Path, model_zip: bool, device: str) -> dict[str, Any]:
    # A state dict from policy.pt, or from the policy.pth entry of an SB3 zip;
    # weights_only: tensors and containers, never an object.
    import torch

    try:
        if model_zip:
            with zipfile.ZipFile(path) as archive:
                buffer = io.BytesIO(archive.read("policy.pth"))
            state = torch.load(buffer, map_location=device, weights_only=True)
        else:
            state = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # torch's, zipfile's and pickle's refusals of a bad file
        raise ParameterError(
            f"{str(path)!r} holds no readable policy weights (truncated, corrupt or not only "
            f"weights: {_reason(exc)})"
        ) from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ParameterError(f"{str(path)!r} holds no policy state dict (name -> tensor)")
    return state


def load_safe_model(
    run_dir: str | Path, weights: str | Path | None = None, *, device: str = "cpu"
) -> SafeModel:
    """Rebuild a run's policy from ``policy.json`` and its weights; nothing is unpickled.

    The policy class is the algorithm's own (its SB3 policy name, e.g.
    ``MlpPolicy``), built with the recorded keyword arguments and spaces as
    SB3 builds it, then given the saved state dict. Building it does not
    change torch's global random state.

    Parameters
    ----------
    run_dir : str or Path
        The run folder (its ``policy.json``).
    weights : str or Path, optional
        The weights: ``policy.pt`` (default), or an SB3 ``.zip`` of the same
        run (``best/best_model.zip``, a checkpoint) whose ``policy.pth`` entry
        is read the same way.
    device : str, optional
        Torch device.

    Returns
    -------
    SafeModel
        The policy.

    Raises
    ------
    ParameterError
        One line naming the file that is missing, unreadable or does not
        fit (an unknown algorithm or policy, weights of another shape).
    """
    import torch

    from train.training.algos import POLICIES, algo_class
    from train.training.algos import policy_class as resolve_policy

    run_dir = Path(run_dir)
    meta_path = run_dir / POLICY_META_FILE
    if not meta_path.is_file():
        raise ParameterError(f"{str(meta_path)!r} does not exist")
    meta = _read_meta(meta_path)
    where = str(meta_path)
    cls = algo_class(meta["algo"])
    aliases = getattr(cls, "policy_aliases", {})
    policy_class = aliases.get(meta["policy"])
    if policy_class is None and meta["policy"] in POLICIES:  # irs-train's own, allow-listed
        policy_class = resolve_policy(meta["policy"])
    if policy_class is None:
        raise ParameterError(
            f"{where!r}: {meta['algo']} has no policy {meta['policy']!r}; "
            f"it has {sorted([*aliases, *POLICIES])}"
        )
    try:
        kwargs = _decode(meta["policy_kwargs"], where)
    except ValueError as exc:  # a bad marker: not a number, not a torch class
        raise ParameterError(f"{where!r} holds unreadable policy_kwargs: {_reason(exc)}") from None
    obs_space = _decode_space(meta.get("observation_space"), where, "observation_space")
    action_space = _decode_space(meta.get("action_space"), where, "action_space")
    path = run_dir / POLICY_WEIGHTS_FILE if weights is None else Path(weights)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    state = _read_weights(path, path.suffix == ".zip", device)
    try:
        with torch.random.fork_rng(devices=[]):  # the initial weights are replaced anyway
            policy = policy_class(obs_space, action_space, lambda _: 0.0, **kwargs)
        policy = policy.to(device)
    except (TypeError, ValueError, AssertionError) as exc:  # ParameterError is a ValueError
        raise ParameterError(
            f"{where!r} does not describe a {policy_class.__name__}: {_reason(exc)}"
        ) from None
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise ParameterError(
            f"{str(path)!r} holds weights that do not fit the policy {where!r} describes: "
            f"{_reason(exc)}"
        ) from None
    policy.set_training_mode(False)
    steps = meta.get("num_timesteps", 0)
    steps = steps if isinstance(steps, int) and not isinstance(steps, bool) else 0
    return SafeModel(policy, steps, meta["algo"])
