"""Modules the API reference cannot reach by name, and their pages.

A package that re-exports a function under its submodule's name (a package ``p``
that re-exports a function ``f`` of one submodule and has a submodule ``p.f``
too) hides the submodule from autosummary, which looks names up as attributes.
Such modules get a page of their own.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Iterable

__all__ = ["shadowed_modules", "shadowed_page"]


def shadowed_modules(packages: Iterable[str]) -> list[str]:
    """Submodules whose name, as an attribute of their package, is not the module.

    Parameters
    ----------
    packages : iterable of str
        Top-level packages.

    Returns
    -------
    list of str
        Dotted module names, sorted.
    """
    out = []
    for name in packages:
        package = importlib.import_module(name)
        for info in pkgutil.walk_packages(package.__path__, f"{name}."):
            parent, _, leaf = info.name.rpartition(".")
            value = getattr(importlib.import_module(parent), leaf, None)
            if value is not None and not inspect.ismodule(value):
                out.append(info.name)
    return sorted(out)


def shadowed_page(module: str) -> str:
    """Return the reST page of a shadowed module: its title, a note, ``automodule``."""
    parent, _, leaf = module.rpartition(".")
    value = getattr(importlib.import_module(parent), leaf)
    title = module.replace("_", r"\_")
    where = f"{getattr(value, '__module__', '?')}.{getattr(value, '__qualname__', leaf)}"
    return "\n".join(
        [
            title,
            "=" * len(title),
            "",
            f"(``{parent}.{leaf}`` as an attribute is :obj:`{where}`, which the package "
            f"re-exports under this module's name; ``from {module} import ...`` reaches "
            "this module.)",
            "",
            f".. automodule:: {module}",
            "   :members:",
            "",
        ]
    )
