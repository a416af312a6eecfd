"""Teachers and students on the validation cars: is the student, or its teacher, the limit?

A teacher of the teacher-student contender (``ppo_teacher.yml``: its policy
sees the episode's true car) is refused by ``irs-eval``, since no testbed
controller observes the car. This study scores it anyway, on the validation
cars (seeds from :data:`~train.evaluation.protocol.VALIDATION_CAR_SEED`,
never the test cars), beside any other controllers given (students, baselines,
``dac_oracle``), on the same cells: the ``as_built`` condition, the sine and
the lane change at a few speeds. It prints each controller's interquartile
mean NRMSE [%] over those runs (``scipy.stats.trim_mean`` of a quarter at
each end, the benchmark's IQM).

Usage::

    python benchmarks/teacher_validation.py --teachers runs/teacher_s0 \\
        --others student=runs/student_s0 robust_dac dac_oracle [--cars 10]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import trim_mean

from train.evaluation.grid import run_cell
from train.evaluation.policies import PolicySource, resolve_policies
from train.evaluation.protocol import VALIDATION_CAR_SEED
from train.evaluation.rollout import episode_metrics
from train.training.teacher import history_prefix_index, load_teacher

MANEUVERS = ("sine", "lane_change")
SPEEDS = (2.0, 3.0, 4.0)


class _TeacherPolicy:
    # A teacher as a controller of an evaluation env built with privileged=True.
    def __init__(self, teacher: Any, env: Any) -> None:
        self.teacher = teacher
        self.index = history_prefix_index(env.unwrapped.observation_layout, teacher.layout)

    def predict(self, obs: Any, state: Any, start: Any, deterministic: bool) -> tuple:
        seen = np.asarray(obs["observation"], np.float32)[:, self.index]
        return self.teacher.act(seen, np.asarray(obs["privileged"], np.float32)), None


def teacher_source(run_dir: str) -> PolicySource:
    """Return a teacher run as a :class:`PolicySource` of kind ``oracle`` (it reads the car)."""
    teacher = load_teacher(run_dir)
    options = {k: v for k, v in teacher.env_kwargs.items() if k in ("history", "privileged")}
    return PolicySource(
        f"teacher={run_dir}", "oracle", run_dir, options,
        make=lambda env: _TeacherPolicy(teacher, env),
    )  # fmt: skip


def validation_iqm(source: PolicySource, cars: int) -> float:
    """Return a controller's IQM NRMSE [-] over the study's cells on ``cars`` validation cars."""
    seeds = [VALIDATION_CAR_SEED + k for k in range(cars)]
    scores: list[float] = []
    for maneuver in MANEUVERS:
        for speed in SPEEDS:
            trajectory = run_cell(source, maneuver, "as_built", speed, seeds)
            scores += [float(row["nrmse"]) for row in episode_metrics(trajectory)]
    return float(trim_mean(scores, 0.25))


def main(argv: Sequence[str] | None = None) -> int:
    """Print each controller's validation IQM."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teachers", nargs="*", default=[], help="teacher run folders")
    parser.add_argument("--others", nargs="*", default=[], help="irs-eval policy specs")
    parser.add_argument("--cars", type=int, default=10, help="validation cars per cell")
    args = parser.parse_args(argv)
    sources = [teacher_source(t) for t in args.teachers] + resolve_policies(args.others)
    print(f"as_built, {' '.join(MANEUVERS)} at {SPEEDS} m/s, {args.cars} validation cars:")
    for source in sources:
        print(f"  {source.label:40s} IQM NRMSE {100 * validation_iqm(source, args.cars):.2f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
