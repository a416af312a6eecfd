"""Calling the compiled kernels without numba's per-call type dispatch.

A numba dispatcher works out the numba type of every argument at every call,
to pick (or compile) the machine code for them. For a record (a named tuple of
arrays) that is work per array of it, and with the records of one control
period it costs about as much as the single env's arithmetic.
An env's arrays keep their types for its life, so :func:`bind` resolves the
types once and returns the compiled entry point, which only unboxes its
arguments. The kernels compile once per signature (or load from numba's disk
cache), when the object that calls them is built.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba

__all__ = ["bind"]


def bind(kernel: Any, *args: Any) -> Callable[..., Any]:
    """Return ``kernel``'s compiled entry point for the types of ``args`` (compiled once).

    The entry point must then be called only with arguments of exactly those
    types (the same dtypes, dimensions, layouts and writeability, and records
    of the same fields): it does not check them.

    Parameters
    ----------
    kernel : numba dispatcher
        A ``numba.njit`` function.
    *args
        Arguments of the types it will be called with (their values are not used).

    Returns
    -------
    callable
        The compiled function for those types.
    """
    signature = tuple(numba.typeof(arg) for arg in args)
    overload = kernel.overloads.get(signature)
    if overload is not None:
        return overload.entry_point
    return kernel.compile(signature)
