"""Argument checks shared by the whole package.

Every check takes the argument's ``name`` (and, where it helps, its ``unit``) so
that the error says which argument is wrong, what it was, and what is allowed,
in the style of python-control's validators. Errors are :class:`ParameterError`,
a :class:`ValueError`, so ``except ValueError`` catches them.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ParameterError",
    "check_action",
    "check_choice",
    "check_finite",
    "check_floats",
    "check_floats_in_range",
    "check_in_range",
    "check_no_unknown_keys",
    "check_nonnegative",
    "check_positive",
    "check_positive_int",
    "check_size",
    "dataclass_from",
    "is_integer",
    "is_real",
]


class ParameterError(ValueError):
    """An argument is outside the range the model or environment accepts."""


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number: a Python or numpy int or float, not a bool.

    Parameters
    ----------
    value : object
        The value to test.

    Returns
    -------
    bool
        ``True`` for ``int``, ``float`` and numpy real scalars (``np.float32(3.0)``,
        ``np.int64(4)``); ``False`` for bools (Python or numpy), complex numbers,
        strings and everything else.
    """
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer: a Python or numpy int, not a bool.

    Parameters
    ----------
    value : object
        The value to test.

    Returns
    -------
    bool
        ``True`` for ``int`` and numpy integer scalars (``np.int64(4)``).
    """
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def _as_float(value: Any, name: str) -> float:
    if isinstance(value, bool | np.bool_ | str | bytes):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number, got {value!r}") from None


def check_finite(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float, raising if it is NaN or infinite.

    Parameters
    ----------
    value : float
        The value to check.
    name : str
        Argument name used in the error message.
    unit : str, optional
        Unit shown in the error message.

    Returns
    -------
    float
        ``value`` converted to ``float``.

    Raises
    ------
    ParameterError
        If ``value`` is not a finite real number.
    """
    x = _as_float(value, name)
    if not math.isfinite(x):
        raise ParameterError(f"{name} must be a finite number{_unit(unit)}, got {x!r}")
    return x


def check_positive(value: Any, name: str, unit: str = "", *, allow_inf: bool = False) -> float:
    """Return ``value`` as a float, raising unless it is > 0 (and finite).

    Parameters
    ----------
    value : float
        The value to check.
    name : str
        Argument name used in the error message.
    unit : str, optional
        Unit shown in the error message.
    allow_inf : bool, optional
        Accept ``+inf`` (used for "no limit" settings such as a rate limit).

    Returns
    -------
    float
        ``value`` converted to ``float``.
    """
    x = _as_float(value, name)
    ok = x > 0 and (math.isfinite(x) or (allow_inf and x == math.inf))
    if not ok:
        bound = "a number > 0 (inf allowed)" if allow_inf else "a finite number > 0"
        raise ParameterError(f"{name} must be {bound}{_unit(unit)}, got {x!r}")
    return x


def check_nonnegative(value: Any, name: str, unit: str = "") -> float:
    """Return ``value`` as a float, raising unless it is finite and >= 0.

    Parameters
    ----------
    value : float
        The value to check.
    name : str
        Argument name used in the error message.
    unit : str, optional
        Unit shown in the error message.

    Returns
    -------
    float
        ``value`` converted to ``float``.
    """
    x = _as_float(value, name)
    if not (math.isfinite(x) and x >= 0):
        raise ParameterError(f"{name} must be a finite number >= 0{_unit(unit)}, got {x!r}")
    return x


_BOUNDS: dict[Any, Any] = {
    check_finite: lambda a: np.isfinite(a),
    check_positive: lambda a: np.isfinite(a) & (a > 0),
    check_nonnegative: lambda a: np.isfinite(a) & (a >= 0),
}
"""Elementwise forms of the scalar checks :func:`check_floats` can vectorize."""


