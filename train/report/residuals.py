"""The residual runs a report checks: each one's base controller and chosen gains."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.report.benchmark import Residual
from train.training.authority import AUTHORITY_FILE, read_authority
from train.training.runs import read_run_config

__all__ = ["residual_runs"]


def residual_runs(
    bench: dict[str, Any],
    meta: dict[str, Any],
    folder: Path,
    run_folder: Callable[[dict[str, Any]], Path],
) -> dict[str, Residual]:
    """Return each evaluated residual run's base and gains, read from its own folder.

    Parameters
    ----------
    bench : dict
        ``bench.json`` (its training records name the benchmark's run folders).
    meta : dict
        ``metrics.json`` (its ``policies`` name the folders ``irs-eval`` evaluated:
        paths, maybe relative to the output folder, or ``pretrained:<name>``).
    folder : Path
        The output folder.
    run_folder : callable
        A training record -> its run folder.

    Returns
    -------
    dict of str to Residual
        Run label -> its base (``config.yaml``) and the gains of its
        ``residual_authority.json``; runs without both are left out.
    """
    folders = {t["label"]: run_folder(t) for t in bench.get("training", []) if t.get("run_dir")}
    for p in meta.get("policies", []):
        if p.get("kind") == "learned" and p.get("label") not in folders:
            found = _evaluated_folder(str(p.get("source", "")), folder)
            if found is not None:
                folders[p["label"]] = found
    out = {}
    for label, path in folders.items():
        residual = _residual_of(path)
        if residual is not None:
            out[label] = residual
    return out


def _evaluated_folder(source: str, folder: Path) -> Path | None:
    # The run folder an irs-eval source names (a path, maybe relative to the
    # output folder, or pretrained:<name>), if it is there.
    from train.evaluation.learned import PRETRAINED_PREFIX, pretrained_run_dir

    if source.startswith(PRETRAINED_PREFIX):
        try:
            return pretrained_run_dir(source)
        except ParameterError:
            return None
    for path in (Path(source), folder / source):
        if source and path.is_dir():
            return path
    return None


def _residual_of(folder: Path) -> Residual | None:
    # A residual run's base (config.yaml) and its chosen gains (residual_authority.json).
    if not (folder / AUTHORITY_FILE).is_file():
        return None
    try:
        base = (read_run_config(folder, require_model=False).get("residual") or {}).get("base")
    except (OSError, ValueError):
        return None
    if not base:
        return None
    schedule = read_authority(folder)
    return Residual(str(base), schedule.speeds, schedule.gains)
