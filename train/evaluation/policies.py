"""The controllers an evaluation runs: scripted baselines by name, trained runs by folder.

:func:`resolve_policies` turns ``--policies`` items (baseline names, run
folders, ``LABEL=PATH``) into :class:`PolicySource` objects, each of which
builds its policy for one evaluation env.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import baselines
from irs_gym.validation import ParameterError
from train.training.runs import is_run_dir

__all__ = ["PolicySource", "resolve_policies"]


@dataclass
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
        Baseline name or run folder.
    env_kwargs : dict
        Env options the controller needs in every evaluation env (a run's
        observation options; ``privileged=True`` for an oracle; empty for the
        other baselines).
    make : callable
        ``make(env) -> policy`` for one evaluation env.
    treadmill_only : bool
        The controller reads the treadmill's observation entries (a run trained
        on ``IRS/Treadmill-v0``): maneuvers of the other envs and the
        frequency score are skipped for it.
    """

    label: str
    kind: str
    source: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    make: Callable[[Any], Any] = field(repr=False, default=lambda env: None)
    treadmill_only: bool = False


def resolve_policies(specs: Sequence[str], device: str = "cpu") -> list[PolicySource]:
    """Turn ``--policies`` items into :class:`PolicySource` objects.

    Parameters
    ----------
    specs : sequence of str
        Baseline names, run folders, or ``LABEL=RUN_FOLDER`` / ``LABEL=BASELINE``.
    device : str, optional
        Torch device for the models.

    Returns
    -------
    list of PolicySource
        One per item, labels unique.

    Raises
    ------
    ParameterError
        For an unknown baseline, a missing or invalid run folder, or a repeated label.
    """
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
        path = Path(target)
        if not path.exists():
            raise ParameterError(
                f"policy {target!r} is neither a baseline ({', '.join(known)}) nor an existing "
                "run folder"
            )
        if not is_run_dir(path):
            raise ParameterError(f"{target!r} is not a run folder (no config.yaml and model.zip)")
        from train.evaluation.learned import load_run

        run = load_run(path, device=device)
        out.append(
            PolicySource(
                label=label or path.resolve().name,
                kind="learned",
                source=str(path),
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
