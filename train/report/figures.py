"""The report's figures (PNG, matplotlib's Agg backend).

=========================  ==================================================================
:func:`figure_nrmse`       NRMSE against speed, one panel per plant condition
:func:`figure_frequency`   measured closed-loop frequency responses and the reference's
:func:`figure_bode`        the model's Bode plot of both steer paths, with and without
                           actuator dynamics (the paper's figure 11)
=========================  ==================================================================

Every figure is at most :data:`COLUMN_WIDTH` wide at :data:`DPI` (720 px), the
width of a documentation page's text column, so that it is shown at its own
size and its legend stays readable; a figure of several panels lays them out
two per row (:func:`panel_grid`), the legend in a spare cell or below.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from train.evaluation.protocol import DESIGN_SPEED
from train.report.tables import aggregate

__all__ = [
    "COLUMN_WIDTH",
    "DPI",
    "color_map",
    "figure_bode",
    "figure_frequency",
    "figure_nrmse",
    "panel_grid",
    "pyplot",
    "shared_legend",
]

COLUMN_WIDTH = 7.2
"""Width of every report figure [in]: 720 px at :data:`DPI`, inside a 736 px text column."""

DPI = 100
"""Resolution of the report's PNG files [dots per inch]."""


def pyplot() -> Any:
    """Return ``matplotlib.pyplot`` on the Agg backend (files, no window)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def panel_grid(n: int, panel_height: float, **kwargs: Any) -> tuple[Any, list[Any], Any]:
    """Return a figure of ``n`` panels, two per row, :data:`COLUMN_WIDTH` wide.

    Parameters
    ----------
    n : int
        Number of panels (one: a single panel across the width).
    panel_height : float
        Height of a row of panels [in].
    **kwargs
        Passed to ``pyplot.subplots`` (``sharex``, ``sharey``).

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : list of Axes
        The ``n`` panels, row by row.
    spare : Axes or None
        The empty cell after an odd number (> 1) of panels, turned off, for the
        legend; None when there is none.
    """
    plt = pyplot()
    cols = 1 if n == 1 else 2
    rows = -(-n // cols)
    fig, grid = plt.subplots(
        rows, cols, figsize=(COLUMN_WIDTH, panel_height * rows), squeeze=False, **kwargs
    )
    cells = [ax for row in grid for ax in row]
    spare = None
    for ax in cells[n:]:
        ax.set_axis_off()
        spare = ax
    return fig, cells[:n], spare


def shared_legend(fig: Any, axes: list[Any], spare: Any, fontsize: float = 7) -> float:
    """Draw one legend for all panels: in the spare cell, or below the panels.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    axes : list of Axes
        The panels; the first one's handles and labels are used.
    spare : Axes or None
        The spare cell of :func:`panel_grid`, if any.
    fontsize : float, optional
        Legend font size [pt].

    Returns
    -------
    float
        The fraction of the figure's height left free at the bottom for the
        legend (0 when it sits in the spare cell), for ``tight_layout(rect=...)``.
    """
    handles, labels = axes[0].get_legend_handles_labels()
    if not handles:
        return 0.0
    if spare is not None:
        spare.legend(handles, labels, loc="center", fontsize=fontsize, ncol=2, frameon=False)
        return 0.0
    ncol = 4
    rows = -(-len(labels) // ncol)
    height = (0.18 * rows + 0.15) / fig.get_figheight()
    fig.legend(
        handles, labels, loc="lower center", ncol=ncol, fontsize=fontsize, frameon=False,
        bbox_to_anchor=(0.5, 0.0),
    )  # fmt: skip
    return height


def color_map(labels: Sequence[str]) -> dict[str, Any]:
    """Return a color per label, in order: tab10, then tab20's light shades (20 distinct)."""
    plt = pyplot()
    dark, light = plt.get_cmap("tab10"), plt.get_cmap("tab20")
    return {
        label: dark(i) if i < 10 else light((2 * (i - 10) + 1) % 20)
        for i, label in enumerate(labels)
    }


def figure_nrmse(
    rows: list[dict[str, Any]],
    policies: Sequence[str],
    maneuver: str,
    conditions: Sequence[str],
    groups: dict[str, str],
    path: Path,
) -> bool:
    """Plot NRMSE [%] against speed per controller, one panel per plant condition.

    Parameters
    ----------
    rows : list of dict
        ``metrics.csv`` rows.
    policies : sequence of str
        Controllers (group names where runs are grouped), in order.
    maneuver : str
        The maneuver.
    conditions : sequence of str
        Plant conditions, one panel each.
    groups : dict
        Policy label -> group name (:func:`~train.report.tables.aggregate`).
    path : Path
        PNG file.

    Returns
    -------
    bool
        False (nothing written) when the maneuver has no rows.
    """
    plt = pyplot()
    sel = [r for r in rows if r["maneuver"] == maneuver]
    if not sel:
        return False
    agg = aggregate(sel, "nrmse", ("policy", "condition", "speed"), groups)
    colors = color_map(policies)
    fig, axes, spare = panel_grid(len(conditions), 3.0)
    for ax, condition in zip(axes, conditions, strict=True):
        for label in policies:
            pts = sorted((k[2], v) for k, v in agg.items() if k[0] == label and k[1] == condition)
            if not pts:
                continue
            u = np.array([p[0] for p in pts])
            m = np.array([100 * p[1].mean for p in pts])
            h = np.array([100 * p[1].half_width for p in pts])
            ax.plot(u, m, "o-", ms=3, color=colors[label], label=label)
            if np.isfinite(h).any():
                ax.fill_between(u, m - h, m + h, color=colors[label], alpha=0.15, lw=0)
        ax.axvline(DESIGN_SPEED, color="grey", ls=":", lw=1)
        # Log scale for values spanning decades (nominal: DAC at its design
        # speed), linear otherwise, where the intervals show whole.
        values = [100 * v.mean for k, v in agg.items() if k[1] == condition and v.mean > 0]
        if values and max(values) / min(values) > 30:
            ax.set_yscale("log")
        else:
            ax.set_ylim(bottom=0)
        ax.set_xlabel("speed [m/s] (dotted: design)", fontsize=8)
        ax.set_ylabel("yaw-rate NRMSE [%]", fontsize=8)
        ax.set_title(condition, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, which="both", alpha=0.3)
    bottom = shared_legend(fig, axes, spare)
    fig.suptitle(f"NRMSE against the reference model: {maneuver}", fontsize=10)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True


