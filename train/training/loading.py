"""Loading a run's files back, each checked: the model, its statistics, a resume point.

A file that cannot be read (truncated, garbage, not what its name says) is
one :class:`~irs_gym.validation.ParameterError` line naming the file and what
is wrong, never a traceback from deep inside SB3, ``zipfile`` or ``pickle``.

:func:`resume_point` picks where a resume starts: the newest of ``model.zip``
and the checkpoints that loads (with its ``VecNormalize`` statistics when the
run normalizes). A corrupt newest file, e.g. a checkpoint a kill cut short,
falls back to the previous good one; with none the resume is refused before
any file is touched.

Loading runs no code from the folder
------------------------------------
SB3's own files are pickles: ``vecnormalize.pkl`` is one, and ``model.zip``
holds cloudpickled entries (the spaces, the schedules). Unpickling a file
runs whatever code it names, so a run folder from elsewhere could run code
on load. Every save therefore also writes three files that hold only data
(:func:`write_safe_files`):

======================  ==========================================================
``policy.pt``           the policy's weights (a torch state dict, read back with
                        ``torch.load(..., weights_only=True)``)
``policy.json``         what rebuilds the policy around them: the algorithm, the
                        SB3 policy name and its keyword arguments, the
                        observation and action spaces, the step count
``vecnormalize.npz``    the ``VecNormalize`` statistics as plain arrays (read with
                        ``allow_pickle=False``), when the run normalizes
======================  ==========================================================

:func:`load_safe_model` and :func:`load_safe_normalizer` read them back:
evaluation (:func:`train.evaluation.learned.load_run`) loads a run from them,
with the run's ``config.yaml`` (YAML, read safely), and unpickles nothing.
A folder without them (written before they existed), and ``irs-train
--resume`` (which needs SB3's full load, optimizer and all), fall back to
SB3's pickles after a one-line warning that the folder must be trusted
(:func:`trust_warning`).
"""

from __future__ import annotations

import io
import json
import math
import pickle
import re
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.validation import ParameterError
from train.common.files import atomic_replace, atomic_write_text
from train.training.runs import CHECKPOINTS_DIR, MODEL_FILE, VECNORMALIZE_FILE

