r"""Teacher-student distillation (RMA, Kumar et al., RSS 2021): a student that identifies its car.

The teacher is a PPO run trained with the env's ``privileged`` option (its
observation is a ``Dict`` of the usual observation and the episode's true car
as factors of the nominal, ``train/hyperparams/ppo_teacher.yml``): it knows
the car it drives. The student sees only what a deployed controller sees, the
usual observation with a history long enough to identify the car
(:data:`~train.training.distill_config.DEFAULT_HISTORY` control periods: 0.64 s
at the 10 ms period, through an MLP), and is trained on-policy by DAgger (Ross
et al., AISTATS 2011):

1. roll out the student (the first iteration: the teacher) on the training
   distribution for ``n_envs x rollout_steps`` env steps;
2. label every visited observation with the teacher's deterministic action on
   the same step's privileged observation (one env gives both: the
   ``"observation"`` entry of the privileged env is the student's observation,
   the teacher's is its prefix of history
   :func:`~train.training.teacher.history_prefix_index`);
3. add the pairs to the dataset (the newest ``dataset_size``), regress the
   student's action mean on the teacher's action (mean squared error) for
   ``gradient_steps`` minibatches drawn from it, repeat.

The student is saved as a standard PPO run folder (``model.zip``: an SB3
``MlpPolicy`` on the student's observation; ``vecnormalize.pkl``: the
observation statistics of its rollouts; ``config.yaml``: its env options
without ``privileged``, the teacher, and the on-policy action error per
iteration, also in ``distill.csv``: :mod:`train.training.distill_run`), so
that ``irs-eval`` and the benchmark load it like any run
(:func:`train.evaluation.learned.load_run`). Only the student is evaluated;
the teacher needs the true car.

Command line (``python -m train.training.distill``)::

    irs-train --hyperparams-file train/hyperparams/ppo_teacher.yml --speed 2.0 4.5 \\
        --as-built --threads 2 --out runs/teacher
    python -m train.training.distill --teacher runs/teacher --out runs/student \\
        --timesteps 2000000
"""

from __future__ import annotations

import argparse
import datetime as _dt
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from irs_gym.validation import ParameterError
from train.evaluation.protocol import TRAINING_SEED_LIMIT
from train.training.distill_config import DistillConfig
from train.training.distill_run import write_student_run
from train.training.envs import make_env, make_native_vector_env
from train.training.runs import CONFIG_FILE, is_run_dir, read_run_config
from train.training.teacher import Teacher, history_prefix_index, load_teacher

__all__ = ["build_parser", "distill", "main", "on_policy_action_error"]


def _student_kwargs(teacher: Teacher, history: int) -> dict[str, Any]:
    if history < int(teacher.env_kwargs.get("history", 0)):
        raise ParameterError(
            f"history must be at least the teacher's ({teacher.env_kwargs.get('history')}), "
            f"got {history}"
        )
    kwargs = {k: v for k, v in teacher.env_kwargs.items() if k != "privileged"}
    kwargs["history"] = history
    return kwargs


def _make_student(env_id: str, env_kwargs: dict[str, Any], config: DistillConfig) -> Any:
    # An SB3 PPO model on the student's observation (its value head is unused)
    # and the VecNormalize that holds the student's observation statistics.
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from train.training.vec_env import make_vec_env

    venv = make_vec_env(env_id, 1, "native", env_kwargs, seed=config.seed)
    normalizer = VecNormalize(venv, training=True, norm_obs=True, norm_reward=False)
    arch = list(config.net_arch)
    student = PPO(
        "MlpPolicy",
        normalizer,
        seed=config.seed,
        device="cpu",
        policy_kwargs={
            "log_std_init": -2.0,
            "activation_fn": torch.nn.Tanh,
            "net_arch": {"pi": arch, "vf": [64, 64]},
        },
    )
    return student, normalizer


def _student_actions(student: Any, obs: NDArray) -> NDArray[np.float32]:
    action, _ = student.predict(obs, deterministic=True)
    return np.asarray(action, dtype=np.float32)


