"""The scripted controllers, learned runs and programs, reachable as ``irs_gym`` names.

The wheel installs three top-level packages: ``irs_gym``, ``baselines`` (the
scripted controllers) and ``train`` (the programs). The two generic names can
be taken by a user's own files: a ``baselines/`` folder or a ``train.py`` in the
working directory comes first on ``sys.path`` when Python runs a script or
``python -c``, and a plain ``import baselines`` then finds it instead of
irs-gym's. The names of :data:`NAMES` (``irs_gym.make_policy``,
``irs_gym.load_run``, ``irs_gym.irs_train``, ...) do not go through that
search: :func:`import_own` loads irs-gym's ``baselines`` and ``train`` from the
folder that holds ``irs_gym`` itself (the installation's ``site-packages``, or
the checkout of an editable install) and registers them under their own names,
so that their absolute imports (``from baselines.policy import ...``) and any
later ``import baselines`` resolve to them too. ``import baselines`` and
``import train`` keep working for code that uses them.

Nothing here imports more than the standard library; a name loads its module
(and, for the ``train`` names, SB3 and torch) on first access.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
import threading
from pathlib import Path
from types import ModuleType

__all__ = ["NAMES", "OWN_PACKAGES", "import_own", "resolve"]

OWN_PACKAGES: tuple[str, ...] = ("baselines", "train")
"""The top-level packages that ship beside ``irs_gym`` in the same distribution."""

NAMES: dict[str, tuple[str, str]] = {
    # scripted controllers (baselines)
    "make_policy": ("baselines.policy", "make_policy"),
    "list_policies": ("baselines.policy", "list_policies"),
    "policy_options": ("baselines.policy", "policy_options"),
    "register_policy": ("baselines.policy", "register_policy"),
    "Policy": ("baselines.policy", "Policy"),
    "PolicyContext": ("baselines.policy", "PolicyContext"),
    "InfeasibleDesignError": ("baselines.errors", "InfeasibleDesignError"),
    # training, learned runs, evaluation, reports (train; needs the ``train`` extra)
    "TrainConfig": ("train.training.config", "TrainConfig"),
    "run_training": ("train.training.session", "run_training"),
    "resume_training": ("train.training.session", "resume_training"),
    "load_run": ("train.evaluation.learned", "load_run"),
    "list_pretrained": ("train.evaluation.learned", "list_pretrained"),
    "run_evaluation": ("train.evaluation.results", "run_evaluation"),
    "build_report": ("train.report.build", "build_report"),
    # the console programs: ``irs_gym.irs_train(argv)`` is ``irs-train ARGV``
    "irs_train": ("train.commands.train", "main"),
    "irs_eval": ("train.commands.evaluate", "main"),
    "irs_bench": ("train.commands.bench", "main"),
    "irs_sweep": ("train.commands.sweep", "main"),
    "irs_scale_transfer": ("train.commands.scale_transfer", "main"),
}
"""``irs_gym`` name -> (module, attribute) of its implementation."""

BASE_NAMES: tuple[str, ...] = tuple(k for k, (m, _) in NAMES.items() if m.startswith("baselines"))
"""The names of :data:`NAMES` that the base install resolves (no ``train`` extra)."""

_ROOT = Path(__file__).resolve().parent.parent
_LOCK = threading.RLock()


def _own_directory(top: str) -> Path:
    return _ROOT / top


def _is_own(module: ModuleType, directory: Path) -> bool:
    paths = getattr(module, "__path__", None) or ()
    return any(Path(p).resolve() == directory.resolve() for p in paths)


def _pin(top: str) -> None:
    # Make sys.modules[top] irs-gym's package ``top`` (the folder beside irs_gym).
    directory = _own_directory(top)
    module = sys.modules.get(top)
    if module is not None:
        if _is_own(module, directory):
            return
        where = getattr(module, "__file__", None) or list(getattr(module, "__path__", []) or [])
        raise ImportError(
            f"the module name {top!r} is already taken by {where} (imported before irs-gym "
            f"needed its own {top!r}, which is {directory}); rename that module, or use the "
            "irs_gym names before importing it"
        )
    spec = importlib.machinery.PathFinder.find_spec(top, [str(_ROOT)])
    if spec is None or spec.loader is None or spec.submodule_search_locations is None:
        # An installation without the package beside irs_gym (not one the wheel makes):
        # fall back to the import system's search.
        importlib.import_module(top)
        return
    module = importlib.util.module_from_spec(spec)
    sys.modules[top] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(top, None)
        raise


def import_own(name: str) -> ModuleType:
    """Import a module of irs-gym's ``baselines`` or ``train``, whatever ``sys.path`` holds.

    Parameters
    ----------
    name : str
        Dotted module name under one of :data:`OWN_PACKAGES`, e.g.
        ``"baselines.policy"``.

    Returns
    -------
    module
        The module, loaded from the folder beside ``irs_gym`` (a user's
        ``baselines/`` or ``train.py`` in the working directory does not shadow
        it).

    Raises
    ------
    ValueError
        If ``name`` is not under :data:`OWN_PACKAGES`.
    ImportError
        If another module of the same top-level name was imported first.
    """
    top = name.partition(".")[0]
    if top not in OWN_PACKAGES:
        raise ValueError(f"name must be a module of {OWN_PACKAGES}, got {name!r}")
    with _LOCK:
        # train imports baselines (and irs_gym, already loaded): pin what it needs first.
        for package in OWN_PACKAGES[: OWN_PACKAGES.index(top) + 1]:
            _pin(package)
        return importlib.import_module(name)


def resolve(name: str) -> object:
    """Return the object an ``irs_gym`` name of :data:`NAMES` stands for.

    Parameters
    ----------
    name : str
        A key of :data:`NAMES`.

    Returns
    -------
    object
        The implementation's object itself (``irs_gym.make_policy is
        baselines.policy.make_policy``).

    Raises
    ------
    KeyError
        If ``name`` is not a key of :data:`NAMES`.
    ImportError
        If the module cannot be imported (e.g. the ``train`` extra is not
        installed, or another file overwrote irs-gym's).
    """
    module_name, attribute = NAMES[name]
    module = import_own(module_name)
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise ImportError(
            f"{module_name} ({getattr(module, '__file__', '?')}) has no {attribute!r}: another "
            f"distribution has overwritten irs-gym's {module_name.partition('.')[0]!r} package "
            "(reinstall irs-gym; see the install page)"
        ) from None