def figure_bode(vehicle_name: str, speed: float, path: Path) -> None:
    """Plot the model's Bode diagram, command -> yaw rate, of both steer paths.

    Parameters
    ----------
    vehicle_name : str
        Catalogue car.
    speed : float
        Speed [m/s].
    path : Path
        PNG file.
    """
    import control

    from irs_gym.catalogue import get_vehicle
    from irs_gym.dynamics import plant_transfer_function

    plt = pyplot()
    vehicle = get_vehicle(vehicle_name)
    omega = np.logspace(-1, 2.5, 300)
    fig, (ax_mag, ax_ph) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH, 5), sharex=True)
    for axle, color in (("front", "C0"), ("rear", "C3")):
        for actuator in (True, False):
            tf = plant_transfer_function(vehicle, speed, axle, actuator=actuator)
            mag, phase, _ = control.frequency_response(tf, omega)
            style = "-" if actuator else "--"
            label = f"{axle} command, {'with' if actuator else 'without'} actuator dynamics"
            f = omega / (2 * np.pi)
            ax_mag.semilogx(f, 20 * np.log10(np.abs(mag)), style, color=color, label=label)
            deg = np.degrees(np.unwrap(phase))
            # One branch for every curve: the low-frequency phase in (-270, 90]
            # deg (the rear path's negative DC gain shows as -180, not +180).
            deg -= 360.0 * np.ceil((deg[0] - 90.0) / 360.0)
            ax_ph.semilogx(f, deg, style, color=color)
    ax_mag.set_ylabel("|r / command| [dB (rad/s)/V]")
    ax_ph.set_ylabel("phase [deg]")
    ax_ph.set_xlabel("frequency [Hz]")
    ax_mag.legend(fontsize=7)
    ax_mag.set_title(f"{vehicle.name} at {speed:g} m/s: command -> yaw rate (1st-order Pade delay)")
    for a in (ax_mag, ax_ph):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def figure_frequency(
    responses: list[dict[str, Any]],
    policies: Sequence[str],
    condition: str,
    speed: float,
    path: Path,
) -> bool:
    """Plot the measured closed-loop responses (first seed) against the reference's.

    Parameters
    ----------
    responses : list of dict
        ``frequency_response.csv`` rows.
    policies : sequence of str
        Controllers, in order.
    condition : str
        Plant condition.
    speed : float
        Speed [m/s].
    path : Path
        PNG file.

    Returns
    -------
    bool
        False (nothing written) when there is nothing to plot.
    """
    plt = pyplot()
    sel = [
        r
        for r in responses
        if r["condition"] == condition and r["speed"] == speed and r["seed"] == responses[0]["seed"]
    ]
    if not sel:
        return False
    colors = color_map(policies)
    fig, (ax_mag, ax_ph) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH, 5.6), sharex=True)
    ref = sorted((r["frequency_hz"], r) for r in sel if r["policy"] == sel[0]["policy"])
    f = [p[0] for p in ref]
    ax_mag.semilogx(
        f, [p[1]["reference_gain_db"] for p in ref], "k--", lw=1.5, label="reference", zorder=5
    )
    ax_ph.semilogx(f, [p[1]["reference_phase_deg"] for p in ref], "k--", lw=1.5, zorder=5)
    for label in policies:
        pts = sorted((r["frequency_hz"], r) for r in sel if r["policy"] == label)
        if not pts:
            continue
        f = [p[0] for p in pts]
        ax_mag.semilogx(
            f, [p[1]["gain_db"] for p in pts], "o-", ms=3, color=colors[label], label=label
        )
        phase = np.unwrap(np.radians([p[1]["phase_deg"] for p in pts]))
        ax_ph.semilogx(f, np.degrees(phase), "o-", ms=3, color=colors[label])
    ax_mag.set_ylabel("|r / front command| [dB (rad/s)/V]")
    ax_ph.set_ylabel("phase [deg]")
    ax_ph.set_xlabel("frequency [Hz]")
    ax_mag.legend(fontsize=7, ncol=3)
    ax_mag.set_title(f"closed loop measured on the env: {condition}, {speed:g} m/s, first seed")
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    ax_ph.xaxis.set_major_locator(FixedLocator([0.125, 0.25, 0.5, 1, 2, 4, 6]))
    ax_ph.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    ax_ph.xaxis.set_minor_formatter(NullFormatter())
    for a in (ax_mag, ax_ph):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True