class _PairBuffer:
    """The newest ``size`` (observation, teacher action) pairs, kept in a ring."""

    def __init__(self, size: int, obs_dim: int, act_dim: int) -> None:
        self.inputs = np.zeros((size, obs_dim), dtype=np.float32)
        self.targets = np.zeros((size, act_dim), dtype=np.float32)
        self.filled = 0
        self._next = 0

    def add(self, inputs: NDArray[np.float32], targets: NDArray[np.float32]) -> None:
        size = len(self.inputs)
        inputs, targets = inputs[-size:], targets[-size:]
        index = (self._next + np.arange(len(inputs))) % size
        self.inputs[index] = inputs
        self.targets[index] = targets
        self._next = int((self._next + len(inputs)) % size)
        self.filled = min(size, self.filled + len(inputs))


def _regress(
    student: Any,
    normalizer: Any,
    optimizer: Any,
    data: _PairBuffer,
    config: DistillConfig,
    rng: np.random.Generator,
) -> float:
    # gradient_steps minibatches of the student's action mean regressed on the
    # teacher's action (MSE), drawn from the dataset; the mean loss.
    import torch

    policy = student.policy
    losses = []
    for _ in range(config.gradient_steps):
        idx = rng.integers(0, data.filled, size=min(config.batch_size, data.filled))
        x = torch.as_tensor(normalizer.normalize_obs(data.inputs[idx]).astype(np.float32))
        y = torch.as_tensor(data.targets[idx])
        mean = policy.get_distribution(x).distribution.mean
        loss = torch.mean((mean - y) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    return float(np.mean(losses))


def distill(config: DistillConfig) -> Path:
    """Distill a teacher into a student with memory by DAgger; write the student's run folder.

    Parameters
    ----------
    config : DistillConfig
        The run.

    Returns
    -------
    Path
        The student's run folder (loadable by :func:`train.evaluation.learned.load_run`).

    Raises
    ------
    ParameterError
        If the teacher is not a privileged run, or ``out`` already holds a run.
    """
    import torch

    out = Path(config.out)
    if is_run_dir(out) or (out / CONFIG_FILE).exists():
        raise ParameterError(f"{str(out)!r} already holds a run: choose another --out")
    torch.set_num_threads(config.torch_threads)
    teacher = load_teacher(config.teacher)
    env_id = teacher.env_id
    student_kwargs = _student_kwargs(teacher, config.history)
    probe = make_env(env_id, student_kwargs)
    student_layout = probe.unwrapped.observation_layout
    probe.close()
    teacher_index = history_prefix_index(student_layout, teacher.layout)
    student, normalizer = _make_student(env_id, student_kwargs, config)
    params = [
        *student.policy.mlp_extractor.policy_net.parameters(),
        *student.policy.action_net.parameters(),
    ]
    optimizer = torch.optim.Adam(params, lr=config.learning_rate)
    initial_error = on_policy_action_error(
        student, normalizer, teacher, teacher_index, env_id, student_kwargs, config
    )
    rng = np.random.default_rng(config.seed)
    envs = make_native_vector_env(
        env_id, config.n_envs, {**student_kwargs, "privileged": True}, same_step=True
    )
    obs, _ = envs.reset(seed=[config.seed + i for i in range(config.n_envs)])
    data = _PairBuffer(
        config.dataset_size,
        envs.single_observation_space["observation"].shape[0],
        envs.single_action_space.shape[0],
    )
    history: list[dict[str, Any]] = []
    started = _dt.datetime.now()
    t0 = time.perf_counter()
    steps = 0
    iteration = 0
    bar = tqdm(total=config.timesteps, unit="step", desc="distill", disable=not config.progress_bar)
    while steps < config.timesteps:
        raw, labels, errors = [], [], []
        for _ in range(config.rollout_steps):
            seen = np.asarray(obs["observation"], dtype=np.float32)
            label = teacher.act(seen[:, teacher_index], np.asarray(obs["privileged"]))
            normalizer.obs_rms.update(seen)
            if iteration == 0:  # DAgger's first iteration follows the expert
                action = label
            else:
                action = _student_actions(student, normalizer.normalize_obs(seen))
                errors.append(action - label)
            raw.append(seen)
            labels.append(label)
            obs, *_ = envs.step(action)
        steps += config.rollout_steps * config.n_envs
        data.add(np.concatenate(raw), np.concatenate(labels))
        loss = _regress(student, normalizer, optimizer, data, config, rng)
        error = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
        history.append(
            {"iteration": iteration, "timesteps": steps, "action_rmse": error, "loss": loss}
        )
        iteration += 1
        bar.update(config.rollout_steps * config.n_envs)
        bar.set_postfix(action_rmse=f"{error:.4f}", loss=f"{loss:.2e}")
    bar.close()
    envs.close()
    final_error = on_policy_action_error(
        student, normalizer, teacher, teacher_index, env_id, student_kwargs, config
    )
    wall = time.perf_counter() - t0
    errors = (initial_error, final_error)
    write_student_run(out, config, teacher, student, normalizer, student_kwargs, history, errors,
                      steps, wall, started)  # fmt: skip
    return out


def on_policy_action_error(
    student: Any,
    normalizer: Any,
    teacher: Teacher,
    teacher_index: NDArray[np.intp],
    env_id: str,
    student_kwargs: dict[str, Any],
    config: DistillConfig,
    steps: int = 200,
) -> float:
    """RMS of student minus teacher action on the student's own rollouts (fresh seeds) [-].

    Parameters
    ----------
    student : PPO
        The student model.
    normalizer : VecNormalize
        Its observation statistics.
    teacher : Teacher
        The teacher.
    teacher_index : ndarray of int
        The teacher's observation within the student's.
    env_id : str
        The env.
    student_kwargs : dict
        The student's env options.
    config : DistillConfig
        The run (its ``n_envs`` and ``seed``).
    steps : int, optional
        Steps per env.

    Returns
    -------
    float
        The RMS action difference [-] (normalized command).
    """
    envs = make_native_vector_env(
        env_id, config.n_envs, {**student_kwargs, "privileged": True}, same_step=True
    )
    # Seeds apart from the training rollouts' (still training seeds, not test cars).
    base = config.seed + TRAINING_SEED_LIMIT // 2
    obs, _ = envs.reset(seed=[base + i for i in range(config.n_envs)])
    squared = []
    for _ in range(steps):
        seen = np.asarray(obs["observation"], dtype=np.float32)
        label = teacher.act(seen[:, teacher_index], np.asarray(obs["privileged"]))
        action = _student_actions(student, normalizer.normalize_obs(seen))
        squared.append(np.square(action - label))
        obs, *_ = envs.step(action)
    envs.close()
    return float(np.sqrt(np.mean(squared)))


def build_parser() -> argparse.ArgumentParser:
    """Build the parser of ``python -m train.training.distill``."""
    d = DistillConfig("", "")
    p = argparse.ArgumentParser(
        prog="python -m train.training.distill",
        description="Distill a privileged teacher run into a student with observation history "
        "(DAgger); the student is a standard run folder for irs-eval.",
    )
    p.add_argument("--teacher", required=True, help="teacher run folder (privileged=True)")
    p.add_argument("--out", required=True, help="student run folder")
    p.add_argument("--timesteps", type=int, default=d.timesteps, help="student rollout steps")
    p.add_argument("--history", type=int, default=d.history, help="student history [periods]")
    p.add_argument("--n-envs", type=int, default=d.n_envs, help="native envs of the rollouts")
    p.add_argument("--rollout-steps", type=int, default=d.rollout_steps, help="steps per env")
    p.add_argument(
        "--gradient-steps",
        type=int,
        default=d.gradient_steps,
        help="regression minibatches per iteration",
    )
    p.add_argument("--seed", type=int, default=d.seed, help="seed (default 0)")
    p.add_argument("--threads", type=int, default=d.torch_threads, help="torch threads")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv``; return the exit status (2 for bad arguments)."""
    args = build_parser().parse_args(argv)
    try:
        config = DistillConfig(
            teacher=args.teacher,
            out=args.out,
            timesteps=args.timesteps,
            history=args.history,
            n_envs=args.n_envs,
            rollout_steps=args.rollout_steps,
            gradient_steps=args.gradient_steps,
            seed=args.seed,
            torch_threads=args.threads,
            progress_bar=not args.no_progress,
        )
        out = distill(config)
    except ParameterError as exc:
        print(f"distill: error: {exc}", file=sys.stderr)
        return 2
    record = read_run_config(out)["distill"]
    print(
        f"distill: student {out} (on-policy action RMSE against the teacher "
        f"{record['initial_action_rmse']:.4f} untrained, {record['final_action_rmse']:.4f} now)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
