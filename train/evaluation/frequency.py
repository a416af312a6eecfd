"""Closed-loop frequency score: front command -> yaw rate, measured on the env.

Every controller, scripted or learned, runs in the env while the driver
steers a multisine: ``K`` sines at the frequencies of
:data:`FREQUENCIES_HZ`, all whole multiples of 0.125 Hz, each of amplitude
``amplitude`` (default 0.04 V) with Schroeder phases (``phi_k = -pi k (k -
1) / K``, a low crest factor, so that the rate limits stay idle). It is a
stepped sine with every step at once: after a 2 s settling time, one
8 s window holds a whole number of periods of every component, and a least-
squares fit of all the sines (and a constant) to the front command, to the
true yaw rate and to the reference model's yaw rate gives their complex
amplitudes. The closed loop's response is ``H(jw) = R(jw) / F(jw)`` and the
reference's ``H_ref(jw) = R_ref(jw) / F(jw)``, both from the same episode; the
zero-order hold of the command is divided out, as in
:func:`irs_gym.analysis.frequency_response.stepped_sine_response`.

Score, per controller, speed, plant condition and seed:

==========================  ======  ======================================================
column                      unit    definition
==========================  ======  ======================================================
``gain_error_db_<f>hz``     dB      ``20 log10 |H / H_ref|`` at f = 0.5, 1, 2 Hz
``phase_error_deg_<f>hz``   deg     ``angle(H / H_ref)`` (wrapped to +-180) at f
``bandwidth_hz``            Hz      first frequency where ``|H|`` falls 3 dB below
                                    ``|H(0.125 Hz)|`` (log-interpolated; NaN above 6 Hz)
``reference_bandwidth_hz``  Hz      the same for ``H_ref``
==========================  ======  ======================================================
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from irs_gym.envs.drivers import SumOfSinesDriver
from train.evaluation.rollout import rollout

__all__ = [
    "FREQUENCIES_HZ",
    "FREQUENCY_COLUMNS",
    "SCORE_FREQUENCIES_HZ",
    "bandwidth",
    "fit_sines",
    "frequency_score",
    "measure_closed_loop",
    "multisine_driver",
]

FREQUENCIES_HZ: tuple[float, ...] = (
    0.125, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0,
)  # fmt: skip
"""Multisine frequencies [Hz], whole multiples of 0.125 Hz."""

SCORE_FREQUENCIES_HZ: tuple[float, ...] = (0.5, 1.0, 2.0)
"""Frequencies of the gain and phase errors [Hz]."""

SETTLE_TIME = 2.0
"""Transient allowance before the measurement window [s]."""

WINDOW = 8.0
"""Measurement window [s]: one period of 0.125 Hz."""

FREQUENCY_COLUMNS: dict[str, str] = {
    **{
        f"gain_error_db_{f:g}hz": f"20 log10 |H / H_ref| at {f:g} Hz [dB]"
        for f in SCORE_FREQUENCIES_HZ
    },
    **{
        f"phase_error_deg_{f:g}hz": f"angle(H / H_ref) at {f:g} Hz [deg]"
        for f in SCORE_FREQUENCIES_HZ
    },
    "bandwidth_hz": "-3 dB bandwidth of the closed loop front command -> yaw rate [Hz]",
    "reference_bandwidth_hz": "-3 dB bandwidth of the reference model [Hz]",
}
"""Score column -> description (with unit)."""


def multisine_driver(amplitude: float = 0.04) -> SumOfSinesDriver:
    """Return the measurement driver: Schroeder-phased sines at :data:`FREQUENCIES_HZ`.

    Parameters
    ----------
    amplitude : float, optional
        Amplitude of each sine [V]. Default 0.04.

    Returns
    -------
    SumOfSinesDriver
        The driver.
    """
    k = len(FREQUENCIES_HZ)
    phases = tuple(-math.pi * i * (i - 1) / k for i in range(1, k + 1))
    return SumOfSinesDriver(amplitudes=(amplitude,) * k, frequencies=FREQUENCIES_HZ, phases=phases)


def fit_sines(
    t: NDArray[np.float64], x: NDArray[np.float64], frequencies_hz: NDArray[np.float64]
) -> NDArray[np.complex128]:
    """Complex amplitudes ``X_k`` with ``x(t) ~ sum_k Re(X_k exp(j w_k t)) + c`` (least squares).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    x : ndarray, shape (n,) or (n, m)
        Samples (columns fitted independently).
    frequencies_hz : ndarray, shape (k,)
        Frequencies [Hz].

    Returns
    -------
    ndarray of complex, shape (k,) or (k, m)
        The amplitudes.
    """
    w = 2 * math.pi * np.asarray(frequencies_hz, dtype=float)
    phase = np.outer(t, w)
    basis = np.column_stack([np.cos(phase), np.sin(phase), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, x, rcond=None)[0]
    k = w.size
    return coef[:k] - 1j * coef[k : 2 * k]


def bandwidth(frequencies_hz: NDArray[np.float64], response: NDArray[np.complex128]) -> float:
    """First frequency where ``|response|`` is 3 dB below its value at the lowest frequency.

    Parameters
    ----------
    frequencies_hz : ndarray, shape (k,)
        Increasing frequencies [Hz].
    response : ndarray of complex, shape (k,)
        Frequency response.

    Returns
    -------
    float
        The bandwidth [Hz], log-log interpolated between grid points; NaN if
        the magnitude never falls that far on the grid.
    """
    db = 20 * np.log10(np.abs(response))
    drop = db[0] - db
    below = np.flatnonzero(drop >= 3.0)
    if below.size == 0:
        return float("nan")
    i = int(below[0])
    if i == 0:
        return float(frequencies_hz[0])
    lf = np.log10(frequencies_hz[i - 1 : i + 1])
    d0, d1 = drop[i - 1], drop[i]
    return float(10 ** (lf[0] + (3.0 - d0) / (d1 - d0) * (lf[1] - lf[0])))


def measure_closed_loop(
    policy: Any, venv: Any, seed: int | list[int]
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Measure ``H`` and ``H_ref`` of every env of a vector env driven by :func:`multisine_driver`.

    Parameters
    ----------
    policy : object
        The controller (``predict`` interface).
    venv : gymnasium.vector.VectorEnv
        Native vector env with ``driver=multisine_driver(...)`` and
        ``episode_length >= SETTLE_TIME + WINDOW``.
    seed : int or list of int
        Reset seed(s).

    Returns
    -------
    H, H_ref : ndarray of complex, shape (k, n_envs)
        Closed-loop and reference responses [(rad/s)/V] at :data:`FREQUENCIES_HZ`.
    """
    traj = rollout(policy, venv, seed)
    dt = float(venv.unwrapped.config.control_period)
    steps = traj.valid.shape[0]
    first = round(SETTLE_TIME / dt)
    count = round(WINDOW / dt)
    if steps < first + count or not traj.valid[first : first + count].all():
        raise ValueError(
            f"the frequency measurement needs {SETTLE_TIME + WINDOW:g} s episodes "
            "that do not end early"
        )
    sl = slice(first, first + count)
    k = np.arange(first, first + count)
    f = np.asarray(FREQUENCIES_HZ)
    u = fit_sines(k * dt, traj.signals["front_cmd"][sl], f)
    # Outputs are sampled at the end of each held step.
    y = fit_sines((k + 1) * dt, traj.signals["yaw_rate"][sl], f)
    y_ref = fit_sines((k + 1) * dt, traj.signals["yaw_rate_ref"][sl], f)
    x = (2 * math.pi * f * dt / 2)[:, None]
    hold = np.exp(-1j * x) * np.sin(x) / x
    return y / u / hold, y_ref / u / hold


def frequency_score(h: NDArray[np.complex128], h_ref: NDArray[np.complex128]) -> dict[str, float]:
    """Compute the score columns of :data:`FREQUENCY_COLUMNS` for one measured response.

    Parameters
    ----------
    h, h_ref : ndarray of complex, shape (k,)
        Closed-loop and reference responses at :data:`FREQUENCIES_HZ`.

    Returns
    -------
    dict
        Column -> value.
    """
    f = np.asarray(FREQUENCIES_HZ)
    out: dict[str, float] = {}
    ratio = h / h_ref
    for fs in SCORE_FREQUENCIES_HZ:
        i = int(np.flatnonzero(np.isclose(f, fs))[0])
        out[f"gain_error_db_{fs:g}hz"] = float(20 * np.log10(np.abs(ratio[i])))
        out[f"phase_error_deg_{fs:g}hz"] = float(np.degrees(np.angle(ratio[i])))
    out["bandwidth_hz"] = bandwidth(f, h)
    out["reference_bandwidth_hz"] = bandwidth(f, h_ref)
    return out