__all__ = [
    "POLICY_META_FILE",
    "POLICY_WEIGHTS_FILE",
    "SAFE_NORMALIZER_FILE",
    "ResumePoint",
    "SafeModel",
    "SafeNormalizer",
    "has_safe_files",
    "load_model",
    "load_normalizer",
    "load_safe_model",
    "load_safe_normalizer",
    "model_timesteps",
    "resume_point",
    "trust_warning",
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

_CHECKPOINT = re.compile(r"model_(\d+)_steps\.zip")


def _reason(exc: BaseException) -> str:
    text = str(exc).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


def load_model(algo_class: type[Any], path: str | Path, *, device: str = "cpu") -> Any:
    """Load an SB3 model file, or say in one line which file is unreadable and why.

    Parameters
    ----------
    algo_class : type
        The SB3 (or sb3-contrib) algorithm class.
    path : str or Path
        The ``.zip`` file.
    device : str, optional
        Torch device.

    Returns
    -------
    BaseAlgorithm
        The model (no env attached).

    Raises
    ------
    ParameterError
        If the file is missing, truncated or corrupt.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    try:
        return algo_class.load(str(path), device=device)
    except Exception as exc:  # any failure to read the file means the file is bad
        raise ParameterError(
            f"{str(path)!r} is not a loadable {algo_class.__name__} model (truncated or corrupt: "
            f"{_reason(exc)})"
        ) from None


def load_normalizer(path: str | Path, observation_shape: tuple[int, ...] | None = None) -> Any:
    """Load ``VecNormalize`` statistics (frozen), or say which file is unreadable and why.

    This unpickles the file: only for folders the user trusts (see the module docs).

    Parameters
    ----------
    path : str or Path
        The ``.pkl`` file.
    observation_shape : tuple of int, optional
        The observation shape the statistics must have (the model's).

    Returns
    -------
    stable_baselines3.common.vec_env.VecNormalize
        The statistics, ``training`` off (no env attached).

    Raises
    ------
    ParameterError
        If the file is missing, truncated, corrupt or holds something else.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    try:
        with path.open("rb") as handle:
            normalizer = pickle.load(handle)
    except Exception as exc:  # unpickling a bad file fails in many ways
        raise ParameterError(
            f"{str(path)!r} holds no readable VecNormalize statistics (truncated or corrupt: "
            f"{_reason(exc)})"
        ) from None
    if not isinstance(normalizer, VecNormalize):
        raise ParameterError(
            f"{str(path)!r} holds a {type(normalizer).__name__}, not VecNormalize statistics"
        )
    shape = getattr(getattr(normalizer, "observation_space", None), "shape", None)
    if observation_shape is not None and shape != tuple(observation_shape):
        raise ParameterError(
            f"{str(path)!r} holds statistics of observations of shape {shape}, the model reads "
            f"{tuple(observation_shape)}: it belongs to another run"
        )
    normalizer.training = False
    return normalizer


def model_timesteps(path: str | Path) -> int | None:
    """Return the step count saved in an SB3 model file, or None if it cannot be read.

    Parameters
    ----------
    path : str or Path
        The ``.zip`` file.

    Returns
    -------
    int or None
        ``num_timesteps`` from the file's ``data`` entry.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            value = json.loads(archive.read("data").decode()).get("num_timesteps")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return int(value) if isinstance(value, int) and not isinstance(value, bool) else None


@dataclass(frozen=True)
class ResumePoint:
    """Where a resume starts.

    Attributes
    ----------
    model : Path
        ``model.zip`` or a checkpoint.
    normalizer : Path or None
        Its ``VecNormalize`` statistics (None when the run does not normalize).
    timesteps : int or None
        The model's step count.
    skipped : tuple of str
        Why each newer file could not be used (one line each, naming it).
    """

    model: Path
    normalizer: Path | None
    timesteps: int | None
    skipped: tuple[str, ...] = ()


def _candidates(run_dir: Path) -> list[tuple[int, int, Path, Path]]:
    # (steps, preference, model, statistics), newest first; model.zip before
    # a checkpoint of the same step count.
    out = []
    final = run_dir / MODEL_FILE
    if final.is_file():
        steps = model_timesteps(final)
        out.append((-1 if steps is None else steps, 1, final, run_dir / VECNORMALIZE_FILE))
    folder = run_dir / CHECKPOINTS_DIR
    for path in folder.glob("model_*_steps.zip") if folder.is_dir() else ():
        match = _CHECKPOINT.fullmatch(path.name)
        if match:
            stats = folder / f"model_vecnormalize_{match.group(1)}_steps.pkl"
            out.append((int(match.group(1)), 0, path, stats))
    return sorted(out, key=lambda c: (c[0], c[1]), reverse=True)


def resume_point(
    run_dir: str | Path, algo_class: type[Any], *, normalize: bool, device: str = "cpu"
) -> ResumePoint:
    """Pick the newest model of a run that loads (see the module docs).

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    algo_class : type
        The run's algorithm class.
    normalize : bool
        The run normalizes: a model counts only with its statistics.
    device : str, optional
        Torch device for the check.

    Returns
    -------
    ResumePoint
        The model to resume from.

    Raises
    ------
    ParameterError
        If neither ``model.zip`` nor any checkpoint loads (every reason named).
    """
    run_dir = Path(run_dir)
    candidates = _candidates(run_dir)
    if not candidates:
        raise ParameterError(f"cannot resume {str(run_dir)!r}: no {MODEL_FILE} and no checkpoint")
    skipped: list[str] = []
    for steps, _, model, stats in candidates:
        try:
            loaded = load_model(algo_class, model, device=device)
            if normalize:
                if not stats.is_file():
                    raise ParameterError(
                        f"{str(model)!r} has no VecNormalize statistics ({stats.name} is missing)"
                    )
                load_normalizer(stats, loaded.observation_space.shape)
        except ParameterError as exc:
            skipped.append(str(exc))
            continue
        return ResumePoint(
            model=model,
            normalizer=stats if normalize else None,
            timesteps=None if steps < 0 else steps,
            skipped=tuple(skipped),
        )
    raise ParameterError(
        f"cannot resume {str(run_dir)!r}: none of its {len(skipped)} model file(s) loads "
        f"({MODEL_FILE}, {CHECKPOINTS_DIR}/); the newest: {skipped[0]}"
    )


# ------------------------------------------------------- files with no code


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


def _encode_space(space: Any) -> dict[str, Any]:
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


def _decode_space(data: Any, where: str, name: str) -> Any:
    from gymnasium import spaces

    try:
        if data["type"] != "Box" or data["dtype"] not in ("float32", "float64"):
            raise ValueError(f"type {data['type']!r} of dtype {data['dtype']!r}")
        shape = tuple(int(n) for n in data["shape"])
        low = np.asarray([_decode(x, where) for x in data["low"]], np.float64).reshape(shape)
        high = np.asarray([_decode(x, where) for x in data["high"]], np.float64).reshape(shape)
        return spaces.Box(
            low.astype(data["dtype"]), high.astype(data["dtype"]), dtype=data["dtype"]
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(
            f"{where!r} holds no readable {name} (a Box space): {_reason(exc)}"
        ) from None


def _algo_name(model: Any) -> str | None:
    from train.training.algos import ALGOS

    return next((name for name, cls in ALGOS.items() if type(model) is cls), None)


def _policy_meta(model: Any, normalizes: bool) -> dict[str, Any] | None:
    # What policy.json holds, or None when plain data cannot describe the policy.
    import torch
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    algo = _algo_name(model)
    aliases = getattr(model, "policy_aliases", {})
    alias = next((k for k, v in aliases.items() if v is model.policy_class), None)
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
        class in its keyword arguments, a space other than a Box); such a
        run loads only through SB3's pickles.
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
        obs, ret = venv.obs_rms, venv.ret_rms
        if not hasattr(obs, "mean"):  # a Dict space's statistics: no plain-array form here
            (run_dir / POLICY_META_FILE).unlink(missing_ok=True)
            return False
        arrays = {
            "obs_mean": np.asarray(obs.mean, np.float64),
            "obs_var": np.asarray(obs.var, np.float64),
            "obs_count": np.float64(obs.count),
            "ret_mean": np.asarray(ret.mean, np.float64),
            "ret_var": np.asarray(ret.var, np.float64),
            "ret_count": np.float64(ret.count),
            "clip_obs": np.float64(venv.clip_obs),
            "clip_reward": np.float64(venv.clip_reward),
            "gamma": np.float64(venv.gamma),
            "epsilon": np.float64(venv.epsilon),
            "norm_obs": np.bool_(venv.norm_obs),
            "norm_reward": np.bool_(venv.norm_reward),
        }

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


def trust_warning(run_dir: str | Path, why: str, prog: str | None = None) -> None:
    """Print the one-line warning that a run folder is about to be unpickled.

    Parameters
    ----------
    run_dir : str or Path
        The run folder.
    why : str
        Why its pickles are loaded (e.g. ``"it has no policy.json"``).
    prog : str, optional
        Program name the line starts with (default none: ``warning: ...``).
    """
    print(
        f"{prog + ': ' if prog else ''}warning: loading {str(run_dir)!r} with SB3's pickles "
        f"({why}); unpickling runs any code the files hold: load only run folders you trust",
        file=sys.stderr,
    )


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


def load_safe_normalizer(
    path: str | Path, observation_shape: tuple[int, ...] | None = None
) -> SafeNormalizer:
    """Read ``vecnormalize.npz`` (no pickle), or say in one line which file is bad and why.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file.
    observation_shape : tuple of int, optional
        The observation shape the statistics must have (the policy's).

    Returns
    -------
    SafeNormalizer
        The statistics.

    Raises
    ------
    ParameterError
        If the file is missing, unreadable, lacks an array, holds a non-finite
        or negative variance, or is for another observation shape.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"{str(path)!r} does not exist")
    try:
        with path.open("rb") as handle, np.load(handle, allow_pickle=False) as data:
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
    if mean.shape != var.shape or not (np.all(np.isfinite(mean)) and np.all(var >= 0)):
        raise ParameterError(
            f"{str(path)!r} holds no usable normalization statistics (a mean of shape "
            f"{mean.shape}, a variance of shape {var.shape}, each finite, the variance >= 0)"
        )
    if observation_shape is not None and mean.shape != tuple(observation_shape):
        raise ParameterError(
            f"{str(path)!r} holds statistics of observations of shape {mean.shape}, the policy "
            f"reads {tuple(observation_shape)}: it belongs to another run"
        )
    return SafeNormalizer(mean, var, clip_obs, epsilon, norm_obs)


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

    from train.training.algos import algo_class

    run_dir = Path(run_dir)
    meta_path = run_dir / POLICY_META_FILE
    if not meta_path.is_file():
        raise ParameterError(f"{str(meta_path)!r} does not exist")
    meta = _read_meta(meta_path)
    where = str(meta_path)
    cls = algo_class(meta["algo"])
    policy_class = getattr(cls, "policy_aliases", {}).get(meta["policy"])
    if policy_class is None:
        raise ParameterError(
            f"{where!r}: {meta['algo']} has no policy {meta['policy']!r}; "
            f"it has {sorted(getattr(cls, 'policy_aliases', {}))}"
        )
    kwargs = _decode(meta["policy_kwargs"], where)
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
    except (TypeError, ValueError, AssertionError) as exc:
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
