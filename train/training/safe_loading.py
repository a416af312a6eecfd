"""A run's policy and statistics read back from the files that load with no code run.

:func:`load_safe_model` rebuilds the policy from ``policy.json`` and
``policy.pt``, :func:`load_safe_normalizer` the ``VecNormalize`` statistics from
``vecnormalize.npz`` (the files :func:`train.training.policy_files.write_safe_files`
writes; their layout is in :mod:`train.training.policy_files`). Nothing is
unpickled: the weights are read with ``torch.load(..., weights_only=True)``, the
statistics with ``allow_pickle=False``. The rebuilt policy is the algorithm's own
policy class with the same weights, so it acts as SB3's full load does, to the bit.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import ParameterError
from train.common.errors import one_line
from train.training.policy_files import POLICY_META_FILE, POLICY_WEIGHTS_FILE, SAFE_FORMAT
from train.training.policy_json import decode_space, decode_value

__all__ = [
    "SafeDictNormalizer",
    "SafeModel",
    "SafeNormalizer",
    "load_safe_model",
    "load_safe_normalizer",
]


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
            f"{one_line(exc)})"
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
        raise ParameterError(f"{str(path)!r} is not readable JSON: {one_line(exc)}") from None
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
            f"weights: {one_line(exc)})"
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
        fit (an unknown algorithm or policy, weights of another shape), or
        the device (:func:`~train.training.config.available_device`).
    """
    import torch

    from train.training.algos import POLICIES, algo_class
    from train.training.algos import policy_class as resolve_policy
    from train.training.config import available_device

    device = available_device(device)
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
        kwargs = decode_value(meta["policy_kwargs"], where)
    except ValueError as exc:  # a bad marker: not a number, not a torch class
        raise ParameterError(f"{where!r} holds unreadable policy_kwargs: {one_line(exc)}") from None
    obs_space = decode_space(meta.get("observation_space"), where, "observation_space")
    action_space = decode_space(meta.get("action_space"), where, "action_space")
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
            f"{where!r} does not describe a {policy_class.__name__}: {one_line(exc)}"
        ) from None
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise ParameterError(
            f"{str(path)!r} holds weights that do not fit the policy {where!r} describes: "
            f"{one_line(exc)}"
        ) from None
    policy.set_training_mode(False)
    steps = meta.get("num_timesteps", 0)
    steps = steps if isinstance(steps, int) and not isinstance(steps, bool) else 0
    return SafeModel(policy, steps, meta["algo"])
