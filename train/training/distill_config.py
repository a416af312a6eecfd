"""The settings of a teacher-student distillation (:func:`train.training.distill.distill`)."""

from __future__ import annotations

from dataclasses import dataclass

from irs_gym.validation import ParameterError, check_positive, check_positive_int
from train.evaluation.protocol import TRAINING_SEED_LIMIT

__all__ = ["DEFAULT_HISTORY", "DistillConfig"]

DEFAULT_HISTORY = 64
"""Student's observation history [control periods]: 0.64 s at the 10 ms period."""


@dataclass(frozen=True)
class DistillConfig:
    """A distillation run.

    Parameters
    ----------
    teacher : str
        The teacher's run folder (trained with ``privileged=True``).
    out : str
        The student's run folder (must not hold a run).
    timesteps : int
        Student rollout budget [env steps], all iterations together.
    history : int
        Student's observation history [control periods] (at least the teacher's).
    n_envs : int
        Native envs of the rollouts.
    rollout_steps : int
        Steps per env per DAgger iteration.
    gradient_steps : int
        Regression minibatches per iteration, each drawn uniformly from the
        dataset (a fixed cost per iteration, as the dataset grows).
    batch_size : int
        Regression minibatch [samples].
    dataset_size : int
        Pairs kept (the newest) [samples]: about 0.4 GB of float32 at history 64.
    learning_rate : float
        Adam step size of the regression.
    net_arch : tuple of int
        Hidden layers of the student's policy network.
    seed : int
        Seed of the envs and the student's initialization (below the test cars' seeds).
    torch_threads : int
        ``torch.set_num_threads``.
    progress_bar : bool
        Show a tqdm bar of the rollout steps and the on-policy action error.
    """

    teacher: str
    out: str
    timesteps: int = 2_000_000
    history: int = DEFAULT_HISTORY
    n_envs: int = 256
    rollout_steps: int = 64
    gradient_steps: int = 64
    batch_size: int = 4096
    dataset_size: int = 500_000
    learning_rate: float = 1e-3
    net_arch: tuple[int, ...] = (256, 256)
    seed: int = 0
    torch_threads: int = 1
    progress_bar: bool = False

    def __post_init__(self) -> None:
        for name in (
            "timesteps", "history", "n_envs", "rollout_steps", "gradient_steps", "batch_size",
            "dataset_size", "torch_threads",
        ):  # fmt: skip
            check_positive_int(getattr(self, name), name)
        check_positive(self.learning_rate, "learning_rate")
        if not self.net_arch or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.net_arch
        ):
            raise ParameterError(f"net_arch must be ints >= 1, got {self.net_arch!r}")
        seed = self.seed
        is_int = isinstance(seed, int) and not isinstance(seed, bool)
        if not is_int or not 0 <= seed < TRAINING_SEED_LIMIT:
            raise ParameterError(
                f"seed must be an int in [0, {TRAINING_SEED_LIMIT}) (the evaluation cars use the "
                f"seeds above), got {seed!r}"
            )
