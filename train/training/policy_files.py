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

:func:`train.training.safe_loading.load_safe_model` and
:func:`~train.training.safe_loading.load_safe_normalizer` read them back:
evaluation (:func:`train.evaluation.learned.load_run`) loads a run from them,
with the run's ``config.yaml`` (YAML, read safely), and unpickles nothing.
The rebuilt policy is the algorithm's own policy class with the same
weights, so it acts as SB3's full load does, to the bit. A folder without
these files, and ``irs-train --resume`` (which needs SB3's full load,
optimizer and all), use :mod:`train.training.loading` after its one-line
warning that the folder must be trusted.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from train.common.files import atomic_replace, atomic_write_text
from train.training.policy_json import Unencodable, encode_space, encode_value

__all__ = [
    "POLICY_META_FILE",
    "POLICY_WEIGHTS_FILE",
    "SAFE_FORMAT",
    "SAFE_NORMALIZER_FILE",
    "has_safe_files",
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
            "policy_kwargs": encode_value(kwargs),
            "observation_space": encode_space(model.observation_space),
            "action_space": encode_space(model.action_space),
        }
    except Unencodable:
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
