"""Sweep specs of ``irs-sweep``: the YAML file, its validation and the quick-edit overrides.

A spec is a YAML mapping (``train/sweep/specs/paper.yml`` is the shipped one)::

    name: paper                         # names the default output folder
    env_id: IRS/YawTracking-v1          # training env
    seeds: [0, 1, 2]                    # training seeds
    timesteps: null                     # env steps per run (null: each file's n_timesteps)
    algorithms:                         # name -> irs-train settings of that entry
      ppo: {algo: ppo}
      ppo_residual: {algo: ppo, residual: dac}
    training_conditions:                # name -> env options of the training env
      fixed_speed: {speed: 3.0}
      speed_randomization: {speed: [2.0, 4.5]}
    baselines: [dac, p]                 # scripted controllers evaluated beside them
    evaluation: {speeds: [3.0, 3.5], maneuvers: [sine], conditions: [nominal], seeds: 3}
    train: {eval_freq: 0}               # other irs-train settings of every run
    resources:                          # what one cell asks the scheduler for
      train: {num_cpus: 1, num_gpus: 0}
      eval: {num_cpus: 1}
    max_retries: 2                      # extra attempts of a cell that raises

Keys of an ``algorithms`` entry: ``algo`` (``ppo``, ``sac``, ``td3``, ``a2c``,
``recurrentppo``, ``distill``; default the entry's name), ``residual``, ``residual_scale``,
``hyperparams`` (overrides), ``hyperparams_file``, ``env_kwargs`` (on top of the file's),
``timesteps``, ``resources`` (``num_cpus``, ``num_gpus``: this entry's training cells),
``optional`` (drop the entry with a note when its algorithm is not installed, e.g.
``recurrentppo`` without sb3-contrib), ``teacher`` (``algo: distill`` only: the entry whose
run of the same condition and seed the student is distilled from,
:mod:`train.training.distill`; the student's training cell waits for that run's; its
``hyperparams`` are :class:`~train.training.distill_config.DistillConfig` fields),
``evaluate`` (default true; false: the entry's runs are trained, never evaluated, e.g. a
teacher that needs the true car)::

    algorithms:
      ppo_teacher: {algo: ppo, hyperparams_file: ppo_teacher.yml, evaluate: false}
      ppo_student: {algo: distill, teacher: ppo_teacher}

``evaluation`` takes the fields of :class:`train.evaluation.grid.EvalSettings`;
``train`` the :class:`train.training.config.TrainConfig` fields the sweep does not set itself
(``n_envs``, ``vec``, ``eval_maneuver``, ``eval_freq``, ``eval_episodes``, ``checkpoint_freq``,
``tensorboard``, ``verbose``).

:func:`~train.sweep.load.load_spec` reads and validates a spec (a path, a
mapping or a :class:`SweepSpec`) and applies the quick edits of the command
line (:func:`apply_overrides`); every mistake (unknown key, algorithm, env id,
baseline, maneuver, env option; an empty grid) raises
:class:`~irs_gym.validation.ParameterError` with one line, before any cell runs.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError, check_positive_int
from train.evaluation.protocol import TRAINING_SEED_LIMIT

__all__ = [
    "MAX_CELL_RESOURCES",
    "PAPER_SPEC",
    "SPEC_KEYS",
    "AlgorithmEntry",
    "Resources",
    "SweepSpec",
    "apply_overrides",
    "parse_spec",
]

PAPER_SPEC = Path(__file__).resolve().parent / "specs" / "paper.yml"
"""The shipped paper-style benchmark spec."""

SPEC_KEYS = (
    "name",
    "env_id",
    "seeds",
    "timesteps",
    "algorithms",
    "training_conditions",
    "baselines",
    "evaluation",
    "train",
    "resources",
    "max_retries",
)
"""Top-level keys of a spec file."""

_ALGORITHM_KEYS = (
    "algo",
    "residual",
    "residual_scale",
    "hyperparams",
    "hyperparams_file",
    "env_kwargs",
    "timesteps",
    "resources",
    "optional",
    "teacher",
    "evaluate",
)
_TRAIN_KEYS = (
    "n_envs",
    "vec",
    "eval_maneuver",
    "eval_freq",
    "eval_episodes",
    "checkpoint_freq",
    "tensorboard",
    "verbose",
)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")

MAX_CELL_RESOURCES = 4096
"""Most CPUs (or GPUs) one cell may ask for."""


@dataclass(frozen=True)
class Resources:
    """What one cell asks the scheduler for.

    Parameters
    ----------
    num_cpus : float
        CPU cores [-] (Ray's ``num_cpus``; also the cell's torch threads, at
        least 1), in ``[0, MAX_CELL_RESOURCES]``.
    num_gpus : float
        GPUs [-] (Ray's ``num_gpus``, fractions share a GPU); a cell that asks
        for one trains on ``cuda`` when the cluster has GPUs, else on the CPU.
    """

    num_cpus: float = 1.0
    num_gpus: float = 0.0

    def __post_init__(self) -> None:
        for name in ("num_cpus", "num_gpus"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not 0 <= value <= MAX_CELL_RESOURCES  # (NaN fails too)
            ):
                raise ParameterError(
                    f"resources {name} must be a number in [0, {MAX_CELL_RESOURCES}], got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        if self.num_cpus == 0 and self.num_gpus == 0:
            raise ParameterError("resources must ask for num_cpus > 0 or num_gpus > 0")

    @property
    def threads(self) -> int:
        """Torch threads of a cell: ``num_cpus`` rounded down, at least 1."""
        return max(1, int(self.num_cpus))


@dataclass(frozen=True)
class AlgorithmEntry:
    """One algorithm of the sweep (one training run per condition and seed).

    Parameters
    ----------
    name : str
        Entry name (labels, run folders, the report's group).
    algo : str
        ``irs-train`` algorithm.
    residual : str or None
        Base controller of a residual policy.
    residual_scale : float
        Correction per unit action of a residual policy [-].
    hyperparams : dict
        Hyperparameter overrides.
    hyperparams_file : str or None
        Another hyperparameter file (absolute, or relative to the spec file).
    env_kwargs : dict
        Env options of this entry's runs (under the training condition's).
    timesteps : int or None
        Budget of this entry's runs [env steps]; None: the spec's.
    resources : Resources or None
        Resources of this entry's training cells; None: the spec's.
    optional : bool
        Drop the entry (with a note) when its algorithm is not installed.
    teacher : str or None
        ``algo="distill"``: the entry whose run (same condition and seed) is
        the student's teacher.
    evaluate : bool
        Evaluate the entry's runs (False: trained only, e.g. a teacher).
    """

    name: str
    algo: str
    residual: str | None = None
    residual_scale: float = 0.3
    hyperparams: dict[str, Any] = field(default_factory=dict)
    hyperparams_file: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    timesteps: int | None = None
    resources: Resources | None = None
    optional: bool = False
    teacher: str | None = None
    evaluate: bool = True


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: training runs x conditions x seeds, and the evaluation grid.

    Parameters
    ----------
    name : str
        Name (default output folder ``runs/sweeps/<name>``).
    env_id : str
        Training env.
    seeds : tuple of int
        Training seeds.
    timesteps : int or None
        Budget per run [env steps]; None: the hyperparameter file's.
    algorithms : tuple of AlgorithmEntry
        The algorithms.
    training_conditions : dict
        Condition name -> env options of the training env.
    baselines : tuple of str
        Scripted controllers (:func:`baselines.list_policies`).
    evaluation : EvalSettings
        The evaluation grid of every policy.
    train : dict
        Other :class:`~train.training.config.TrainConfig` fields of every run.
    train_resources, eval_resources : Resources
        Resources of a training cell and of an evaluation cell.
    max_retries : int
        Extra attempts of a cell that raises (per invocation).
    source : str or None
        The file it was read from.
    notes : tuple of str
        What validation changed (optional algorithms dropped).
    """

    name: str
    env_id: str
    seeds: tuple[int, ...]
    timesteps: int | None
    algorithms: tuple[AlgorithmEntry, ...]
    training_conditions: dict[str, dict[str, Any]]
    baselines: tuple[str, ...]
    evaluation: Any
    train: dict[str, Any] = field(default_factory=dict)
    train_resources: Resources = field(default_factory=Resources)
    eval_resources: Resources = field(default_factory=Resources)
    max_retries: int = 2
    source: str | None = None
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """Return the spec as a YAML-ready mapping.

        It is the format :func:`~train.sweep.load.load_spec` reads.
        """
        from train.common.files import yaml_safe

        def entry(a: AlgorithmEntry) -> dict[str, Any]:
            out: dict[str, Any] = {"algo": a.algo}
            defaults = AlgorithmEntry(a.name, a.algo)
            for f in dataclasses.fields(a):
                if f.name in ("name", "algo"):
                    continue
                value = getattr(a, f.name)
                if value != getattr(defaults, f.name):
                    out[f.name] = dataclasses.asdict(value) if f.name == "resources" else value
            return out

        evaluation = dataclasses.asdict(self.evaluation)
        return yaml_safe(
            {
                "name": self.name,
                "env_id": self.env_id,
                "seeds": list(self.seeds),
                "timesteps": self.timesteps,
                "algorithms": {a.name: entry(a) for a in self.algorithms},
                "training_conditions": self.training_conditions,
                "baselines": list(self.baselines),
                "evaluation": evaluation,
                "train": self.train,
                "resources": {
                    "train": dataclasses.asdict(self.train_resources),
                    "eval": dataclasses.asdict(self.eval_resources),
                },
                "max_retries": self.max_retries,
            }
        )


# ----------------------------------------------------------------- parsing


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise ParameterError(f"{where} must be a mapping with string keys, got {value!r}")
    return dict(value)


def _check_keys(data: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ParameterError(f"unknown key(s) {unknown} in {where}; allowed: {list(allowed)}")


def _check_name(name: Any, where: str) -> str:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ParameterError(
            f"{where} name {name!r} must be letters, digits, '_', '.', '-' (starting with a "
            "letter or digit)"
        )
    return name


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list | tuple):
        raise ParameterError(f"{where} must be a list of ints >= 0, got {value!r}")
    out = []
    for s in value:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < TRAINING_SEED_LIMIT:
            raise ParameterError(f"{where} must be ints in [0, {TRAINING_SEED_LIMIT}), got {s!r}")
        out.append(s)
    if len(set(out)) != len(out):
        raise ParameterError(f"{where} has repeated seeds: {out}")
    return tuple(out)


def _timesteps(value: Any, where: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return check_positive_int(value, where)


def _env_kwargs(value: Any, where: str) -> dict[str, Any]:
    from train.training.env_options import env_kwargs_from_mapping

    return env_kwargs_from_mapping(_mapping(value, where), name=where)


def _resources(value: Any, where: str, default: Resources | None = None) -> Resources:
    data = _mapping(value, where)
    _check_keys(data, ("num_cpus", "num_gpus"), where)
    base = dataclasses.asdict(default or Resources())
    return Resources(**{**base, **data})


def _algorithm(name: str, value: Any, base_dir: Path | None) -> AlgorithmEntry:
    _check_name(name, "algorithm")
    where = f"algorithms.{name}"
    data = _mapping(value, where)
    _check_keys(data, _ALGORITHM_KEYS, where)
    hp_file = data.get("hyperparams_file")
    if hp_file is not None:
        path = Path(str(hp_file)).expanduser()
        if not path.is_absolute() and base_dir is not None and (base_dir / path).is_file():
            path = base_dir / path  # next to the spec, else as given (cwd, then the shipped files)
        hp_file = str(path.resolve()) if path.is_file() else str(path)
    scale = data.get("residual_scale", 0.3)
    if isinstance(scale, bool) or not isinstance(scale, int | float) or scale <= 0:
        raise ParameterError(f"{where}.residual_scale must be a number > 0, got {scale!r}")
    optional = data.get("optional", False)
    if not isinstance(optional, bool):
        raise ParameterError(f"{where}.optional must be true or false, got {optional!r}")
    evaluate = data.get("evaluate", True)
    if not isinstance(evaluate, bool):
        raise ParameterError(f"{where}.evaluate must be true or false, got {evaluate!r}")
    algo = str(data.get("algo", name))
    teacher = data.get("teacher")
    if (algo == "distill") != (teacher is not None):
        raise ParameterError(
            f"{where}: algo distill and teacher go together (a student names the entry it is "
            f"distilled from), got algo {algo!r} and teacher {teacher!r}"
        )
    if teacher is not None and data.get("residual") is not None:
        raise ParameterError(f"{where}: a distilled student cannot be a residual policy")
    return AlgorithmEntry(
        name=name,
        algo=algo,
        teacher=None if teacher is None else _check_name(teacher, f"{where}.teacher"),
        evaluate=evaluate,
        residual=data.get("residual"),
        residual_scale=float(scale),
        hyperparams=_mapping(data.get("hyperparams"), f"{where}.hyperparams"),
        hyperparams_file=hp_file,
        env_kwargs=_env_kwargs(data.get("env_kwargs"), f"{where}.env_kwargs"),
        timesteps=_timesteps(data.get("timesteps"), f"{where}.timesteps"),
        resources=None
        if data.get("resources") is None
        else _resources(data["resources"], f"{where}.resources"),
        optional=optional,
    )


def _evaluation(value: Any) -> Any:
    from train.evaluation.grid import EvalSettings  # (lazy: it imports the envs)

    data, names = _mapping(value, "evaluation"), [f.name for f in dataclasses.fields(EvalSettings)]
    _check_keys(data, names, "evaluation")
    for key in ("speeds", "maneuvers", "conditions", "trace_speeds", "frequency_speeds"):
        if key in data:
            items = data[key]
            if isinstance(items, str | int | float) and not isinstance(items, bool):
                items = [items]  # one value for a list of one
            if not isinstance(items, list | tuple):
                raise ParameterError(f"evaluation.{key} must be a list, got {items!r}")
            data[key] = tuple(items)
    try:  # a message that starts with a field's name names it as the spec writes it
        return EvalSettings(**data)
    except ParameterError as exc:
        sep = "." if re.split(r"[ :.\[]", str(exc))[0] in names else ": "
        raise ParameterError(f"evaluation{sep}{exc}") from None


def parse_spec(data: Mapping[str, Any], source: str | Path | None = None) -> SweepSpec:
    """Build a :class:`SweepSpec` from a mapping (no cross-checks).

    :func:`~train.sweep.load.validate_spec` cross-checks it.

    Parameters
    ----------
    data : mapping
        The spec's YAML content.
    source : str or Path, optional
        The file it came from (relative ``hyperparams_file`` paths are relative to it).

    Returns
    -------
    SweepSpec
        The spec.
    """
    data = _mapping(data, "a sweep spec")
    _check_keys(data, SPEC_KEYS, "the sweep spec")
    base_dir = Path(source).resolve().parent if source is not None else None
    algorithms = _mapping(data.get("algorithms"), "algorithms")
    conditions = _mapping(data.get("training_conditions"), "training_conditions")
    baselines_ = data.get("baselines") or []
    if isinstance(baselines_, str):
        baselines_ = [baselines_]
    if not isinstance(baselines_, list | tuple) or not all(isinstance(b, str) for b in baselines_):
        raise ParameterError(f"baselines must be a list of names, got {baselines_!r}")
    resources = _mapping(data.get("resources"), "resources")
    _check_keys(resources, ("train", "eval"), "resources")
    train = _mapping(data.get("train"), "train")
    _check_keys(train, _TRAIN_KEYS, "train")
    retries = data.get("max_retries", 2)
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ParameterError(f"max_retries must be an int >= 0, got {retries!r}")
    name = _check_name(data.get("name", Path(source).stem if source else "sweep"), "sweep")
    env_id = data.get("env_id", "IRS/YawTracking-v1")
    if not isinstance(env_id, str):
        raise ParameterError(f"env_id must be a string, got {env_id!r}")
    return SweepSpec(
        name=name,
        env_id=env_id,
        seeds=_seeds(data.get("seeds", [0]), "seeds"),
        timesteps=_timesteps(data.get("timesteps"), "timesteps"),
        algorithms=tuple(_algorithm(k, v, base_dir) for k, v in algorithms.items()),
        training_conditions={
            _check_name(k, "training condition"): _env_kwargs(v, f"training_conditions.{k}")
            for k, v in conditions.items()
        },
        baselines=tuple(baselines_),
        evaluation=_evaluation(data.get("evaluation")),
        train=train,
        train_resources=_resources(resources.get("train"), "resources.train"),
        eval_resources=_resources(resources.get("eval"), "resources.eval"),
        max_retries=retries,
        source=None if source is None else str(Path(source).resolve()),
    )


# ----------------------------------------------------------------- overrides


def _select_algorithms(spec: SweepSpec, names: Sequence[str]) -> tuple[AlgorithmEntry, ...]:
    from train.training.algos import ALGOS

    by_name = {a.name: a for a in spec.algorithms}
    out = []
    for name in names:
        if name in by_name:
            out.append(by_name[name])
        elif name in ALGOS or name == "recurrentppo":
            out.append(AlgorithmEntry(_check_name(name, "algorithm"), name))
        else:
            raise ParameterError(
                f"unknown algorithm {name!r}: neither an entry of the spec "
                f"({', '.join(by_name) or 'none'}) nor an algo ({', '.join(sorted(ALGOS))})"
            )
    return tuple(out)


def apply_overrides(
    spec: SweepSpec,
    *,
    algos: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
    timesteps: int | None = None,
    conditions: Sequence[str] | None = None,
    speeds: Sequence[float] | None = None,
    maneuvers: Sequence[str] | None = None,
    eval_conditions: Sequence[str] | None = None,
    eval_seeds: int | None = None,
    baselines: Sequence[str] | None = None,
    max_retries: int | None = None,
    num_cpus: float | None = None,
) -> SweepSpec:
    """Return the spec with the command line's quick edits (None: keep the spec's).

    Parameters
    ----------
    spec : SweepSpec
        The spec.
    algos : sequence of str, optional
        Algorithm entries to keep, by name; a name that is not an entry but
        an ``irs-train`` algorithm adds a plain entry.
    seeds : sequence of int, optional
        Training seeds.
    timesteps : int, optional
        Budget of every run [env steps] (entries' own budgets included).
    conditions : sequence of str, optional
        Training conditions to keep, by name.
    speeds : sequence of float, optional
        Evaluation speeds [m/s].
    maneuvers : sequence of str, optional
        Evaluation maneuvers.
    eval_conditions : sequence of str, optional
        Evaluation plant conditions.
    eval_seeds : int, optional
        Evaluation seeds per cell.
    baselines : sequence of str, optional
        Scripted controllers (empty: none).
    max_retries : int, optional
        Extra attempts of a failing cell.
    num_cpus : float, optional
        CPUs of every cell (training and evaluation).

    Returns
    -------
    SweepSpec
        The edited spec (not yet validated).
    """
    changes: dict[str, Any] = {}
    if algos is not None:
        changes["algorithms"] = _select_algorithms(spec, algos)
    if seeds is not None:
        changes["seeds"] = _seeds(list(seeds), "--seeds")
    if timesteps is not None:
        changes["timesteps"] = _timesteps(timesteps, "--timesteps")
        algorithms = changes.get("algorithms", spec.algorithms)
        changes["algorithms"] = tuple(dataclasses.replace(a, timesteps=None) for a in algorithms)
    if conditions is not None:
        unknown = [c for c in conditions if c not in spec.training_conditions]
        if unknown:
            raise ParameterError(
                f"unknown training condition(s) {unknown}; the spec has "
                f"{list(spec.training_conditions)}"
            )
        changes["training_conditions"] = {c: spec.training_conditions[c] for c in conditions}
    grid: dict[str, Any] = {}
    if speeds is not None:
        grid["speeds"] = tuple(speeds)
        grid["trace_speeds"] = tuple(u for u in spec.evaluation.trace_speeds if u in speeds)
    if maneuvers is not None:
        grid["maneuvers"] = tuple(maneuvers)
    if eval_conditions is not None:
        grid["conditions"] = tuple(eval_conditions)
    if eval_seeds is not None:
        grid["seeds"] = eval_seeds
    if grid:
        changes["evaluation"] = dataclasses.replace(spec.evaluation, **grid)
    if baselines is not None:
        changes["baselines"] = tuple(baselines)
    if max_retries is not None:
        if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
            raise ParameterError(f"--max-retries must be an int >= 0, got {max_retries!r}")
        changes["max_retries"] = max_retries
    if num_cpus is not None:
        changes["train_resources"] = dataclasses.replace(spec.train_resources, num_cpus=num_cpus)
        changes["eval_resources"] = dataclasses.replace(spec.eval_resources, num_cpus=num_cpus)
        algorithms = changes.get("algorithms", spec.algorithms)
        changes["algorithms"] = tuple(
            a
            if a.resources is None
            else dataclasses.replace(
                a, resources=dataclasses.replace(a.resources, num_cpus=num_cpus)
            )
            for a in algorithms
        )
    return dataclasses.replace(spec, **changes)
