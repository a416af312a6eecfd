"""The project's numba kernels: how they compile (``jit``) and how they are called (``bind``).

Every compiled function of ``irs_gym`` is decorated with :func:`jit`: numba's
``njit`` with the disk cache on, without the C-callable wrapper (``cfunc``)
that nothing here calls, and without numba's runtime (NRT). The kernels
work in the arrays they are given and never allocate one, so they need no
runtime, and without it numba neither reference-counts their arrays nor
wraps each array argument of a call from Python in a new runtime record.
That shortens both a single env's step and its first, compiling step
(``benchmarks/env_throughput.py`` measures them). A function that allocates
an array does not compile without the runtime (numba's typing error: no
implementation of ``np.empty``, "Only accept returning of array passed into
the function as argument") and asks for it: ``jit(runtime=True)``.

Calling without numba's per-call type dispatch
----------------------------------------------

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

import importlib
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numba

__all__ = ["BindsKernels", "bind", "jit"]


def jit(
    signature: str | None = None,
    *,
    inline: Literal["never", "always"] = "never",
    runtime: bool = False,
) -> Any:
    """Compile a function with numba as every kernel of the project is (a decorator).

    ``numba.njit(signature, cache=True, inline=inline, no_cfunc_wrapper=True,
    _nrt=runtime)``: cached on disk, without a C-callable wrapper and, unless
    asked for, without numba's runtime (see the module docs).

    Parameters
    ----------
    signature : str, optional
        An explicit signature (then the function compiles when decorated);
        else it compiles per argument types at its first call (or
        :func:`bind`).
    inline : {"never", "always"}
        numba's inlining at the IR level, for small helpers with one caller.
    runtime : bool
        Compile with numba's runtime: for a function that allocates arrays.

    Returns
    -------
    callable
        The decorator, which returns numba's dispatcher.

    Warns
    -----
    RuntimeWarning
        Once, when no cache folder is writable (a read-only install and an
        unwritable home): the kernels then compile without the disk cache.

    Notes
    -----
    numba's disk cache does not key on these options: its index entries are
    keyed on the signature, the machine and the function's bytecode, and an
    index is dropped only when its own source file changes. After changing
    the options here, delete the ``*.nbi`` and ``*.nbc`` files under the
    package's ``__pycache__`` folders (in an editable checkout; an installed
    release has new files, so new caches).
    """
    options = {"inline": inline, "no_cfunc_wrapper": True, "_nrt": runtime}

    def decorate(fn: Callable[..., Any]) -> Any:
        try:
            return numba.njit(signature, cache=True, **options)(fn)
        except RuntimeError as exc:  # no writable cache folder anywhere
            if "no locator available" not in str(exc):
                raise
            _warn_no_cache(str(exc))
            return numba.njit(signature, cache=False, **options)(fn)

    return decorate


def _warn_no_cache(reason: str) -> None:
    # Once per process: the kernels still compile, without the disk cache.
    if _NO_CACHE_WARNED:
        return
    _NO_CACHE_WARNED.append(True)
    warnings.warn(
        f"irs_gym: numba cannot cache the compiled kernels ({reason}): neither the package's "
        "__pycache__ folders nor numba's user cache folder is writable. They compile in "
        "every new process; set NUMBA_CACHE_DIR to a writable folder to cache them.",
        RuntimeWarning,
        stacklevel=3,
    )


_NO_CACHE_WARNED: list[bool] = []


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
    return _entry_point(kernel, tuple(numba.typeof(arg) for arg in args))


def _entry_point(kernel: Any, signature: tuple[Any, ...]) -> Callable[..., Any]:
    # The compiled entry point of kernel for the numba types, recorded for pickling.
    overload = kernel.overloads.get(signature)
    entry = overload.entry_point if overload is not None else kernel.compile(signature)
    _BOUND.setdefault(id(entry), (entry, kernel, signature))
    return entry


_BOUND: dict[int, tuple[Callable[..., Any], Any, tuple[Any, ...]]] = {}
"""Every entry point :func:`bind` returned, by ``id``: itself, its kernel, its signature.

(The entry point is held here, so its ``id`` is never reused; numba's
dispatcher holds it for the process's life anyway.)
"""


@dataclass(frozen=True)
class _Rebind:
    # An entry point in a pickle: its kernel by name and its numba signature.
    module: str
    qualname: str
    signature: tuple[Any, ...]

    def entry_point(self) -> Callable[..., Any]:
        kernel: Any = importlib.import_module(self.module)
        for part in self.qualname.split("."):
            kernel = getattr(kernel, part)
        return _entry_point(kernel, self.signature)

    def __deepcopy__(self, memo: dict[int, Any]) -> _Rebind:
        return self  # (immutable; numba's types are not copied)


class BindsKernels:
    """A mixin for objects that keep :func:`bind`'s entry points: they pickle and copy.

    numba's entry points cannot be pickled. In the state of ``pickle`` and
    ``copy.deepcopy`` each attribute that holds one is replaced by its
    kernel's name and signature, and bound again (from numba's disk cache, or
    compiled) when the object is rebuilt, in this process or another.
    """

    def __getstate__(self) -> dict[str, Any]:
        """Return the attributes, entry points as their kernels' names and signatures."""
        state = self.__dict__.copy()
        for name, value in state.items():
            bound = _BOUND.get(id(value))
            if bound is not None and bound[0] is value:
                func = bound[1].py_func
                state[name] = _Rebind(func.__module__, func.__qualname__, bound[2])
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Set the attributes, binding the entry points again."""
        self.__dict__.update(
            {k: v.entry_point() if isinstance(v, _Rebind) else v for k, v in state.items()}
        )