def check_floats(values: Iterable[Any], check: Any, name: str, unit: str = "") -> tuple[float, ...]:
    """Return ``values`` as a tuple of floats, each passed through ``check``.

    The same result and the same error as ``tuple(check(x, name, unit) for x
    in values)``; a sequence of Python floats that all pass is checked in one
    vectorized pass (drivers draw hundreds of values per episode).

    Parameters
    ----------
    values : iterable of float
        The values to check.
    check : callable
        :func:`check_finite`, :func:`check_positive` or
        :func:`check_nonnegative` (any other scalar check takes the loop).
    name : str
        Argument name used in the error message.
    unit : str, optional
        Unit shown in the error message.

    Returns
    -------
    tuple of float
        The values.
    """
    values = tuple(values)
    bound = _BOUNDS.get(check)
    floats = bound is not None and all(type(x) is float for x in values)
    if floats and bool(np.all(bound(np.array(values, dtype=float)))):
        return values
    return tuple(check(x, name, unit) for x in values)


def check_in_range(
    value: Any,
    name: str,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a float, raising unless ``low <= value <= high``.

    Parameters
    ----------
    value : float
        The value to check.
    name : str
        Argument name used in the error message.
    low, high : float
        Allowed range.
    unit : str, optional
        Unit shown in the error message.
    low_inclusive, high_inclusive : bool, optional
        Whether the bounds themselves are allowed.

    Returns
    -------
    float
        ``value`` converted to ``float``.
    """
    x = _as_float(value, name)
    above = x >= low if low_inclusive else x > low
    below = x <= high if high_inclusive else x < high
    if not (math.isfinite(x) and above and below):
        lo = "[" if low_inclusive else "("
        hi = "]" if high_inclusive else ")"
        raise ParameterError(f"{name} must be in {lo}{low:g}, {high:g}{hi}{_unit(unit)}, got {x!r}")
    return x


def check_positive_int(value: Any, name: str) -> int:
    """Return ``value`` as an int, raising unless it is an integer >= 1.

    Parameters
    ----------
    value : int
        The value to check.
    name : str
        Argument name used in the error message.

    Returns
    -------
    int
        ``value`` converted to ``int``.
    """
    if not is_integer(value) or value < 1:
        raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def check_size(value: Any, name: str, high: int, low: int = 1, unit: str = "") -> int:
    """Return ``value`` as an int, raising unless it is an integer in ``[low, high]``.

    Every size (a count of envs, sines, steps, samples) has an upper bound, so
    that a typo cannot ask for all the memory of the machine; the error names it.

    Parameters
    ----------
    value : int
        The value to check (a Python or numpy integer, not a bool).
    name : str
        Argument name used in the error message.
    high : int
        Largest allowed value.
    low : int, optional
        Smallest allowed value. Default 1.
    unit : str, optional
        Unit shown in the error message.

    Returns
    -------
    int
        ``value`` converted to ``int``.
    """
    if not is_integer(value) or not low <= value <= high:
        raise ParameterError(
            f"{name} must be an integer in [{low}, {high}]{_unit(unit)}, got {value!r}"
        )
    return int(value)


def check_choice(value: Any, name: str, choices: Iterable[str]) -> str:
    """Return ``value``, raising unless it is one of ``choices``.

    Parameters
    ----------
    value : str
        The value to check.
    name : str
        Argument name used in the error message.
    choices : iterable of str
        The allowed values.

    Returns
    -------
    str
        ``value`` unchanged.
    """
    allowed = list(choices)
    if value not in allowed:
        raise ParameterError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def check_no_unknown_keys(given: Iterable[str], known: Iterable[str], what: str) -> None:
    """Raise if ``given`` holds a key that is not in ``known``.

    Parameters
    ----------
    given : iterable of str
        The keys a caller passed.
    known : iterable of str
        The keys that are accepted.
    what : str
        What the keys configure, used in the message (e.g. ``"IRS/YawTracking-v1 option"``).
    """
    known_set = set(known)
    unknown = sorted(set(given) - known_set)
    if unknown:
        raise ParameterError(
            f"unknown {what}{'s' if len(unknown) > 1 else ''} {unknown}; known: {sorted(known_set)}"
        )


def dataclass_from(cls: type, value: Any, name: str) -> Any:
    """Return ``value`` as a ``cls`` instance: the instance itself, or ``cls(**value)`` for a dict.

    Parameters
    ----------
    cls : type
        A dataclass.
    value : cls or dict
        An instance, or a dict of its fields (an unknown key raises).
    name : str
        The option's name, for the message.

    Returns
    -------
    cls
        The instance.
    """
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        known = [f.name for f in dataclasses.fields(cls)]
        check_no_unknown_keys(value, known, f"{name} option")
        return cls(**value)
    raise ParameterError(f"{name} must be a {cls.__name__} or a dict of its fields, got {value!r}")


def _one_line(value: Any, limit: int = 200) -> str:
    # repr(value) on one line (an array's repr breaks lines), cut to ``limit`` characters.
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_action(
    action: Any, n_envs: int, skip: NDArray[np.bool_] | None = None
) -> NDArray[np.float64]:
    """Validate actions: shape ``(n_envs, 1)``, ``(n_envs,)`` or a scalar for one env; finite.

    The one action check of the IRS envs: the single env and the native vector
    env both call it, so a bad action gets the same one-line error from each.

    Parameters
    ----------
    action : array_like
        Normalized rear command(s).
    n_envs : int
        Number of envs.
    skip : ndarray of bool, shape (n_envs,), optional
        Envs whose action is ignored (autoresetting envs of a vector env):
        their entries are set to 0 and need not be finite. The action's type
        and shape are checked all the same.

    Returns
    -------
    ndarray, shape (n_envs,)
        The actions as float64 (not yet clipped).

    Raises
    ------
    ParameterError
        If an action is missing (``None``), not a real number (complex,
        datetime, text, dicts, objects), NaN or infinite, or the shape is wrong.
    """
    if action is None:
        raise ParameterError(
            f"action must be {n_envs} normalized rear command(s) in [-1, 1], got None"
        )
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as err:
        raise ParameterError(
            f"action must be an array of real numbers, got {_one_line(action)}: {err}"
        ) from None
    if raw.dtype.kind not in "fiub":
        raise ParameterError(
            "action must be real numbers (a normalized rear command in [-1, 1]), got an array "
            f"of dtype {raw.dtype}: {_one_line(action)}"
        )
    a = raw.astype(np.float64, copy=False)
    if a.shape != (n_envs,):
        if a.size != n_envs:
            raise ParameterError(
                f"action must hold {n_envs} rear command(s) (shape ({n_envs}, 1) or ({n_envs},)), "
                f"got shape {a.shape}"
            )
        a = a.reshape(n_envs)
    if skip is not None:
        a = np.where(skip, 0.0, a)
    # (A finite sum means finite entries; only an overflowing sum needs the full check.)
    if not math.isfinite(np.add.reduce(a)) and not np.isfinite(a).all():
        raise ParameterError(
            f"action must be finite (a normalized rear command in [-1, 1]), got {a.tolist()}"
        )
    return a


def check_floats_in_range(
    values: Iterable[Any], name: str, low: float, high: float, unit: str = ""
) -> tuple[float, ...]:
    """Return ``values`` as a tuple of floats, raising unless each is in ``[low, high]``.

    The same result and error as ``check_in_range`` on each value, checked in
    one vectorized pass when they all pass.

    Parameters
    ----------
    values : iterable of float
        The values to check.
    name : str
        Argument name used in the error message.
    low, high : float
        Allowed range (inclusive).
    unit : str, optional
        Unit shown in the error message.

    Returns
    -------
    tuple of float
        The values as floats.
    """
    values = tuple(values)
    if all(type(x) is float for x in values):
        a = np.array(values, dtype=float)
        if bool(np.all((a >= low) & (a <= high))):
            return values
    return tuple(check_in_range(x, name, low, high, unit) for x in values)
