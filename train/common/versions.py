"""Versions of the software a result depends on, and the git commit of the checkout."""

from __future__ import annotations

import importlib.metadata
import platform
import re
import subprocess
from pathlib import Path
from typing import Any

__all__ = ["PROJECT_ROOT", "git_commit", "versions"]

PROJECT_ROOT = Path(__file__).resolve().parents[2]
"""The project checkout (the folder holding ``train/``)."""


def _is_checkout(root: Path) -> bool:
    # A source checkout of irs-gym has its pyproject.toml at the root; an
    # installed copy (a wheel in site-packages) does not, and the folder above
    # it may be some other repository (a venv inside the user's project).
    pyproject = root / "pyproject.toml"
    try:
        text = pyproject.read_text()
    except OSError:
        return False
    return re.search(r'^name\s*=\s*"irs-gym"', text, re.M) is not None


def git_commit(root: str | Path | None = None) -> str | None:
    """Git commit of the project checkout, ``+dirty`` when it has changes; None outside one.

    Parameters
    ----------
    root : str or Path, optional
        Checkout folder (default: the project root).

    Returns
    -------
    str or None
        The commit hash; None when ``root`` is not the top of a git checkout of
        irs-gym (an installed wheel: its ``irs_gym`` version says what ran).
    """
    cwd = Path(root) if root is not None else PROJECT_ROOT
    if not _is_checkout(cwd):
        return None
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"], cwd=cwd, capture_output=True, text=True,
            check=True,
        ).stdout.strip()  # fmt: skip
        if Path(top).resolve() != cwd.resolve():
            return None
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
