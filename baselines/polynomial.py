"""Polynomial algebra of the controller designs: pure math, no Gymnasium.

Polynomials are 1-D coefficient arrays, highest power first (the convention
of :func:`numpy.polyval`, python-control and SciPy), in the Laplace variable
``s`` (or ``z``). Coefficients of polynomials in ``s`` span many decades, so
divisions and root comparisons are done in frequency-scaled coordinates
(:func:`scale_variable`, :func:`frequency_scale`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.errors import ModelFollowingError

__all__ = [
    "Poly",
    "add_rational",
    "as_poly",
    "cancel_common_roots",
    "common_roots",
    "degree",
    "exact_divide",
    "frequency_scale",
    "pair_conjugates",
    "poly_from_roots",
    "scale_variable",
    "trim",
]

Poly = NDArray[np.float64]
"""Polynomial coefficients, highest power first."""


def as_poly(p: ArrayLike, name: str) -> Poly:
    """Validate a coefficient array and :func:`trim` it.

    Parameters
    ----------
    p : array_like
        Coefficients, highest power first.
    name : str
        Name used in the error message.

    Returns
    -------
    ndarray
        The trimmed float coefficients.

    Raises
    ------
    ValueError
        If ``p`` is not a non-empty 1-D array of finite numbers.
    """
    arr = np.atleast_1d(np.asarray(p, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D coefficient array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must have finite coefficients, got {arr}")
    return trim(arr)


def trim(p: ArrayLike, rtol: float = 0.0) -> Poly:
    """Drop leading coefficients that are zero (or negligible against the largest one).

    Coefficients of polynomials in ``s`` span many decades (a degree-8
    polynomial with roots near 100 1/s has a constant term near 1e16), so the
    default drops exact zeros only.

    Parameters
    ----------
    p : array_like
        Coefficients, highest power first.
    rtol : float, optional
        A leading coefficient ``<= rtol * max|p|`` is dropped (0: exact zeros).

    Returns
    -------
    ndarray
        The trimmed coefficients (``[0.]`` for the zero polynomial).
    """
    arr = np.atleast_1d(np.asarray(p, dtype=float))
    scale = np.max(np.abs(arr)) if arr.size else 0.0
    if scale == 0.0:
        return np.zeros(1)
    nonzero = np.flatnonzero(np.abs(arr) > rtol * scale)
    if nonzero.size == 0:
        return np.zeros(1)
    return arr[nonzero[0] :].copy()


def degree(p: ArrayLike) -> int:
    """Degree of a polynomial after :func:`trim` (0 for a constant).

    Parameters
    ----------
    p : array_like
        Coefficients, highest power first.

    Returns
    -------
    int
        The degree.
    """
    return trim(p).size - 1


def poly_from_roots(roots: ArrayLike, gain: float = 1.0) -> Poly:
    """Real polynomial ``gain * prod(s - root)``.

    Parameters
    ----------
    roots : array_like of complex
        Roots; complex ones must come in conjugate pairs.
    gain : float, optional
        Leading coefficient.

    Returns
    -------
    ndarray
        Real coefficients, highest power first.

    Raises
    ------
    ValueError
        If the roots do not give a real polynomial (unpaired complex roots).
    """
    r = np.atleast_1d(np.asarray(roots, dtype=complex))
    if r.size == 0:
        return np.array([float(gain)])
    coeffs = np.poly(r) * gain
    scale = max(1.0, float(np.max(np.abs(coeffs))))
    if np.max(np.abs(coeffs.imag)) > 1e-8 * scale:
        raise ValueError(f"roots {r} do not form a real polynomial (unpaired complex roots)")
    return coeffs.real.copy()


def scale_variable(p: ArrayLike, w: float) -> Poly:
    """Coefficients of ``p(w x)`` as a polynomial in ``x``.

    Frequency scaling: with ``s = w x`` and ``w`` near the size of the roots,
    the coefficients of every factor are of order one, which keeps Sylvester
    solves and polynomial divisions well conditioned.

    Parameters
    ----------
    p : array_like
        Coefficients in ``s``, highest power first.
    w : float
        Scale [1/s], > 0.

    Returns
    -------
    ndarray
        Coefficients in ``x``, highest power first.
    """
    arr = np.atleast_1d(np.asarray(p, dtype=float))
    powers = np.arange(arr.size - 1, -1, -1)
    return arr * float(w) ** powers


def frequency_scale(*polys: ArrayLike) -> float:
    """Geometric mean of the magnitudes of the nonzero roots of ``polys`` [1/s].

    Parameters
    ----------
    *polys : array_like
        Coefficients, highest power first.

    Returns
    -------
    float
        The scale (1.0 when no polynomial has a nonzero root).
    """
    mags = []
    for p in polys:
        q = trim(p)
        if q.size > 1:
            r = np.abs(np.roots(q))
            mags.extend(r[r > 0])
    return float(np.exp(np.mean(np.log(mags)))) if mags else 1.0


def exact_divide(num: ArrayLike, den: ArrayLike, what: str, rtol: float = 1e-6) -> Poly:
    """Divide two polynomials that must divide exactly.

    The division is done in frequency-scaled coordinates (see
    :func:`scale_variable`), where the remainder test is meaningful.

    Parameters
    ----------
    num, den : array_like
        Dividend and divisor, highest power first.
    what : str
        Description used in the error message.
    rtol : float, optional
        Largest remainder allowed, relative to ``max|num|`` in scaled coordinates.

    Returns
    -------
    ndarray
        The quotient.

    Raises
    ------
    ModelFollowingError
        If ``den`` does not divide ``num``.
    """
    n, d = as_poly(num, "num"), as_poly(den, "den")
    w = frequency_scale(n, d)
    ns, ds = scale_variable(n, w), scale_variable(d, w)
    q, r = np.polydiv(ns, ds)
    if np.max(np.abs(r)) > rtol * np.max(np.abs(ns)):
        raise ModelFollowingError(
            f"{what}: the roots {np.roots(d)} are not among the roots {np.roots(n)}"
        )
    return scale_variable(trim(q), 1.0 / w)


def _root_distance_tol(x: complex, y: complex, rtol: float) -> bool:
    return abs(x - y) <= rtol * max(1.0, abs(x), abs(y))


def common_roots(a: ArrayLike, b: ArrayLike, rtol: float = 1e-3) -> NDArray[np.complex128]:
    """Roots that ``a`` and ``b`` share, to a relative tolerance.

    Two roots ``x`` and ``y`` count as common when ``|x - y| <= rtol *
    max(1, |x|, |y|)`` [the unit of the roots, e.g. 1/s]. Each root of ``a``
    is paired with at most one root of ``b``.

    Parameters
    ----------
    a, b : array_like
        Coefficients, highest power first.
    rtol : float, optional
        Relative tolerance.

    Returns
    -------
    ndarray of complex
        The shared roots (as roots of ``a``).
    """
    ra = np.roots(as_poly(a, "a")) if degree(a) > 0 else np.array([], complex)
    rb = list(np.roots(as_poly(b, "b"))) if degree(b) > 0 else []
    shared = []
    for x in ra:
        for j, y in enumerate(rb):
            if _root_distance_tol(x, y, rtol):
                shared.append(x)
                del rb[j]
                break
    return np.array(shared, dtype=complex)


def cancel_common_roots(num: ArrayLike, den: ArrayLike, rtol: float = 1e-6) -> tuple[Poly, Poly]:
    """Cancel the roots a numerator and a denominator share.

    Parameters
    ----------
    num, den : array_like
        Transfer-function numerator and denominator, highest power first.
    rtol : float, optional
        Relative root-distance tolerance (see :func:`common_roots`).

    Returns
    -------
    num, den : ndarray
        The reduced polynomials; ``den`` is made monic (the gain moves to ``num``).
    """
    n, d = as_poly(num, "num"), as_poly(den, "den")
    zn = list(np.roots(n)) if n.size > 1 else []
    zd = list(np.roots(d)) if d.size > 1 else []
    keep_n = []
    for x in zn:
        for j, y in enumerate(zd):
            if _root_distance_tol(x, y, rtol):
                del zd[j]
                break
        else:
            keep_n.append(x)
    return (
        poly_from_roots(pair_conjugates(keep_n), n[0] / d[0]),
        poly_from_roots(pair_conjugates(zd)),
    )


def add_rational(
    n1: ArrayLike, d1: ArrayLike, n2: ArrayLike, d2: ArrayLike, rtol: float = 1e-6
) -> tuple[Poly, Poly]:
    """Sum ``n1 / d1 + n2 / d2`` over the least common denominator.

    The denominators' shared roots (see :func:`common_roots`) are counted
    once, then the result is reduced with :func:`cancel_common_roots`.

    Parameters
    ----------
    n1, d1, n2, d2 : array_like
        Numerators and denominators, highest power first.
    rtol : float, optional
        Relative root-distance tolerance.

    Returns
    -------
    num, den : ndarray
        The reduced sum (``den`` monic).
    """
    d1, d2 = as_poly(d1, "d1"), as_poly(d2, "d2")
    g = poly_from_roots(pair_conjugates(list(common_roots(d1, d2, rtol))))
    q1 = exact_divide(d1, g, "common factor of d1")
    q2 = exact_divide(d2, g, "common factor of d2")
    num = np.polyadd(np.convolve(as_poly(n1, "n1"), q2), np.convolve(as_poly(n2, "n2"), q1))
    return cancel_common_roots(num, np.convolve(d1, q2), rtol)


def pair_conjugates(roots: Sequence[complex]) -> NDArray[np.complex128]:
    """Snap near-real roots to the real axis and make complex pairs exact conjugates.

    So that :func:`poly_from_roots` yields a real polynomial after a cancellation.

    Parameters
    ----------
    roots : sequence of complex
        Roots, complex ones in (near-)conjugate pairs.

    Returns
    -------
    ndarray of complex
        The cleaned roots.

    Raises
    ------
    ValueError
        If a complex root has no conjugate partner.
    """
    out = []
    pending = [complex(r) for r in roots]
    while pending:
        x = pending.pop(0)
        if abs(x.imag) <= 1e-7 * max(1.0, abs(x)):
            out.append(complex(x.real, 0.0))
            continue
        j = int(np.argmin([abs(y - x.conjugate()) for y in pending])) if pending else -1
        if j < 0:
            raise ValueError(f"complex root {x} has no conjugate partner")
        y = pending.pop(j)
        mean = 0.5 * (x + y.conjugate())
        out.extend([mean, mean.conjugate()])
    return np.array(out, dtype=complex)


# --------------------------------------------------------------------------
# Sylvester matrix and the Diophantine equation
