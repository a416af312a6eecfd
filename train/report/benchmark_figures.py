"""The benchmark's figures: performance profiles, learning curves, tracking-error traces.

=================================  ===========================================================
:func:`figure_profiles`            fraction of runs with NRMSE at most ``tau``, per condition
:func:`figure_learning_curves`     evaluation NRMSE against env steps, each training seed
:func:`figure_error_traces`        the tracking error ``r - r_ref`` against time
=================================  ===========================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from train.evaluation.protocol import DESIGN_SPEED
from train.report.figures import COLUMN_WIDTH, DPI, color_map, panel_grid, pyplot, shared_legend
from train.report.statistics import performance_profile

__all__ = [
    "figure_error_traces",
    "figure_learning_curves",
    "figure_profiles",
    "read_learning_curve",
]


def figure_profiles(
    rows: list[dict[str, Any]],
    groups: dict[str, str],
    learned: Sequence[str],
    path: Path,
    oracles: Sequence[str] = (),
) -> bool:
    """Plot the performance profiles: one panel per plant condition.

    Parameters
    ----------
    rows : list of dict
        ``metrics.csv`` rows.
    groups : dict of str to str
        Run label -> reported name.
    learned : sequence of str
        Reported names of the learned controllers (drawn thick).
    path : Path
        PNG file.
    oracles : sequence of str, optional
        Reported names of the oracle bounds (drawn grey and dashed: a bound,
        not a contender).

    Returns
    -------
    bool
        False (nothing written) without rows.
    """
    if not rows:
        return False
    plt = pyplot()
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    names = list(dict.fromkeys(groups.get(r["policy"], r["policy"]) for r in rows))
    # The classical controllers in the palette, the learned ones in black and
    # strong shades on top of them.
    classical = [n for n in names if n not in learned and n not in oracles]
    colors = color_map(classical)
    colors.update({n: "dimgray" for n in names if n in oracles})
    strong = ("black", "crimson", "darkblue", "darkgreen", "darkorange")
    colors.update(
        {n: strong[i % len(strong)] for i, n in enumerate(x for x in names if x in learned)}
    )
    fig, axes, spare = panel_grid(len(conditions), 3.0)
    for ax, condition in zip(axes, conditions, strict=True):
        # tau over this condition's scores: from the best run to the worst.
        scores = [
            100 * float(r["nrmse"])
            for r in rows
            if r["condition"] == condition and np.isfinite(float(r["nrmse"]))
        ]
        low, high = max(min(scores, default=1.0), 1e-4), max(max(scores, default=1.0), 1e-3)
        taus = np.logspace(np.log10(low) - 0.05, np.log10(high) + 0.05, 300)
        for name in names:
            vals = [
                100 * float(r["nrmse"])
                for r in rows
                if r["condition"] == condition and groups.get(r["policy"], r["policy"]) == name
            ]
            if vals:
                ax.plot(
                    taus, performance_profile(vals, taus), color=colors[name],
                    lw=2.2 if name in learned else 1.0, label=name,
                    ls="--" if name in oracles else "-",
                )  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("tau: NRMSE [%]", fontsize=8)
        ax.set_ylabel("fraction of runs <= tau", fontsize=8)
        ax.set_title(condition, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, which="both", alpha=0.3)
    bottom = shared_legend(fig, axes, spare)
    fig.suptitle("performance profiles (higher and further left is better)", fontsize=10)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True


def read_learning_curve(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Return a run's evaluation steps and mean NRMSE, every session in order.

    Parameters
    ----------
    run_dir : str or Path
        A run folder (``evaluations.npz``, ``evaluations_<k>.npz``).

    Returns
    -------
    steps, nrmse : ndarray
        Env steps of each evaluation and the mean NRMSE of its episodes
        (empty when the run logged none).
    """
    files = sorted(
        Path(run_dir).glob("evaluations*.npz"),
        key=lambda p: int(p.stem.split("_")[-1]) if "_" in p.stem else 0,
    )
    steps, nrmse = [], []
    for f in files:
        with np.load(f) as data:
            if "nrmse" not in data.files or not data["nrmse"].size:
                continue
            steps.extend(data["timesteps"][: len(data["nrmse"])].tolist())
            nrmse.extend(np.nanmean(data["nrmse"], axis=1).tolist())
    return np.array(steps), np.array(nrmse)


