"""The controllers an evaluation runs: scripted baselines by name, trained runs by folder.

:func:`resolve_policies` turns ``--policies`` items (baseline names, run
folders, the shipped runs as ``pretrained:<name>``, ``LABEL=...``) into
:class:`PolicySource` objects, each of which builds its policy for one
evaluation env. A run is loaded by :func:`train.evaluation.learned.load_run`
(no unpickling, see there).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import baselines
from irs_gym.validation import ParameterError
from train.training.policy_files import POLICY_META_FILE
from train.training.runs import CONFIG_FILE, MODEL_FILE

__all__ = ["PolicySource", "resolve_policies"]


@dataclass(frozen=True)
class PolicySource:
    """A controller to evaluate: a baseline or a trained run.

    Attributes
    ----------
    label : str
        Name in the results.
    kind : str
        ``"baseline"`` (a classical controller), ``"oracle"`` (a bound that
        reads the true car: :func:`baselines.policy_kind`) or ``"learned"``.
    source : str
        Baseline name, run folder or ``pretrained:<name>``.
    env_kwargs : dict
        Env options the controller needs in every evaluation env (a run's
        observation options; ``privileged=True`` for an oracle; empty for the
        other baselines).
    make : callable
        ``make(env) -> policy`` for one evaluation env (keyword-only, required).
    treadmill_only : bool
        The controller reads the treadmill's observation entries (a run trained
        on ``IRS/Treadmill-v1``): maneuvers of the other envs and the
        frequency score are skipped for it.
    """

    label: str
    kind: str
    source: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    make: Callable[[Any], Any] = field(repr=False, kw_only=True)
    treadmill_only: bool = False


def _is_run_dir(path: Path) -> bool:
    # A run folder: config.yaml, and the policy (plain-data files or SB3's zip).
    return (
        path.is_dir()
        and (path / CONFIG_FILE).is_file()
        and ((path / POLICY_META_FILE).is_file() or (path / MODEL_FILE).is_file())
    )


def resolve_policies(specs: Sequence[str], device: str = "cpu") -> list[PolicySource]:
    """Turn ``--policies`` items into :class:`PolicySource` objects.

    Parameters
    ----------
    specs : sequence of str
        Baseline names, run folders, shipped runs ``pretrained:<name>``
        (labelled ``<name>``), or ``LABEL=RUN_FOLDER`` / ``LABEL=BASELINE`` /
        ``LABEL=pretrained:<name>``.
    device : str, optional
        Torch device for the models.

    Returns
    -------
    list of PolicySource
        One per item, labels unique.

    Raises
    ------
    ParameterError
        For an unknown baseline or pretrained run, a missing or invalid run
        folder, or a repeated label.
    """
    from train.evaluation.learned import PRETRAINED_PREFIX

    if not specs:
        raise ParameterError("--policies needs at least one baseline name or run folder")
    out: list[PolicySource] = []
    known = baselines.list_policies()
    for spec in specs:
        label, sep, target = spec.partition("=")
        if not sep:
            label, target = "", spec
        if target in known:
            name = target
            oracle = baselines.policy_kind(name) == "oracle"
            out.append(
                PolicySource(
                    label=label or name,
                    kind="oracle" if oracle else "baseline",
                    source=name,
                    env_kwargs={"privileged": True} if oracle else {},
                    make=lambda env, name=name: baselines.make_policy(name, env),
                )
            )
            continue
        from train.evaluation.learned import load_run, pretrained_run_dir

        if target.startswith(PRETRAINED_PREFIX):
            name = pretrained_run_dir(target).name
            run = load_run(target, device=device)
            default_label, source = name, target
        else:
            path = Path(target)
            if not path.exists():
                raise ParameterError(
                    f"policy {target!r} is neither a baseline ({', '.join(known)}), a pretrained "
                    "run (pretrained:<name>) nor an existing run folder"
                )
            if not _is_run_dir(path):
                raise ParameterError(
                    f"{target!r} is not a run folder (no {CONFIG_FILE} with {POLICY_META_FILE} "
                    f"or {MODEL_FILE})"
                )
            run = load_run(path, device=device)
            default_label, source = path.resolve().name, str(path)
        out.append(
            PolicySource(
                label=label or default_label,
                kind="learned",
                source=source,
                env_kwargs=run.policy_env_kwargs,
                make=run.policy_for,
                treadmill_only=run.layout.treadmill,
            )
        )
    labels = [p.label for p in out]
    repeated = sorted({x for x in labels if labels.count(x) > 1})
    if repeated:
        raise ParameterError(f"policy labels must be unique, repeated: {repeated} (use LABEL=PATH)")
    return out


# ---------------------------------------------------------------- settings
