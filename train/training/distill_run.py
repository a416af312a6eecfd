"""The student's run folder, as irs-train writes one (:func:`.distill_run.write_student_run`).

A PPO ``MlpPolicy`` on the student's env: ``model.zip`` and ``vecnormalize.pkl``,
the files that load with no code run
(:func:`train.training.policy_files.write_safe_files`), ``config.yaml`` (its env
options without ``privileged``, the teacher, the on-policy action error per
iteration), :data:`PROGRESS_FILE` and ``versions.json``.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import os
import socket
from pathlib import Path
from typing import Any

from train.common.files import write_json
from train.common.versions import versions
from train.training.distill_config import DistillConfig
from train.training.policy_files import write_safe_files
from train.training.runs import MODEL_FILE, VECNORMALIZE_FILE, VERSIONS_FILE, write_run_config
from train.training.teacher import Teacher

__all__ = ["PROGRESS_FILE", "write_student_run"]

PROGRESS_FILE = "distill.csv"
"""Per-iteration record of a distillation (steps, on-policy action error, loss)."""


def write_student_run(
    out: Path,
    config: DistillConfig,
    teacher: Teacher,
    student: Any,
    normalizer: Any,
    student_kwargs: dict[str, Any],
    history: list[dict[str, Any]],
    errors: tuple[float, float],
    steps: int,
    wall: float,
    started: _dt.datetime,
) -> None:
    """Write the student's run folder, as irs-train writes one (see the module docs).

    Parameters
    ----------
    out : Path
        The run folder (created if missing).
    config : DistillConfig
        The distillation.
    teacher : Teacher
        The teacher.
    student : PPO
        The student model.
    normalizer : VecNormalize
        Its observation statistics (set to not training here).
    student_kwargs : dict
        The student's env options.
    history : list of dict
        Per-iteration record (``iteration``, ``timesteps``, ``action_rmse``, ``loss``).
    errors : tuple of float
        On-policy action RMSE before and after training [-].
    steps : int
        Student rollout steps taken [env steps].
    wall : float
        Wall time of the distillation [s].
    started : datetime
        When it started.
    """
    from train.training.config import TrainConfig

    out.mkdir(parents=True, exist_ok=True)
    normalizer.training = False
    student.save(str(out / MODEL_FILE))
    normalizer.save(str(out / VECNORMALIZE_FILE))
    write_safe_files(student, normalizer, out)  # what evaluation loads with no unpickling
    with (out / PROGRESS_FILE).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(history[0]))
        writer.writeheader()
        writer.writerows(history)
    train_config = TrainConfig(
        algo="ppo",
        env_id=teacher.env_id,
        timesteps=steps,
        seed=config.seed,
        n_envs=config.n_envs,
        env_kwargs=student_kwargs,
        eval_maneuver=None,
        eval_freq=0,
        checkpoint_freq=0,
        out=str(out),
        torch_threads=config.torch_threads,
        progress_bar=False,
        tensorboard=False,
    )
    record = {
        "irs_train": train_config.to_dict(),
        "resolved": {
            "timesteps": steps,
            "n_envs": config.n_envs,
            "run_dir": str(out),
            "num_timesteps": steps,
        },
        "hyperparams": {"policy": "MlpPolicy", "n_envs": config.n_envs, "normalize": True},
        "env_id": teacher.env_id,
        "env_kwargs": student_kwargs,
        "normalize": {"norm_obs": True, "norm_reward": False},
        "distill": {
            **dataclasses.asdict(config),
            "teacher": str(Path(config.teacher).resolve()),
            "teacher_env_kwargs": teacher.env_kwargs,
            "method": "DAgger (the student's rollouts labelled with the teacher's "
            "deterministic action; first iteration the teacher's)",
            "action_rmse_per_iteration": [h["action_rmse"] for h in history],
            "initial_action_rmse": errors[0],
            "final_action_rmse": errors[1],
        },
        "sessions": [
            {
                "session": 0,
                "status": "finished",
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": started.isoformat(timespec="seconds"),
                "seed": config.seed,
                "start_timesteps": 0,
                "end_timesteps": steps,
                "wall_s": round(wall, 2),
            }
        ],
    }
    write_run_config(out, record)
    write_json(out / VERSIONS_FILE, versions())