def figure_learning_curves(runs: dict[str, tuple[str, Path]], path: Path) -> bool:
    """Plot evaluation NRMSE against env steps: one panel per algorithm, a line per seed.

    Parameters
    ----------
    runs : dict
        Run label -> (reported name, run folder).
    path : Path
        PNG file.

    Returns
    -------
    bool
        False (nothing written) when no run logged a learning curve.
    """
    curves = {label: (name, *read_learning_curve(d)) for label, (name, d) in runs.items()}
    curves = {k: v for k, v in curves.items() if v[1].size}
    if not curves:
        return False
    plt = pyplot()
    names = list(dict.fromkeys(v[0] for v in curves.values()))
    fig, axes, _ = panel_grid(len(names), 3.0)
    for ax, name in zip(axes, names, strict=True):
        for label, (who, steps, nrmse) in curves.items():
            if who == name:
                ax.plot(steps, 100 * nrmse, marker="o", ms=3, lw=1.2, label=label)
        ax.set_title(name)
        ax.set_xlabel("env steps")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("evaluation NRMSE [%]")
    fig.suptitle("learning curves (the training's evaluation episodes, sine)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True


def figure_error_traces(
    traces: list[dict[str, Any]],
    policies: Sequence[str],
    maneuver: str,
    condition: str,
    path: Path,
) -> bool:
    """Plot the tracking error ``r - r_ref`` against time: a row per controller, a column per speed.

    Parameters
    ----------
    traces : list of dict
        ``traces.csv`` rows.
    policies : sequence of str
        Controllers, in order.
    maneuver, condition : str
        The cell to plot.
    path : Path
        PNG file.

    Returns
    -------
    bool
        False (nothing written) when there is nothing to plot.
    """
    # The cell's samples per (controller, speed), in one pass over the traces.
    series: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for r in traces:
        if r["maneuver"] == maneuver and r["condition"] == condition:
            series.setdefault((r["policy"], r["speed"]), []).append(r)
    speeds = sorted({speed for _, speed in series})
    labels = [p for p in policies if any(who == p for who, _ in series)]
    if not series or not labels:
        return False
    # A strip chart per speed: controller k's error drawn about the offset
    # -k * spacing, on one scale for all (the larger error is the larger wiggle).
    errors = {
        key: (
            np.array([r["time"] for r in sel]),
            np.array([r["yaw_rate"] - r["yaw_rate_ref"] for r in sel]),
        )
        for key, sel in series.items()
    }
    peak = max((float(np.max(np.abs(e))) for _, e in errors.values() if e.size), default=1.0)
    spacing = 2.2 * max(peak, 1e-6)
    plt = pyplot()
    fig, axes = plt.subplots(
        1, len(speeds), figsize=(COLUMN_WIDTH, 0.4 * len(labels) + 1.4), sharey=True,
        squeeze=False,
    )  # fmt: skip
    offsets = -spacing * np.arange(len(labels))
    for ax, speed in zip(axes[0], speeds, strict=True):
        for k, label in enumerate(labels):
            t, err = errors.get((label, speed), (np.zeros(0), np.zeros(0)))
            ax.axhline(offsets[k], color="0.75", lw=0.5)
            ax.plot(t, offsets[k] + err, lw=0.8, color="C0" if k % 2 == 0 else "C3")
        ax.set_title(f"{speed:g} m/s" + (" (design)" if speed == DESIGN_SPEED else ""), fontsize=9)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][0].set_yticks(offsets, labels, fontsize=7)
    axes[0][0].set_ylim(offsets[-1] - spacing / 2, spacing / 2)
    fig.suptitle(
        f"tracking error r - r_ref: {maneuver}, {condition} (first car);\n"
        f"one row per controller, row spacing {spacing:.3g} rad/s",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True
