"""Polynomial model-reference control (MRC) design: pure math, no Gymnasium.

The design of Astrom & Wittenmark (*Computer-Controlled Systems*, ch. 5; the
testbed paper's eqs. 25-33). Plant ``y = (B / A) u`` with ``A`` monic, model
``y_m = (B_m / A_m) u_c``, control law ``R u = T u_c - S y``:

1. split ``B = B+ B-`` into the zeros the controller may cancel (``B+``,
   monic: stable and well damped) and those it must keep (``B-``: unstable or
   poorly damped, with ``B``'s leading coefficient);
2. the model must keep ``B-``: ``B_m = B- B_m'``;
3. choose the observer polynomial ``A0`` and solve the Diophantine equation
   ``A R' + B- S = A0 A_m`` with a Sylvester-matrix solve;
4. ``R = B+ R'`` and ``T = A0 B_m'``, so that ``B T / (A R + B S) = B_m / A_m``.

Polynomials follow :mod:`baselines.polynomial` (highest power first, in ``s``).

Causality (the paper's eq. 33) with the minimal-degree solution ``deg S =
deg A - 1``::

    deg A_m - deg B_m >= deg A - deg B                   (model pole excess)
    deg A0 >= 2 deg A - deg A_m - deg B+ - 1             (observer degree)

Every infeasible design raises a subclass of
:class:`~baselines.errors.InfeasibleDesignError` (a ``ValueError``) that says
what failed and why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.errors import (
    CausalityError,
    CommonFactorError,
    InfeasibleDesignError,
    ModelFollowingError,
    UnstableCancellationError,
    UnstableClosedLoopError,
)
from baselines.polynomial import (
    Poly,
    as_poly,
    common_roots,
    degree,
    exact_divide,
    frequency_scale,
    pair_conjugates,
    poly_from_roots,
    scale_variable,
)

__all__ = [
    "MRCPolynomials",
    "mrc_design",
    "observer_degree",
    "solve_diophantine",
    "split_zeros",
    "sylvester_matrix",
]


# --------------------------------------------------------------------------
# Sylvester matrix and the Diophantine equation
# --------------------------------------------------------------------------


def sylvester_matrix(a: ArrayLike, b: ArrayLike, deg_x: int, deg_y: int) -> NDArray[np.float64]:
    """Matrix ``M`` with ``M @ [x; y] = coefficients of a x + b y``.

    ``x`` (degree ``deg_x``) and ``y`` (degree ``deg_y``) are stacked highest
    power first, as is the result, whose length is ``max(deg a + deg_x, deg b +
    deg_y) + 1``. Column ``i`` of the ``x`` block holds ``a`` shifted down by
    ``i`` places; likewise for ``y`` and ``b``. With ``deg_x = deg b - 1`` and
    ``deg_y = deg a - 1`` this is the classical (transposed) Sylvester matrix,
    singular exactly when ``a`` and ``b`` share a root.

    Parameters
    ----------
    a, b : array_like
        Coefficients, highest power first.
    deg_x, deg_y : int
        Degrees of the unknown polynomials, >= 0.

    Returns
    -------
    ndarray, shape (rows, deg_x + deg_y + 2)
        The matrix.
    """
    a, b = as_poly(a, "a"), as_poly(b, "b")
    if deg_x < 0 or deg_y < 0:
        raise CausalityError(f"unknown degrees must be >= 0, got deg_x={deg_x}, deg_y={deg_y}")
    rows = max(a.size - 1 + deg_x, b.size - 1 + deg_y) + 1
    M = np.zeros((rows, deg_x + deg_y + 2))
    # Work bottom-aligned: the last row is the s^0 coefficient.
    for i in range(deg_x + 1):
        # x_i multiplies s^(deg_x - i): a's constant term lands deg_x - i rows above the bottom.
        low = rows - 1 - (deg_x - i)
        M[low - a.size + 1 : low + 1, i] = a
    for j in range(deg_y + 1):
        low = rows - 1 - (deg_y - j)
        M[low - b.size + 1 : low + 1, deg_x + 1 + j] = b
    return M


def solve_diophantine(
    a: ArrayLike,
    b: ArrayLike,
    c: ArrayLike,
    *,
    common_factor_rtol: float = 1e-3,
) -> tuple[Poly, Poly]:
    """Minimal-degree solution of ``a x + b y = c`` with ``deg y < deg a``.

    Parameters
    ----------
    a : array_like
        Coefficients, highest power first; ``deg a >= 1``.
    b : array_like
        Coefficients, highest power first; coprime with ``a``.
    c : array_like
        Right-hand side; ``deg c >= deg a`` and ``deg c >= deg b + deg a - 1``.
    common_factor_rtol : float, optional
        Roots of ``a`` and ``b`` closer than this (relative, see
        :func:`common_roots`) count as a common factor.

    Returns
    -------
    x : ndarray
        Degree ``deg c - deg a``.
    y : ndarray
        Degree ``deg a - 1``.

    Raises
    ------
    CommonFactorError
        If ``a`` and ``b`` share a (near-)common root: then the equation has a
        solution only for special ``c`` and the controller would cancel it.
    CausalityError
        If ``c`` has too low a degree for a solution of these degrees.
    """
    a, b, c = as_poly(a, "a"), as_poly(b, "b"), as_poly(c, "c")
    na, nb, nc = a.size - 1, b.size - 1, c.size - 1
    if na < 1:
        raise CausalityError(f"a must have degree >= 1, got {a}")
    shared = common_roots(a, b, common_factor_rtol)
    if shared.size:
        raise CommonFactorError(
            f"a and b share the root(s) {np.round(shared, 6)} (relative tolerance "
            f"{common_factor_rtol:g}): they must be coprime"
        )
    deg_x, deg_y = nc - na, na - 1
    if deg_x < 0 or nb + deg_y > nc:
        raise CausalityError(
            f"deg c = {nc} is too low: need deg c >= deg a = {na} and deg c >= deg b + deg a - 1 "
            f"= {nb + na - 1}"
        )
    # Solve in the frequency-scaled variable x = s / w (well conditioned), then map back.
    w = frequency_scale(a, b, c)
    M = sylvester_matrix(scale_variable(a, w), scale_variable(b, w), deg_x, deg_y)
    rhs = np.zeros(M.shape[0])
    rhs[-c.size :] = scale_variable(c, w)
    sol = np.linalg.solve(M, rhs)
    return scale_variable(sol[: deg_x + 1], 1.0 / w), scale_variable(sol[deg_x + 1 :], 1.0 / w)


# --------------------------------------------------------------------------
# The MRC design
# --------------------------------------------------------------------------


def split_zeros(
    b: ArrayLike, *, min_damping: float = 0.5, min_decay: float = 0.0
) -> tuple[Poly, Poly]:
    """Split ``b = b_plus * b_minus`` into cancellable and kept zeros.

    A zero ``z`` is cancellable when it is stable with margin, ``Re z <
    -min_decay``, and well damped, ``-Re z / |z| >= min_damping``.

    Parameters
    ----------
    b : array_like
        Numerator coefficients, highest power first.
    min_damping : float, optional
        Smallest damping ratio of a cancellable zero [-].
    min_decay : float, optional
        Smallest decay rate ``-Re z`` of a cancellable zero [1/s].

    Returns
    -------
    b_plus : ndarray
        Monic product of the cancellable zeros.
    b_minus : ndarray
        The kept zeros, with the leading coefficient of ``b``.
    """
    b = as_poly(b, "b")
    if b.size == 1:
        return np.ones(1), b.copy()
    plus, minus = [], []
    for z in np.roots(b):
        mag = abs(z)
        ok = z.real < -min_decay and (mag == 0 or -z.real / mag >= min_damping)
        (plus if ok else minus).append(z)
    return poly_from_roots(pair_conjugates(plus)), poly_from_roots(pair_conjugates(minus), b[0])


@dataclass(frozen=True)
class MRCPolynomials:
    """Result of :func:`mrc_design`; all polynomials in ``s``, highest power first.

    Attributes
    ----------
    r, s, t : ndarray
        Control law ``R u = T u_c - S y``.
    r_prime : ndarray
        ``R'`` with ``R = B+ R'``.
    b_plus, b_minus : ndarray
        Cancelled and kept plant zeros (``B = B+ B-``).
    bm_prime : ndarray
        ``B_m'`` with ``B_m = B- B_m'``.
    a0 : ndarray
        Observer polynomial.
    closed_loop : ndarray
        ``A R + B S = B+ A0 A_m``.
    """

    r: Poly
    s: Poly
    t: Poly
    r_prime: Poly
    b_plus: Poly
    b_minus: Poly
    bm_prime: Poly
    a0: Poly
    closed_loop: Poly


def _require_stable(p: Poly, what: str, error: type[InfeasibleDesignError]) -> None:
    if p.size > 1:
        roots = np.roots(p)
        if np.any(roots.real >= 0):
            raise error(f"{what} must have all roots in the open left half plane, got {roots}")


def observer_degree(a: ArrayLike, am: ArrayLike, b_plus: ArrayLike) -> int:
    """Smallest observer degree of a causal minimal-degree design.

    ``deg A0 >= 2 deg A - deg A_m - deg B+ - 1`` (and >= 0).

    Parameters
    ----------
    a, am, b_plus : array_like
        Plant denominator, model denominator and cancelled zeros.

    Returns
    -------
    int
        The smallest admissible ``deg A0``.
    """
    return max(0, 2 * degree(a) - degree(am) - degree(b_plus) - 1)


def mrc_design(
    a: ArrayLike,
    b: ArrayLike,
    am: ArrayLike,
    bm: ArrayLike,
    a0: ArrayLike,
    *,
    b_plus: ArrayLike | None = None,
    min_damping: float = 0.5,
    common_factor_rtol: float = 1e-3,
) -> MRCPolynomials:
    """Polynomial model-reference design ``R u = T u_c - S y``.

    Parameters
    ----------
    a, b : array_like
        Plant ``B / A``; ``A`` is made monic here.
    am, bm : array_like
        Model ``B_m / A_m``; ``A_m`` is made monic here.
    a0 : array_like
        Observer polynomial (stable); made monic.
    b_plus : array_like, optional
        Zeros to cancel (monic factor of ``B``). Default: :func:`split_zeros`.
    min_damping : float, optional
        Damping limit of :func:`split_zeros`.
    common_factor_rtol : float, optional
        Tolerance of the coprimeness check of ``A`` and ``B``.

    Returns
    -------
    MRCPolynomials
        The design.

    Raises
    ------
    CommonFactorError
        ``A`` and ``B`` share a root.
    CausalityError
        The model's pole excess is below the plant's, or ``deg A0`` is too low.
    ModelFollowingError
        ``B-`` does not divide ``B_m``.
    UnstableCancellationError
        ``b_plus`` has a root with ``Re >= 0`` or does not divide ``B``.
    UnstableClosedLoopError
        ``A0`` or ``A_m`` is unstable.
    """
    a, b, am, bm, a0 = (
        as_poly(p, n) for p, n in ((a, "A"), (b, "B"), (am, "Am"), (bm, "Bm"), (a0, "A0"))
    )
    b, a = b / a[0], a / a[0]
    bm, am = bm / am[0], am / am[0]
    a0 = a0 / a0[0]
    shared = common_roots(a, b, common_factor_rtol)
    if shared.size:
        raise CommonFactorError(
            f"the plant's A and B share the root(s) {np.round(shared, 6)} (relative tolerance "
            f"{common_factor_rtol:g}): a pole-zero cancellation in the plant itself; the MRC "
            "design needs coprime A and B"
        )
    n, m = degree(a), degree(b)
    if degree(am) - degree(bm) < n - m:
        raise CausalityError(
            f"the reference model's pole excess deg Am - deg Bm = {degree(am) - degree(bm)} is "
            f"below the plant's deg A - deg B = {n - m}: T / R would be improper (eq. 33)"
        )
    _require_stable(am, "the reference model's denominator A_m", UnstableClosedLoopError)
    _require_stable(a0, "the observer polynomial A0", UnstableClosedLoopError)
    if b_plus is None:
        bp, bmin = split_zeros(b, min_damping=min_damping)
    else:
        bp = as_poly(b_plus, "b_plus")
        bp = bp / bp[0]
        _require_stable(bp, "the cancelled zeros B+", UnstableCancellationError)
        try:
            bmin = exact_divide(b, bp, "b_plus must be a factor of B")
        except ModelFollowingError as err:
            raise UnstableCancellationError(str(err)) from None
    bm_prime = exact_divide(
        bm,
        bmin,
        "the reference model must keep the plant's non-cancellable zeros B- (e.g. the delay's "
        "Pade zero)",
    )
    need = observer_degree(a, am, bp)
    if degree(a0) < need:
        raise CausalityError(
            f"deg A0 = {degree(a0)} is too low: a causal controller needs deg A0 >= 2 deg A - "
            f"deg Am - deg B+ - 1 = {need} (eq. 33)"
        )
    rhs = np.convolve(a0, am)
    r_prime, s = solve_diophantine(a, bmin, rhs, common_factor_rtol=common_factor_rtol)
    r = np.convolve(bp, r_prime)
    t = np.convolve(a0, bm_prime)
    if degree(s) > degree(r) or degree(t) > degree(r):  # pragma: no cover - implied by eq. 33
        raise CausalityError(f"deg S = {degree(s)} or deg T = {degree(t)} > deg R = {degree(r)}")
    closed = np.convolve(bp, rhs)
    return MRCPolynomials(
        r=r,
        s=s,
        t=t,
        r_prime=r_prime,
        b_plus=bp,
        b_minus=bmin,
        bm_prime=bm_prime,
        a0=a0,
        closed_loop=closed,
    )
