"""Publish a benchmark's trained runs as the package's pretrained policies.

Run from the repository root after ``irs-bench`` (and after
``docs/publish_benchmark.py``, which replaces ``docs/benchmark/latest/``)::

    python docs/publish_pretrained.py irs_bench_output

It copies each evaluated run of the output folder (``runs/<label>/``: ``ppo_s0``,
``ppo_residual_s1``...; ``--full``'s ``ppo_student-randomized-s0`` as ``ppo_student_s0``)
into ``irs_gym/pretrained/<name>/``, keeping only the
files that load with no code run (:mod:`train.training.policy_files`):

- ``config.yaml`` (the run's configuration, written by
  :func:`portable_config`: no absolute path of the machine that trained it),
  ``policy.json`` and ``policy.pt`` (the policy and its weights),
  ``vecnormalize.npz`` (the observation statistics),
  ``residual_authority.json`` (a residual run's gain) and ``versions.json``;
- ``metrics.csv``: the run's rows of the benchmark's ``metrics.csv`` (those
  labelled ``<label>``, or whose ``source`` is ``runs/<label>``: ``--full``
  labels the rows of ``runs/ppo-randomized-s0`` ``ppo/randomized/s0``),
  their ``policy`` given as ``<name>`` and their ``source`` (the run
  folder's path) as ``pretrained:<name>``, so that
  ``irs-eval --policies pretrained:<name>`` can be checked against them.

It writes ``irs_gym/pretrained/index.json`` (name -> algorithm, seed,
residual base, the benchmark's label of its rows, steps, the benchmark's
command and commit), removes the runs an earlier publication shipped, and
copies the benchmark's ``metrics.csv`` into ``docs/benchmark/latest/``
(the command's absolute paths given as :func:`portable_config` gives them,
its output folder by name). SB3's pickles (``model.zip``,
``vecnormalize.pkl``) are never shipped. A run is then loaded by name:
``irs_gym.load_run("pretrained:ppo_s0")``.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import shlex
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from anywhere: import this checkout
    sys.path.insert(0, str(ROOT))

from irs_gym.validation import ParameterError  # noqa: E402
from train.evaluation.learned import (  # noqa: E402
    PRETRAINED_DIR,
    PRETRAINED_INDEX,
    PRETRAINED_PREFIX,
)
from train.training.authority import AUTHORITY_FILE  # noqa: E402
from train.training.policy_files import (  # noqa: E402
    POLICY_META_FILE,
    POLICY_WEIGHTS_FILE,
    SAFE_NORMALIZER_FILE,
    has_safe_files,
)
from train.training.runs import (  # noqa: E402
    CONFIG_FILE,
    VERSIONS_FILE,
    read_run_config,
    run_totals,
    write_run_config,
)

__all__ = [
    "DOCS_METRICS", "SHIPPED_FILES", "portable_command", "portable_config", "publish_pretrained",
    "shipped_name",
]  # fmt: skip

SHIPPED_FILES: tuple[str, ...] = (
    CONFIG_FILE, POLICY_META_FILE, POLICY_WEIGHTS_FILE, SAFE_NORMALIZER_FILE, AUTHORITY_FILE,
    VERSIONS_FILE,
)  # fmt: skip
"""The files of a run that are shipped (each when the run has it); none is a pickle."""

DOCS_METRICS = ROOT / "docs" / "benchmark" / "latest" / "metrics.csv"
"""Where the benchmark's ``metrics.csv`` is published beside its report."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_SWEEP_RUN = re.compile(r"(?P<group>[A-Za-z0-9_]+)-[A-Za-z0-9_]+-s(?P<seed>[0-9]+)")


def shipped_name(label: str) -> str:
    """Return the name a run folder is shipped as: ``<group>_s<seed>``.

    ``irs-bench`` names its runs ``ppo_s0``; ``--full`` (the sweep) names them
    ``<group>-<condition>-s<seed>``, ``ppo_student-randomized-s0``, shipped as
    ``ppo_student_s0``.

    Parameters
    ----------
    label : str
        The run folder's name under ``runs/``.

    Returns
    -------
    str
        The shipped name (``label`` itself when it is not a sweep's name).
    """
    match = _SWEEP_RUN.fullmatch(label)
    return f"{match['group']}_s{match['seed']}" if match else label


