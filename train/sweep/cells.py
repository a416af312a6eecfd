"""The cells of a sweep, and what one cell does where it runs.

:func:`expand_cells` turns a :class:`~train.sweep.spec.SweepSpec` into
cells, each naming the cells it needs (``Cell.depends``: the scheduler runs a
cell when they have finished, and skips it when one failed):

- ``train-<algorithm>-<condition>-s<seed>``: one ``irs-train`` run
  (:func:`train.training.session.run_training`), its run folder
  ``runs/<algorithm>-<condition>-s<seed>/`` in the output folder; a
  distilled student's (``algo: distill``, :func:`train.training.distill.distill`)
  needs its teacher's training cell of the same condition and seed;
- ``eval-<algorithm>-<condition>-s<seed>``: the evaluation grid of that run
  (:func:`train.evaluation.grid.evaluate_grid`); it needs the training cell
  (none for an entry with ``evaluate: false``, such as a teacher);
- ``eval-baseline-<name>``: the evaluation grid of a scripted controller.

``irs-bench`` builds its own cells of these kinds, and ``task`` cells for its
studies (:mod:`train.bench.run`).

A learned policy is labelled ``<algorithm>/<condition>/s<seed>`` in the
results; the report groups the seeds of ``<algorithm>/<condition>`` (mean and
95 % interval across training seeds).

:func:`execute_cell` runs one cell: in a Ray worker or in the sweep's own
process, the same code. It writes the attempt marker, the run folder (built
under ``runs/.partial/`` and renamed into place) and the cell's record
(:mod:`train.sweep.store`), and returns a small outcome; an exception becomes
an ``error`` outcome with the message, never a crash of the sweep.

Each cell has a fingerprint: a hash of everything its result depends on (the
resolved ``irs-train`` settings and hyperparameter entry; the evaluation grid
and, for a learned policy, its training cell's fingerprint; for a student,
its teacher's). A finished
cell whose fingerprint still matches is skipped when the sweep runs again;
a changed one runs again, and so do the cells that depend on it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

from train.common.errors import one_line
from train.sweep.spec import Resources, SweepSpec
from train.sweep.store import SweepStore, host, now

__all__ = [
    "Cell",
    "evaluation_settings",
    "execute_cell",
    "expand_cells",
    "fingerprint",
    "train_fingerprint",
]

TRAIN = "train"
EVAL = "eval"
TASK = "task"


@dataclass(frozen=True)
class Cell:
    """One unit of work of a sweep.

    Attributes
    ----------
    id : str
        Unique, filesystem-safe id (``train-ppo-fixed_speed-s0``).
    kind : str
        ``"train"``, ``"eval"`` or ``"task"`` (a study: ``payload`` names a
        function ``"module:name"`` and its keyword arguments; it is called
        with ``root=`` the output folder and returns a JSON-able dict).
    label : str
        Policy label (``ppo/fixed_speed/s0`` or the baseline's name).
    group : str or None
        Report group of a learned policy (``ppo/fixed_speed``).
    run : str or None
        Run folder name of a learned policy (under ``runs/``).
    payload : dict
        Training cell: :class:`~train.training.config.TrainConfig` fields (without
        ``out``, ``device``, threads, progress). Evaluation cell:
        ``settings`` (the grid) and ``baseline`` (name or None).
    depends : tuple of str
        Cells that must finish first.
    resources : Resources
        What it asks the scheduler for.
    fingerprint : str
        Hash of everything its result depends on.
    meta : dict
        Algorithm entry, condition and seed of a learned policy (for the report).
    """

    id: str
    kind: str
    label: str
    group: str | None
    run: str | None
    payload: dict[str, Any]
    depends: tuple[str, ...]
    resources: Resources
    fingerprint: str
    meta: dict[str, Any] = field(default_factory=dict)


def fingerprint(data: Any) -> str:
    """Short stable hash of a JSON-able value (16 hex digits of SHA-256)."""
    text = json.dumps(data, sort_keys=True, default=repr, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def evaluation_settings(data: dict[str, Any]) -> Any:
    """Rebuild :class:`~train.evaluation.grid.EvalSettings` from its ``dataclasses.asdict``."""
    from train.evaluation.grid import EvalSettings

    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    return EvalSettings(**values)


def _train_payload(spec: SweepSpec, entry: Any, condition: str, seed: int) -> dict[str, Any]:
    return {
        "algo": entry.algo,
        "env_id": spec.env_id,
        "timesteps": entry.timesteps or spec.timesteps,
        "seed": seed,
        "env_kwargs": {**entry.env_kwargs, **spec.training_conditions[condition]},
        "hyperparams": dict(entry.hyperparams),
        "hyperparams_file": entry.hyperparams_file,
        "residual": entry.residual,
        "residual_scale": entry.residual_scale,
        **spec.train,
    }


def _student_payload(spec: SweepSpec, entry: Any, seed: int, teacher_run: str) -> dict[str, Any]:
    # A distilled student: its teacher's run folder (under runs/), its budget
    # (None: DistillConfig's), seed and the other DistillConfig fields.
    return {
        "algo": "distill",
        "env_id": spec.env_id,
        "timesteps": entry.timesteps or spec.timesteps,
        "seed": seed,
        "teacher_run": teacher_run,
        "distill": dict(entry.hyperparams),
    }


def _hyperparams_entry(payload: dict[str, Any]) -> dict[str, Any]:
    from train.training.hyperparams import load_hyperparams

    return load_hyperparams(payload["algo"], payload["env_id"], payload["hyperparams_file"])


def train_fingerprint(payload: dict[str, Any]) -> str:
    """Fingerprint of an ``irs-train`` training cell: its settings and hyperparameter entry.

    Parameters
    ----------
    payload : dict
        The cell's :class:`~train.training.config.TrainConfig` fields.

    Returns
    -------
    str
        :func:`fingerprint` of the settings (``verbose`` and ``tensorboard``
        aside) and the file's entry as it is now.
    """
    skip = ("verbose", "tensorboard")
    return fingerprint(
        {
            "kind": TRAIN,
            "config": {k: v for k, v in payload.items() if k not in skip},
            "hyperparams_entry": _hyperparams_entry(payload),
        }
    )


def expand_cells(spec: SweepSpec) -> list[Cell]:
    """Expand a validated spec into its cells, in scheduling order.

    Parameters
    ----------
    spec : SweepSpec
        A spec from :func:`~train.sweep.load.load_spec`.

    Returns
    -------
    list of Cell
        Training cells (algorithm x condition x seed), the baselines'
        evaluation cells, then the learned policies' evaluation cells.
    """
    settings = dataclasses.asdict(spec.evaluation)
    entries: dict[str, dict[str, Any]] = {}
    fingerprints: dict[str, str] = {}  # run -> its training cell's fingerprint
    # Teachers first: a student's fingerprint holds its teacher's.
    order = sorted(spec.algorithms, key=lambda a: a.teacher is not None)
    runs: dict[tuple[str, str, int], Cell] = {}
    evals: dict[tuple[str, str, int], Cell] = {}
    for entry in order:
        for condition in spec.training_conditions:
            for seed in spec.seeds:
                run = f"{entry.name}-{condition}-s{seed}"
                depends: tuple[str, ...] = ()
                if entry.teacher is not None:
                    teacher_run = f"{entry.teacher}-{condition}-s{seed}"
                    payload = _student_payload(spec, entry, seed, teacher_run)
                    depends = (f"train-{teacher_run}",)
                    identity = {"teacher": fingerprints[teacher_run]}
                else:
                    payload = _train_payload(spec, entry, condition, seed)
                    key = f"{entry.algo}|{entry.hyperparams_file}"
                    if key not in entries:
                        entries[key] = _hyperparams_entry(payload)
                    identity = {"hyperparams_entry": entries[key]}
                skip = ("verbose", "tensorboard")
                train_fp = fingerprint(
                    {
                        "kind": TRAIN,
                        "config": {k: v for k, v in payload.items() if k not in skip},
                        **identity,
                    }
                )
                fingerprints[run] = train_fp
                meta = {"algorithm": entry.name, "condition": condition, "seed": seed}
                label = f"{entry.name}/{condition}/s{seed}"
                group = f"{entry.name}/{condition}"
                runs[(entry.name, condition, seed)] = Cell(
                    id=f"train-{run}",
                    kind=TRAIN,
                    label=label,
                    group=group,
                    run=run,
                    payload=payload,
                    depends=depends,
                    resources=entry.resources or spec.train_resources,
                    fingerprint=train_fp,
                    meta=meta,
                )
                if not entry.evaluate:
                    continue
                evals[(entry.name, condition, seed)] = Cell(
                    id=f"eval-{run}",
                    kind=EVAL,
                    label=label,
                    group=group,
                    run=run,
                    payload={"settings": settings, "baseline": None},
                    depends=(f"train-{run}",),
                    resources=spec.eval_resources,
                    fingerprint=fingerprint(
                        {"kind": EVAL, "settings": settings, "label": label, "run": train_fp}
                    ),
                    meta=meta,
                )
    # The cells in the spec's order of entries, conditions and seeds.
    keys = [(a.name, c, s) for a in spec.algorithms for c in spec.training_conditions
            for s in spec.seeds]  # fmt: skip
    train_cells = [runs[k] for k in keys]
    eval_cells = [evals[k] for k in keys if k in evals]
    baseline_cells = [
        Cell(
            id=f"eval-baseline-{name}",
            kind=EVAL,
            label=name,
            group=None,
            run=None,
            payload={"settings": settings, "baseline": name},
            depends=(),
            resources=spec.eval_resources,
            fingerprint=fingerprint({"kind": EVAL, "settings": settings, "baseline": name}),
        )
        for name in spec.baselines
    ]
    return train_cells + baseline_cells + eval_cells


# ---------------------------------------------------------------- running


def _set_threads(n: int) -> int:
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    return previous


def _run_distill(cell: Cell, store: SweepStore, partial: Any) -> None:
    # The student of a teacher-student cell, distilled from its teacher's
    # finished run folder (train.training.distill).
    from train.training.distill import distill
    from train.training.distill_config import DistillConfig

    payload = cell.payload
    budget = {} if payload["timesteps"] is None else {"timesteps": payload["timesteps"]}
    distill(
        DistillConfig(
            teacher=str(store.run_dir(payload["teacher_run"])),
            out=str(partial),
            seed=payload["seed"],
            torch_threads=cell.resources.threads,
            **budget,
            **payload["distill"],
        )
    )


def _run_train(cell: Cell, store: SweepStore, token: str, device: str) -> dict[str, Any]:
    import shutil

    from train.training.config import TrainConfig
    from train.training.runs import read_run_config, run_totals, write_run_config
    from train.training.session import run_training

    if cell.run is None:
        raise ValueError(f"training cell {cell.id!r} names no run folder")
    partial = store.partial_dir(cell.run, token)
    if partial.exists():
        shutil.rmtree(partial)
    try:
        if cell.payload["algo"] == "distill":
            _run_distill(cell, store, partial)
        else:
            config = TrainConfig(
                **cell.payload,
                out=str(partial),
                device=device,
                torch_threads=cell.resources.threads,
                progress_bar=False,
            )
            run_training(config)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    final = store.run_dir(cell.run)
    # The run folder records where it lives: point it at its final place.
    record = read_run_config(partial)
    record["irs_train"]["out"] = str(final)
    record["resolved"]["run_dir"] = str(final)
    write_run_config(partial, record)
    store.commit_run(partial, cell.run)
    run = read_run_config(final)
    timesteps, wall = run_totals(run)
    return {
        "label": cell.label,
        "group": cell.group,
        "algo": cell.payload["algo"],
        "algorithm": cell.meta.get("algorithm"),
        "condition": cell.meta.get("condition"),
        "seed": cell.payload["seed"],
        "residual": cell.payload.get("residual"),
        "teacher": cell.payload.get("teacher_run"),
        "env_kwargs": run.get("env_kwargs", {}),
        "run_dir": str(final),
        "timesteps": timesteps,
        "wall_s": wall,
        "device": device,
    }


def _run_eval(cell: Cell, store: SweepStore, device: str) -> dict[str, Any]:
    from train.common.files import yaml_safe
    from train.evaluation.grid import evaluate_grid
    from train.evaluation.policies import resolve_policies

    settings = evaluation_settings(cell.payload["settings"])
    if cell.payload["baseline"] is not None:
        item = str(cell.payload["baseline"])
    else:
        if cell.run is None:
            raise ValueError(f"evaluation cell {cell.id!r} names neither a baseline nor a run")
        item = f"{cell.label}={store.run_dir(cell.run)}"
    result = evaluate_grid(resolve_policies([item], device=device), settings, progress=False)
    return {
        "rows": result.rows,
        "frequency": result.frequency,
        "responses": result.responses,
        "traces": result.traces,
        "cars": result.cars,
        "policies": yaml_safe(result.policies),
        "skipped": list(result.skipped),
        "wall_s": result.wall_s,
    }


def _run_task(cell: Cell, store: SweepStore) -> dict[str, Any]:
    # A study cell: an importable function, called with the output folder.
    import importlib

    module, _, name = str(cell.payload["function"]).partition(":")
    function = getattr(importlib.import_module(module), name)
    result = function(root=str(store.root), **cell.payload.get("kwargs", {}))
    if not isinstance(result, dict):
        raise TypeError(f"task {cell.id!r} returned {type(result).__name__}, not a dict")
    return result


def execute_cell(
    cell: Cell, root: str, invocation: str, attempt: int, device: str = "cpu"
) -> dict[str, Any]:
    """Run one cell and write its results; the task every backend runs.

    Parameters
    ----------
    cell : Cell
        The cell.
    root : str
        The sweep's output folder (absolute; shared by every node).
    invocation : str
        Id of the ``irs-sweep`` invocation (names the attempt marker).
    attempt : int
        Attempt number in this invocation (1, 2, ...).
    device : str, optional
        Torch device of the cell (``"cpu"`` or ``"cuda"``).

    Returns
    -------
    dict
        ``cell``, ``status`` (``"ok"`` or ``"error"``), ``error`` (one line,
        or None), ``traceback``, ``wall_s`` [s], ``host``.
    """
    import irs_gym  # noqa: F401  (registers the IRS env ids in a fresh worker)

    # Torch and SB3 are imported here, so that they are not part of the cell's time.
    import train.evaluation.grid
    import train.training.session  # noqa: F401

    store = SweepStore(root)
    store.start_attempt(cell.id, invocation, attempt)
    started = time.perf_counter()
    started_at = now()
    previous = _set_threads(cell.resources.threads)
    try:
        if cell.kind == TRAIN:
            result = _run_train(cell, store, f"{invocation}-{attempt}", device)
        elif cell.kind == TASK:
            result = _run_task(cell, store)
        else:
            result = _run_eval(cell, store, device)
    except Exception as exc:
        error = one_line(exc)
        store.fail_attempt(cell.id, invocation, attempt, error)
        return {
            "cell": cell.id,
            "status": "error",
            "error": error,
            "traceback": traceback.format_exc(),
            "wall_s": time.perf_counter() - started,
            "host": host(),
        }
    finally:
        _set_threads(previous)
    wall = time.perf_counter() - started
    store.write_record(
        {
            "cell": cell.id,
            "kind": cell.kind,
            "label": cell.label,
            "status": "ok",
            "fingerprint": cell.fingerprint,
            "invocation": invocation,
            "attempt": attempt,
            "started": started_at,
            "finished": now(),
            "wall_s": wall,
            "host": host(),
            "device": device,
            "resources": dataclasses.asdict(cell.resources),
            "result": result,
        }
    )
    return {
        "cell": cell.id,
        "status": "ok",
        "error": None,
        "traceback": None,
        "wall_s": wall,
        "host": host(),
    }
