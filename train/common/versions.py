"""Versions of the software a result depends on, and the git commit of the checkout."""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path
from typing import Any

__all__ = ["PROJECT_ROOT", "git_commit", "versions"]

PROJECT_ROOT = Path(__file__).resolve().parents[2]
"""The project checkout (the folder holding ``train/``)."""


def git_commit(root: str | Path | None = None) -> str | None:
    """Git commit of the project checkout, ``+dirty`` when it has changes; None outside git.

    Parameters
    ----------
    root : str or Path, optional
        Checkout folder (default: the project root).

    Returns
    -------
    str or None
        The commit hash.
    """
    cwd = Path(root) if root is not None else PROJECT_ROOT
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return commit + ("+dirty" if dirty else "")


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def versions() -> dict[str, Any]:
    """Versions of the software a run depends on, and the git commit.

    Returns
    -------
    dict
        ``python``, ``platform``, ``numpy``, ``scipy``, ``control``,
        ``gymnasium``, ``stable_baselines3``, ``sb3_contrib``, ``torch``,
        ``irs_gym`` (None for what is not installed), ``git_commit``.
    """
    out: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    for key, dist in (
        ("numpy", "numpy"),
        ("scipy", "scipy"),
        ("control", "control"),
        ("gymnasium", "gymnasium"),
        ("stable_baselines3", "stable-baselines3"),
        ("sb3_contrib", "sb3-contrib"),
        ("torch", "torch"),
        ("irs_gym", "irs-gym"),
    ):
        out[key] = _version(dist)
    out["git_commit"] = git_commit()
    return out