def _portable_path(value: str, folders: tuple[Path, ...]) -> str | None:
    # An absolute path as the shipped run holds it: inside one of the run's folders,
    # relative to it ("." for the folder); inside this checkout, relative to its root;
    # else None.
    path = Path(value).resolve()
    for base in (*(f.resolve() for f in folders), ROOT):
        if path == base or base in path.parents:
            return path.relative_to(base).as_posix()
    return None


def _portable(value: Any, folders: tuple[Path, ...]) -> Any:
    if isinstance(value, Mapping):
        return {k: _portable(v, folders) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_portable(v, folders) for v in value]
    if isinstance(value, str) and Path(value).is_absolute():
        return _portable_path(value, folders)
    return value


def portable_config(config: dict[str, Any], run: str | Path) -> dict[str, Any]:
    """Return a run's ``config.yaml`` with no absolute path of the machine that trained it.

    Every string that is an absolute path (``resolved.run_dir``,
    ``irs_train.out``, ``irs_train.hyperparams_file``...) becomes relative:
    to the run folder when inside it, or inside the folder it was trained in
    (``resolved.run_dir``, wherever the output folder has moved since; the
    folder itself is ``"."``), to the repository root when inside this
    checkout (``train/hyperparams/ppo.yml``); any other is dropped (None).
    :func:`train.evaluation.learned.load_run` reads none of them.

    Parameters
    ----------
    config : dict
        The configuration (:func:`~train.training.runs.read_run_config`).
    run : str or Path
        The run folder it belongs to.

    Returns
    -------
    dict
        A copy, its absolute paths replaced.
    """
    folders = [Path(run)]
    trained_in = (config.get("resolved") or {}).get("run_dir")
    if isinstance(trained_in, str) and Path(trained_in).is_absolute():
        folders.append(Path(trained_in))
    return _portable(config, tuple(folders))


def portable_command(command: Any, bench_out: Path) -> Any:
    """Return a benchmark's command line with no absolute path of the machine that ran it.

    Parameters
    ----------
    command : str or Any
        The command (anything else is returned as it is).
    bench_out : Path
        The benchmark's output folder: given by its name.

    Returns
    -------
    str or Any
        The command, a path inside this checkout relative to its root, any
        other path by its name.
    """
    if not isinstance(command, str):
        return command
    words = []
    for word in shlex.split(command):
        if Path(word).is_absolute():
            word = _portable_path(word, (bench_out,)) or Path(word).name
            word = bench_out.name if word == "." else word
        words.append(word)
    return shlex.join(words)


def _metric_rows(metrics: Path, label: str) -> tuple[list[str], list[dict[str, str]]]:
    # The run's rows: those of policy `label` (irs-bench's quick mode), or those whose
    # source is the run folder runs/<label> (--full labels its rows ppo/randomized/s0
    # and names the folder ppo-randomized-s0), wherever the output folder now lies.
    with metrics.open(newline="") as handle:
        reader = csv.DictReader(handle)
        rows = [
            row
            for row in reader
            if row["policy"] == label or Path(row.get("source") or "").parts[-2:] == ("runs", label)
        ]
        return list(reader.fieldnames or []), rows


