"""Reading a sweep spec: the file, the command line's quick edits, the checks against the project.

:func:`load_spec` reads a spec (a path, a mapping or a
:class:`~train.sweep.spec.SweepSpec`), applies the quick edits
(:func:`~train.sweep.spec.apply_overrides`) and validates it
(:func:`validate_spec`): every mistake raises
:class:`~irs_gym.validation.ParameterError` with one line, before any cell runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from irs_gym.validation import ParameterError
from train.common.files import load_yaml
from train.sweep.spec import PAPER_SPEC, AlgorithmEntry, SweepSpec, apply_overrides, parse_spec

__all__ = ["load_spec", "validate_spec"]


def _check_algorithm(spec: SweepSpec, entry: AlgorithmEntry) -> tuple[Any, str | None]:
    # The entry's resolved hyperparameters, or (None, a note) when an optional
    # entry is dropped; raises for a bad entry.
    from train.training.algos import algo_class
    from train.training.hyperparams import load_hyperparams, resolve_hyperparams

    if entry.algo == "distill":
        return _check_student(entry), None
    try:
        algo_class(entry.algo)
    except ParameterError as exc:
        if entry.optional and entry.algo == "recurrentppo":
            return None, f"algorithm {entry.name!r} dropped: {exc}"
        raise ParameterError(f"algorithms.{entry.name}: {exc}") from None
    raw = load_hyperparams(entry.algo, spec.env_id, entry.hyperparams_file)
    return resolve_hyperparams(raw, n_actions=1, overrides=entry.hyperparams), None


def _check_student(entry: AlgorithmEntry) -> Any:
    # A distilled student: its hyperparams are DistillConfig fields; its env
    # options and hyperparameter file are its teacher's.
    from train.training.distill_config import DistillConfig

    where = f"algorithms.{entry.name}"
    for key in ("hyperparams_file", "env_kwargs"):
        if getattr(entry, key):
            raise ParameterError(f"{where}.{key}: a distilled student takes its teacher's")
    fields = {f.name for f in dataclasses.fields(DistillConfig)}
    unknown = sorted(set(entry.hyperparams) - (fields - {"teacher", "out", "seed", "timesteps"}))
    if unknown:
        raise ParameterError(
            f"{where}.hyperparams: unknown distillation setting(s) {unknown}; allowed: "
            f"{sorted(fields - {'teacher', 'out', 'seed', 'timesteps'})}"
        )
    try:
        return DistillConfig(teacher="-", out="-", **entry.hyperparams)
    except (TypeError, ParameterError) as exc:
        raise ParameterError(f"{where}.hyperparams: {exc}") from None


def _check_teachers(algorithms: tuple[AlgorithmEntry, ...]) -> None:
    # Every student's teacher is another entry of the spec, itself no student.
    by_name = {a.name: a for a in algorithms}
    for entry in algorithms:
        if entry.teacher is None:
            continue
        teacher = by_name.get(entry.teacher)
        if teacher is None or teacher.algo == "distill":
            raise ParameterError(
                f"algorithms.{entry.name}.teacher must name another (non-distill) entry of the "
                f"spec, got {entry.teacher!r}; entries: {sorted(by_name)}"
            )


def validate_spec(spec: SweepSpec) -> SweepSpec:
    """Check a spec against the project (algorithms, env, env options, baselines).

    Parameters
    ----------
    spec : SweepSpec
        The spec.

    Returns
    -------
    SweepSpec
        The spec, optional algorithms that are not installed dropped (``notes`` says so).

    Raises
    ------
    ParameterError
        One line naming the first problem: an empty grid, an unknown
        algorithm, env id, baseline, maneuver, plant condition, env option or
        hyperparameter file, a bad ``train`` setting.
    """
    import baselines
    from train.training.envs import check_env_id

    check_env_id(spec.env_id)
    known = baselines.list_policies()
    for name in spec.baselines:
        if name not in known:
            raise ParameterError(f"unknown baseline {name!r}; baselines: {known}")
    if len(set(spec.baselines)) != len(spec.baselines):
        raise ParameterError(f"baselines has repeated names: {list(spec.baselines)}")
    notes = list(spec.notes)
    kept = []
    for entry in spec.algorithms:
        hp, note = _check_algorithm(spec, entry)
        if note is None:
            kept.append((entry, hp))
        else:
            notes.append(note)
    algorithms = tuple(entry for entry, _ in kept)
    if spec.algorithms and not algorithms:
        raise ParameterError("empty grid: no algorithm of the spec is available; " + notes[-1])
    if not algorithms and not spec.baselines:
        raise ParameterError("empty grid: the spec has no algorithms and no baselines")
    if algorithms and not spec.seeds:
        raise ParameterError("empty grid: seeds is empty (give training seeds)")
    if algorithms and not spec.training_conditions:
        raise ParameterError("empty grid: training_conditions is empty (give at least one)")
    names = [a.name for a in algorithms]
    if len(set(names)) != len(names):
        raise ParameterError(f"algorithm names must be unique, got {names}")
    _check_teachers(algorithms)
    _check_runs(spec, [(entry, hp) for entry, hp in kept if entry.algo != "distill"])
    _check_evaluation(spec)
    return dataclasses.replace(spec, algorithms=algorithms, notes=tuple(notes))


def _check_runs(spec: SweepSpec, kept: list[tuple[AlgorithmEntry, Any]]) -> None:
    # Every training run of the grid: its budget, its irs-train settings, and
    # (once per entry and condition) everything irs-train checks before it
    # trains (train.training.preflight.check_training: hyperparameter names,
    # env options, wrappers, normalize, the number of envs).
    from train.training.config import TrainConfig
    from train.training.preflight import check_training

    for entry, hp in kept:
        timesteps = entry.timesteps or spec.timesteps or hp.n_timesteps
        if timesteps is None:
            raise ParameterError(
                f"algorithms.{entry.name}: no timesteps in the spec and no n_timesteps in its "
                "hyperparameter file"
            )
        for cond, cond_kwargs in spec.training_conditions.items():
            env_kwargs = {**hp.env_kwargs, **entry.env_kwargs, **cond_kwargs}
            where = f"algorithms.{entry.name} x training_conditions.{cond}"
            try:
                config = TrainConfig(
                    algo=entry.algo,
                    env_id=spec.env_id,
                    timesteps=timesteps,
                    seed=spec.seeds[0],
                    env_kwargs=env_kwargs,
                    residual=entry.residual,
                    residual_scale=entry.residual_scale,
                    hyperparams=entry.hyperparams,
                    hyperparams_file=entry.hyperparams_file,
                    **spec.train,
                )
            except (TypeError, ParameterError) as exc:
                raise ParameterError(f"algorithms.{entry.name}: {exc}") from None
            try:
                check_training(config)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"{where}: {str(exc).splitlines()[0]}") from None


def _check_evaluation(spec: SweepSpec) -> None:
    # Every speed of the evaluation grid in an env of each maneuver (the env
    # bounds the speed), and the frequency score's speeds.
    from train.evaluation.protocol import get_condition, get_maneuver
    from train.training.envs import make_env

    settings = spec.evaluation
    speeds = set(settings.speeds)
    for name in settings.conditions:
        speeds.update(get_condition(name).speeds_of(settings.speeds))
    builds = {
        (get_maneuver(m).env_id, m, float(u)) for m in settings.maneuvers for u in sorted(speeds)
    }
    if settings.frequency:  # the frequency score runs on the yaw-tracking env
        builds |= {("IRS/YawTracking-v1", None, float(u)) for u in settings.frequency_speeds}
    for env_id, maneuver, speed in sorted(builds, key=repr):
        kwargs = {} if maneuver is None else dict(get_maneuver(maneuver).env_kwargs)
        try:
            make_env(env_id, {**kwargs, "speed": speed}).close()
        except (TypeError, ValueError) as exc:
            what = "evaluation.frequency_speeds" if maneuver is None else "evaluation.speeds"
            raise ParameterError(f"{what}: {speed:g} m/s: {str(exc).splitlines()[0]}") from None


def load_spec(
    spec: str | Path | Mapping[str, Any] | SweepSpec | None = None, **overrides: Any
) -> SweepSpec:
    """Read a sweep spec, apply quick edits and validate it.

    Parameters
    ----------
    spec : str, Path, mapping or SweepSpec, optional
        A YAML file, its content, or a spec; default :data:`PAPER_SPEC`.
    **overrides
        Keyword arguments of :func:`apply_overrides`.

    Returns
    -------
    SweepSpec
        The validated spec.

    Raises
    ------
    ParameterError
        For a missing or invalid file or any problem :func:`validate_spec` finds.
    """
    if spec is None:
        spec = PAPER_SPEC
    if isinstance(spec, SweepSpec):
        parsed = spec
    elif isinstance(spec, Mapping):
        parsed = parse_spec(spec)
    else:
        path = Path(spec).expanduser()
        if not path.is_file():
            raise ParameterError(f"sweep spec {str(path)!r} does not exist")
        try:
            data = load_yaml(path.read_text())
        except yaml.YAMLError as exc:
            first = str(exc).splitlines()[0]
            raise ParameterError(f"sweep spec {str(path)!r} is not valid YAML: {first}") from None
        parsed = parse_spec(data if data is not None else {}, source=path)
    return validate_spec(apply_overrides(parsed, **overrides))
