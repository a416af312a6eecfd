"""Where a Python name is documented: the module that defines it, not one that re-exports it.

The packages re-export their public names (``irs_gym.envs.ObservationLayout``
is :class:`irs_gym.observation.ObservationLayout`) and docstrings refer to
them by either path or by a short name of the module they are in. The API
reference documents each object once, under its defining module, so a
cross-reference is resolved by importing the name and asking the object
where it lives.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

__all__ = ["canonical_name", "lookup"]

_MISSING = object()


def _import_longest(name: str) -> tuple[Any, list[str]]:
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        except Exception:  # a module that fails to import is not a link target
            return _MISSING, []
        return module, parts[k:]
    return _MISSING, []


def _getattrs(obj: Any, parts: list[str]) -> Any:
    for part in parts:
        obj = getattr(obj, part, _MISSING)
        if obj is _MISSING:
            return _MISSING
    return obj


def _candidates(name: str, module: str | None, cls: str | None) -> list[str]:
    out = []
    if module:
        if cls:
            out.append(f"{module}.{cls}.{name}")
        out.append(f"{module}.{name}")
    out.append(name)
    return out


def _find(name: str, module: str | None, cls: str | None) -> tuple[str, Any] | None:
    for candidate in _candidates(name, module, cls):
        base, rest = _import_longest(candidate)
        if base is _MISSING:
            continue
        obj = _getattrs(base, rest)
        if obj is not _MISSING:
            return candidate, obj
    return None


def lookup(name: str, module: str | None = None, cls: str | None = None) -> Any:
    """Return the object ``name`` stands for, or None.

    Parameters
    ----------
    name : str
        A dotted name, absolute or relative to ``module`` (and ``cls``).
    module : str, optional
        The module whose docstring holds the name.
    cls : str, optional
        The class whose docstring holds the name.

    Returns
    -------
    object or None
        The object (a module, class, function, ...), None if not found.
    """
    found = _find(name, module, cls)
    return None if found is None else found[1]


def canonical_name(name: str, module: str | None = None, cls: str | None = None) -> str | None:
    """Return the dotted name under which ``name``'s object is documented, or None.

    Parameters
    ----------
    name : str
        A dotted name (see :func:`lookup`).
    module, cls : str, optional
        Where the name was written.

    Returns
    -------
    str or None
        ``module.qualname`` of a class or function, the name of a module; for
        other objects (data, which cannot say where they are defined) the
        path it was found under; None if it is not found.
    """
    found = _find(name, module, cls)
    if found is None:
        return None
    path, obj = found
    if inspect.ismodule(obj):
        return obj.__name__
    if inspect.isclass(obj) or inspect.isroutine(obj):
        owner, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(owner, str) and isinstance(qualname, str) and "<" not in qualname:
            return f"{owner}.{qualname}"
    return path
