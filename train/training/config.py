"""The configuration of one ``irs-train`` run (``TrainConfig``): its fields checked on construction.

The names inside ``env_kwargs`` and ``hyperparams`` are checked against the env and the
algorithm before a run starts (:func:`train.training.preflight.check_training`, which
builds one env), not here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from irs_gym.validation import ParameterError, check_choice, check_positive, check_positive_int
from train.common.cli import MAX_THREADS, check_count
from train.evaluation.protocol import TRAINING_SEED_LIMIT, get_maneuver
from train.training.algos import algo_class
from train.training.envs import check_env_id
from train.training.vec_env import VEC_KINDS

__all__ = ["EVAL_SEED_OFFSET", "TrainConfig", "available_device", "check_device"]

EVAL_SEED_OFFSET = 1_000_003
"""The evaluation env's seed is the training seed plus this."""


@dataclass(frozen=True)
class TrainConfig:
    """Everything one ``irs-train`` run is made from.

    Parameters
    ----------
    algo : str
        ``"ppo"``, ``"sac"``, ``"td3"``, ``"a2c"`` or ``"recurrentppo"``.
    env_id : str
        IRS env id.
    timesteps : int or None
        Training budget [env steps]; None: the hyperparameter file's ``n_timesteps``.
    seed : int
        Seed of the model, the envs (env ``i`` gets ``seed + i``) and the
        evaluation env (``seed + 1000003``).
    n_envs : int or None
        Number of envs; None: the file's ``n_envs``.
    vec : str
        ``"native"``, ``"subproc"`` or ``"dummy"`` (see :mod:`train.training.vec_env`).
    env_kwargs : dict
        Env options on top of the file's ``env_kwargs``.
    hyperparams : dict
        Hyperparameter overrides (same syntax as the file).
    hyperparams_file : str or None
        Another YAML file instead of the shipped ``<algo>.yml``.
    residual : str or None
        Base controller of a residual policy (see :mod:`train.training.residual`).
    residual_scale : float
        Correction per unit action of a residual policy [-].
    eval_maneuver : str or None
        Maneuver (:data:`train.evaluation.protocol.MANEUVERS`) of the evaluation callback,
        on the training env's options otherwise; None: no evaluation callback.
    eval_freq : int
        Evaluate every this many env steps (0: never).
    eval_episodes : int
        Episodes per evaluation (the same seeds every time).
    checkpoint_freq : int
        Save a checkpoint every this many env steps (0: never).
    out : str or None
        Run folder; None: ``<runs_dir>/<env>__<algo>__<seed>__<time>``.
    runs_dir : str
        Parent of default run folders.
    torch_threads : int
        ``torch.set_num_threads`` (1: one thread per process).
    device : str
        Torch device (``"cpu"``, ``"cuda"``, ``"auto"``).
    progress_bar : bool
        Show SB3's progress bar.
    tensorboard : bool
        Write TensorBoard events.
    verbose : int
        SB3 verbosity.
    """

    algo: str = "ppo"
    env_id: str = "IRS/YawTracking-v1"
    timesteps: int | None = None
    seed: int = 0
    n_envs: int | None = None
    vec: str = "native"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    hyperparams_file: str | None = None
    residual: str | None = None
    residual_scale: float = 0.3  # train.training.residual.DEFAULT_RESIDUAL_SCALE
    eval_maneuver: str | None = "sine"
    eval_freq: int = 25_000
    eval_episodes: int = 4
    checkpoint_freq: int = 100_000
    out: str | None = None
    runs_dir: str = "runs"
    torch_threads: int = 1
    device: str = "cpu"
    progress_bar: bool = True
    tensorboard: bool = True
    verbose: int = 0

    def __post_init__(self) -> None:
        algo_class(self.algo)
        check_env_id(self.env_id)
        check_choice(self.vec, "vec", VEC_KINDS)
        for name in ("timesteps", "n_envs"):
            value = getattr(self, name)
            if value is not None:
                check_positive_int(value, name)
        for name in ("eval_freq", "checkpoint_freq"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ParameterError(f"{name} must be an int >= 0 [env steps], got {value!r}")
        check_positive_int(self.eval_episodes, "eval_episodes")
        for name in ("progress_bar", "tensorboard"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if isinstance(self.verbose, bool) or not isinstance(self.verbose, int) or self.verbose < 0:
            raise ParameterError(f"verbose must be an int >= 0 (SB3's), got {self.verbose!r}")
        check_count(self.torch_threads, "torch_threads", high=MAX_THREADS)
        seed = self.seed
        is_int = isinstance(seed, int) and not isinstance(seed, bool)
        if not is_int or not 0 <= seed < TRAINING_SEED_LIMIT:
            raise ParameterError(
                f"seed must be an int in [0, {TRAINING_SEED_LIMIT}) (the evaluation cars use "
                f"the seeds above), got {seed!r}"
            )
        if self.eval_maneuver is not None:
            get_maneuver(self.eval_maneuver)
        check_positive(self.residual_scale, "residual_scale")
        if self.residual is not None:
            import baselines

            if self.residual not in baselines.list_policies():
                raise ParameterError(
                    f"unknown residual base policy {self.residual!r}; "
                    f"baselines: {baselines.list_policies()}"
                )
        check_device(self.device)

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a dict."""
        return dataclasses.asdict(self)


def check_device(device: str, name: str = "device") -> str:
    """Return ``device`` if torch (or SB3, for ``"auto"``) knows it, else raise.

    Parameters
    ----------
    device : str
        ``"cpu"``, ``"cuda"``, ``"cuda:1"``, ``"mps"``, ``"auto"``...
    name : str, optional
        Used in the message.

    Returns
    -------
    str
        The device.

    Raises
    ------
    ParameterError
        For anything ``torch.device`` does not parse.
    """
    import torch

    if not isinstance(device, str):
        raise ParameterError(f"{name} must be a torch device name, got {device!r}")
    if device == "auto":
        return device
    try:
        torch.device(device)
    except (RuntimeError, ValueError):
        raise ParameterError(
            f"{name} {device!r} is not a torch device (e.g. cpu, cuda, cuda:0, auto)"
        ) from None
    return device


def available_device(device: str, name: str = "device") -> str:
    """Return the torch device to load onto: ``device`` checked, ``"auto"`` resolved as SB3 does.

    Parameters
    ----------
    device : str
        As :func:`check_device` takes it.
    name : str, optional
        Used in the message.

    Returns
    -------
    str
        ``device``, or for ``"auto"`` SB3's choice (``"cuda"`` if there is one, else ``"cpu"``).

    Raises
    ------
    ParameterError
        For a name torch does not know, or a CUDA device on a machine without
        CUDA (SB3 would load onto the CPU instead, without a word).
    """
    import torch

    check_device(device, name)
    if device == "auto":
        from stable_baselines3.common.utils import get_device

        return str(get_device("auto"))
    if torch.device(device).type == "cuda" and not torch.cuda.is_available():
        raise ParameterError(
            f"{name} {device!r}: this machine has no CUDA device torch can use "
            "(torch.cuda.is_available() is False); use cpu or auto"
        )
    return device