def publish_pretrained(
    bench_out: str | Path,
    dest: str | Path = PRETRAINED_DIR,
    *,
    labels: list[str] | None = None,
    docs_metrics: str | Path | None = DOCS_METRICS,
) -> dict[str, Any]:
    """Copy a benchmark's trained runs into the pretrained folder and write its index.

    Parameters
    ----------
    bench_out : str or Path
        A finished ``irs-bench`` output folder (``runs/``, ``metrics.csv``,
        ``bench.json``).
    dest : str or Path, optional
        The pretrained folder (default the package's, :data:`PRETRAINED_DIR`).
    labels : list of str, optional
        The runs to publish (default every run under ``runs/`` with rows in
        ``metrics.csv``: a teacher, trained only, is left out). Each is
        shipped as :func:`shipped_name` names it.
    docs_metrics : str or Path or None, optional
        Where to copy the benchmark's ``metrics.csv`` (None: nowhere).

    Returns
    -------
    dict
        The index written to ``dest/index.json``.

    Raises
    ------
    ParameterError
        If the folder holds no trained run, a run lacks the files that load
        with no code run (it was trained before they existed: retrain it),
        or has no rows in ``metrics.csv``.
    """
    bench_out, dest = Path(bench_out), Path(dest)
    runs_dir, metrics = bench_out / "runs", bench_out / "metrics.csv"
    if not runs_dir.is_dir() or not metrics.is_file():
        raise ParameterError(
            f"{str(bench_out)!r} is not a finished irs-bench output (no runs/ or metrics.csv)"
        )
    found = sorted(d.name for d in runs_dir.iterdir() if (d / CONFIG_FILE).is_file())
    if labels is None:
        chosen = [label for label in found if _metric_rows(metrics, label)[1]]
    else:
        chosen = list(labels)
    missing = sorted(set(chosen) - set(found))
    if not chosen or missing:
        raise ParameterError(
            f"{str(runs_dir)!r} has no trained run {missing or ''}; it has {found}"
        )
    bench, tables = bench_out / "bench.json", bench_out / "metrics.json"
    command = json.loads(bench.read_text()).get("command") if bench.is_file() else None
    command = portable_command(command, bench_out)
    built = json.loads(tables.read_text()).get("versions") if tables.is_file() else None
    prepared: dict[str, tuple[Path, dict[str, Any], list[str], list[dict[str, str]]]] = {}
    for label in chosen:
        run = runs_dir / label
        if not _NAME.fullmatch(label):
            raise ParameterError(f"run name {label!r} must match {_NAME.pattern}")
        config = read_run_config(run, require_model=False)
        if not has_safe_files(run, normalizes=config.get("normalize") is not None):
            raise ParameterError(
                f"run {str(run)!r} has no {POLICY_META_FILE} and {POLICY_WEIGHTS_FILE} (trained "
                "by an older irs-gym): rerun irs-bench with --retrain"
            )
        columns, rows = _metric_rows(metrics, label)
        if not rows:
            raise ParameterError(f"{str(metrics)!r} has no row of policy {label!r}")
        prepared[shipped_name(label)] = (run, config, columns, rows)
    if len(prepared) < len(chosen):
        raise ParameterError(f"two runs of {chosen} would be shipped under one name")
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.iterdir():  # what an earlier publication shipped
        if old.is_dir() and (old / CONFIG_FILE).is_file():
            shutil.rmtree(old)
    entries: dict[str, Any] = {}
    for label, (run, config, columns, rows) in prepared.items():
        target = dest / label
        target.mkdir()
        files = [name for name in SHIPPED_FILES if (run / name).is_file()]
        for name in files:
            if name != CONFIG_FILE:
                shutil.copy2(run / name, target / name)
        write_run_config(target, portable_config(config, run))
        with (target / "metrics.csv").open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            shipped = {"policy": label}
            if "source" in columns:
                shipped["source"] = f"{PRETRAINED_PREFIX}{label}"
            writer.writerows({**row, **shipped} for row in rows)
        timesteps, wall_s = run_totals(config)
        train = config["irs_train"]
        entries[label] = {
            "algo": train.get("algo"),
            "seed": train.get("seed"),
            "env_id": config.get("env_id"),
            "residual": config.get("residual"),
            "bench_label": rows[0]["policy"],
            "timesteps": timesteps,
            "train_wall_s": wall_s,
            "files": [*files, "metrics.csv"],
        }
    index = {
        "about": "irs-gym's pretrained runs: load one with "
        "irs_gym.load_run('pretrained:<name>') or irs-eval --policies pretrained:<name>",
        "source": {"command": command, "versions": built},
        "runs": entries,
    }
    (dest / PRETRAINED_INDEX).write_text(json.dumps(index, indent=2) + "\n")
    if docs_metrics is not None:
        Path(docs_metrics).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(metrics, docs_metrics)
    return index


def main(argv: list[str] | None = None) -> int:
    """Publish the runs of the output folder given on the command line (see the module docs)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bench_out", type=Path, help="the irs-bench output folder")
    parser.add_argument("--runs", nargs="+", metavar="LABEL", help="runs to publish (default all)")
    args = parser.parse_args(argv)
    try:
        index = publish_pretrained(args.bench_out, labels=args.runs)
    except ParameterError as exc:
        parser.error(str(exc))
    names = ", ".join(index["runs"])
    print(f"publish_pretrained: {PRETRAINED_DIR.relative_to(ROOT)}/ holds {names}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
