"""Benchmark report from an ``irs-eval`` output folder: ``report.md`` and ``report.html``.

:func:`build_report` reads the folder's tables (``metrics.csv``,
``metrics.json``, ``frequency.csv``, ``frequency_response.csv``,
``traces.csv``, ``cars.csv`` and, when ``irs-bench`` wrote it,
``bench.json``) and writes, next to them:

- ``figures/*.png``: the yaw-rate traces of every controller against the
  reference model at the trace speeds (the paper's figures 13-17), the
  NRMSE against speed for every controller (nominal and as-built panels,
  one figure per maneuver), the measured closed-loop frequency responses,
  and the model's Bode plot of both steer paths with and without actuator
  dynamics (the paper's figure 11);
- ``report.md``: the tables (NRMSE per controller x speed x plant
  condition, a summary per maneuver, the frequency score, the saturation /
  rate-limit / belt metrics, and, when the folder has ``scale_transfer.json``,
  the scale transfer to the full-size twins with the nonlinear-range
  similitude study), the figures, the settings, seeds, versions and git
  commit;
- ``report.html``: the same, self-contained (figures embedded as base64 PNG).

Means over several seeds come with 95 % confidence intervals (Student-t
across seeds). When ``bench.json`` groups several trained runs under one
name (``irs-bench --full``: one run per training seed), the group's value
is the mean over its runs, each run first averaged over the evaluation
seeds, and the interval is across training seeds.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from irs_gym.validation import ParameterError
from train.frequency import FREQUENCY_COLUMNS
from train.protocol import DESIGN_SPEED

__all__ = [
    "Aggregate",
    "aggregate",
    "build_report",
    "format_ci",
    "format_percent",
    "markdown_table",
    "read_csv",
]


# ------------------------------------------------------------------ reading


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a results CSV: numbers become floats, ``True``/``False`` bools, empty NaN.

    Parameters
    ----------
    path : str or Path
        File.

    Returns
    -------
    list of dict
        Rows (empty if the file does not exist).
    """
    p = Path(path)
    if not p.is_file():
        return []
    rows = []
    with p.open(newline="") as handle:
        for raw in csv.DictReader(handle):
            row: dict[str, Any] = {}
            for key, value in raw.items():
                row[key] = _parse(value)
            rows.append(row)
    return rows


def _parse(value: str) -> Any:
    if value == "":
        return math.nan
    if value in ("True", "False"):
        return value == "True"
    try:
        return float(value)
    except ValueError:
        return value


# -------------------------------------------------------------- statistics


@dataclass(frozen=True)
class Aggregate:
    """Mean of a metric over units (seeds or training runs) and its 95 % interval.

    Attributes
    ----------
    mean : float
        Mean.
    half_width : float
        Half width of the 95 % Student-t interval (NaN for one unit).
    n : int
        Number of units.
    """

    mean: float
    half_width: float
    n: int


def _t_interval(values: Sequence[float]) -> Aggregate:
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if x.size == 0:
        return Aggregate(math.nan, math.nan, 0)
    if x.size == 1:
        return Aggregate(float(x[0]), math.nan, 1)
    from scipy import stats

    sem = float(np.std(x, ddof=1) / math.sqrt(x.size))
    return Aggregate(float(x.mean()), float(stats.t.ppf(0.975, x.size - 1) * sem), int(x.size))


def aggregate(
    rows: Iterable[dict[str, Any]],
    metric: str,
    keys: Sequence[str],
    groups: dict[str, str] | None = None,
) -> dict[tuple[Any, ...], Aggregate]:
    """Mean and 95 % interval of ``metric`` per combination of ``keys``.

    Parameters
    ----------
    rows : iterable of dict
        Result rows (with ``policy`` and ``seed``).
    metric : str
        Column to aggregate.
    keys : sequence of str
        Columns to group by; ``"policy"`` among them is replaced by the group
        name of ``groups``.
    groups : dict, optional
        Policy label -> group name (several trained runs of one algorithm).
        In a group the units are its runs (each averaged over seeds first);
        otherwise the units are the seeds.

    Returns
    -------
    dict
        Key tuple -> :class:`Aggregate`.
    """
    groups = groups or {}
    units: dict[tuple[Any, ...], dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        label = row["policy"]
        group = groups.get(label)
        key = tuple(group if (k == "policy" and group) else row[k] for k in keys)
        unit = label if group else row.get("seed", 0)
        units[key][unit].append(float(row[metric]))
    out = {}
    for key, per_unit in units.items():
        means = [
            float(np.nanmean(v)) if np.isfinite(v).any() else math.nan for v in per_unit.values()
        ]
        out[key] = _t_interval(means)
    return out


def format_percent(value: float) -> str:
    """Format a fraction as percent, 3 significant digits (``"1.23"``); ``"-"`` for NaN."""
    if not math.isfinite(value):
        return "-"
    return f"{100.0 * value:.3g}"


def _format_number(value: float, digits: int = 3) -> str:
    if not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def format_ci(agg: Aggregate, percent: bool = False, digits: int = 3) -> str:
    """Format ``mean`` or ``mean ± half width`` (95 %), as percent when ``percent``."""
    fmt = format_percent if percent else (lambda v: _format_number(v, digits))
    if agg.n == 0:
        return "-"
    text = fmt(agg.mean)
    # An interval below half the last shown digit of the mean (e.g. a
    # deterministic cell, equal in every seed) is not shown.
    scale = 100.0 if percent else 1.0
    mean = abs(agg.mean) * scale
    last_digit = 10 ** (math.floor(math.log10(mean)) - (digits - 1)) if mean > 0 else 0.0
    half = agg.half_width * scale
    if agg.n > 1 and math.isfinite(half) and half > 0 and half >= last_digit / 2:
        text += " ± " + fmt(agg.half_width)
    return text


# --------------------------------------------------------- document model


@dataclass(frozen=True)
class _Block:
    kind: str  # "h1", "h2", "h3", "p", "table", "figure", "code"
    content: Any


def _md(blocks: Sequence[_Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append("#" * int(b.kind[1]) + " " + b.content)
        elif b.kind == "p":
            out.append(b.content)
        elif b.kind == "code":
            out.append("```\n" + b.content.rstrip() + "\n```")
        elif b.kind == "figure":
            path, caption = b.content
            out.append(f"![{caption}]({path})\n\n*{caption}*")
        elif b.kind == "table":
            out.append(markdown_table(*b.content))
        out.append("")
    return "\n".join(out)


def markdown_table(header: Sequence[Any], rows: Iterable[Sequence[Any]]) -> str:
    """Return a Markdown table (no trailing newline).

    Parameters
    ----------
    header : sequence
        Column names.
    rows : iterable of sequence
        Cells, shown with ``str``.

    Returns
    -------
    str
        The table's lines.
    """
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f0f0f0; }
img { max-width: 100%; }
figcaption { font-style: italic; margin-bottom: 1.5em; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; }
code { background: #f6f6f6; }
"""


def _inline(text: str) -> str:
    # Escape, then turn ``code`` and `code` spans into <code>.
    escaped = html.escape(text)
    parts = escaped.split("`")
    out = []
    for i, part in enumerate(parts):
        out.append(f"<code>{part}</code>" if i % 2 else part)
    return "".join(out).replace("<code></code>", "")


def _html(blocks: Sequence[_Block], folder: Path, title: str) -> str:
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
    ]
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{_inline(b.content)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{_inline(b.content)}</p>")
        elif b.kind == "code":
            out.append(f"<pre><code>{html.escape(b.content)}</code></pre>")
        elif b.kind == "figure":
            path, caption = b.content
            data = base64.b64encode((folder / path).read_bytes()).decode("ascii")
            out.append(
                f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline(caption)}</figcaption></figure>"
            )
        elif b.kind == "table":
            header, rows = b.content
            out.append("<table><thead><tr>")
            out.append("".join(f"<th>{_inline(str(h))}</th>" for h in header))
            out.append("</tr></thead><tbody>")
            for r in rows:
                out.append("<tr>" + "".join(f"<td>{_inline(str(c))}</td>" for c in r) + "</tr>")
            out.append("</tbody></table>")
    out.append("</body></html>")
    return "\n".join(out)


# ----------------------------------------------------------------- figures


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _colors(labels: Sequence[str]) -> dict[str, Any]:
    plt = _plt()
    cmap = plt.get_cmap("tab10")
    return {label: cmap(i % 10) for i, label in enumerate(labels)}


def _figure_traces(
    traces: list[dict[str, Any]],
    policies: Sequence[str],
    maneuver: str,
    condition: str,
    path: Path,
) -> bool:
    plt = _plt()
    rows = [r for r in traces if r["maneuver"] == maneuver and r["condition"] == condition]
    speeds = sorted({r["speed"] for r in rows})
    labels = [p for p in policies if any(r["policy"] == p for r in rows)]
    if not rows or not labels:
        return False
    fig, axes = plt.subplots(
        len(labels), len(speeds), figsize=(4.2 * len(speeds), 1.6 * len(labels) + 0.6),
        sharex=True, squeeze=False,
    )  # fmt: skip
    for i, label in enumerate(labels):
        for j, speed in enumerate(speeds):
            ax = axes[i][j]
            sel = [r for r in rows if r["policy"] == label and r["speed"] == speed]
            t = [r["time"] for r in sel]
            ax.plot(t, [r["yaw_rate_ref"] for r in sel], "k--", lw=1.0, label="reference")
            ax.plot(t, [r["yaw_rate"] for r in sel], lw=1.0, label="yaw rate")
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.set_title(f"{speed:g} m/s" + (" (design)" if speed == DESIGN_SPEED else ""))
            if j == 0:
                ax.set_ylabel(f"{label}\nr [rad/s]", fontsize=8)
            if i == len(labels) - 1:
                ax.set_xlabel("time [s]")
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"yaw rate vs reference model: {maneuver}, {condition}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def _figure_nrmse(
    rows: list[dict[str, Any]],
    policies: Sequence[str],
    maneuver: str,
    conditions: Sequence[str],
    groups: dict[str, str],
    path: Path,
) -> bool:
    plt = _plt()
    sel = [r for r in rows if r["maneuver"] == maneuver]
    if not sel:
        return False
    agg = aggregate(sel, "nrmse", ("policy", "condition", "speed"), groups)
    colors = _colors(policies)
    fig, axes = plt.subplots(1, len(conditions), figsize=(5.5 * len(conditions), 4), squeeze=False)
    for ax, condition in zip(axes[0], conditions, strict=True):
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
        ax.set_xlabel("speed [m/s] (dotted: design speed)")
        ax.set_ylabel("yaw-rate NRMSE [%]")
        ax.set_title(condition)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"NRMSE against the reference model: {maneuver}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def _figure_bode(vehicle_name: str, speed: float, path: Path) -> None:
    import control

    from irs_gym.catalogue import get_vehicle
    from irs_gym.dynamics import plant_transfer_function

    plt = _plt()
    vehicle = get_vehicle(vehicle_name)
    omega = np.logspace(-1, 2.5, 300)
    fig, (ax_mag, ax_ph) = plt.subplots(2, 1, figsize=(6.5, 5), sharex=True)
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
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _figure_frequency(
    responses: list[dict[str, Any]],
    policies: Sequence[str],
    condition: str,
    speed: float,
    path: Path,
) -> bool:
    plt = _plt()
    sel = [
        r
        for r in responses
        if r["condition"] == condition and r["speed"] == speed and r["seed"] == responses[0]["seed"]
    ]
    if not sel:
        return False
    colors = _colors(policies)
    fig, (ax_mag, ax_ph) = plt.subplots(2, 1, figsize=(6.5, 5), sharex=True)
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
    ax_mag.legend(fontsize=7)
    ax_mag.set_title(f"closed loop measured on the env: {condition}, {speed:g} m/s, first seed")
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    ax_ph.xaxis.set_major_locator(FixedLocator([0.125, 0.25, 0.5, 1, 2, 4, 6]))
    ax_ph.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    ax_ph.xaxis.set_minor_formatter(NullFormatter())
    for a in (ax_mag, ax_ph):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


# ------------------------------------------------------------------ report


def _unique(values: Iterable[Any]) -> list[Any]:
    seen: list[Any] = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def _display_policies(policies: Sequence[str], groups: dict[str, str]) -> list[str]:
    return _unique(groups.get(p, p) for p in policies)


def _metric_table(
    rows: list[dict[str, Any]],
    metrics: Sequence[str],
    policies: Sequence[str],
    conditions: Sequence[str],
    speeds: Sequence[float],
    groups: dict[str, str],
) -> tuple[list[str], list[list[str]]]:
    # One row per controller x condition x speed, one column per metric.
    aggs = {m: aggregate(rows, m, ("policy", "condition", "speed"), groups) for m in metrics}
    table = []
    for label in policies:
        for condition in conditions:
            for u in speeds:
                key = (label, condition, u)
                if key in aggs[metrics[0]]:
                    table.append(
                        [label, condition, f"{u:g}"] + [format_ci(aggs[m][key]) for m in metrics]
                    )
    return ["controller", "condition", "speed", *metrics], table


def _scale_transfer_blocks(data: dict[str, Any]) -> list[_Block]:
    # The scale-transfer section from scale_transfer.json (train.scale_transfer).
    from train.scale_transfer import similitude_tables, summary_table, twin_table

    s = data["settings"]
    episode = f"{s['episode_length']:g} s episodes" if s.get("episode_length") else "full episodes"
    blocks = [
        _Block("h2", "Scale transfer: the IRS controllers on the Pi-matched full-size car"),
        _Block(
            "p",
            f"Every controller, designed or trained on the IRS car, runs unchanged on two "
            f"full-size twins of it (mass, wheelbase and friction of `{s['target']}`): "
            "`pi_twin` has the IRS car's five Pi groups at highway speed, `friction_twin` also "
            "its friction group mu g L / U^2 (Froude speed). Servos, delay, plant step, control "
            "period, episode and driver run lambda times slower on the twin; the controller "
            "sees the twin's observation in IRS units (yaw rates x lambda, speed / (U_f / U_s)). "
            f"Tires: {s['tire_model']}; IRS speed {s['speed']:g} m/s; maneuvers "
            f"{', '.join(s['maneuvers'])}; conditions {', '.join(s['conditions'])}; "
            f"{s['seeds']} seed(s); {episode}. NRMSE in % against each car's own reference "
            "model; carried = NRMSE on the IRS car / NRMSE on the twin, in % (100: the tracking "
            "carries over whole).",
        ),
        _Block("table", twin_table(data["twins"])),
        _Block("table", summary_table(data["summary"])),
        _Block("h3", "Nonlinear-range similitude: front command steps"),
        _Block(
            "p",
            "Normalized yaw rate rho = r L / U of the IRS car and each twin after front "
            "command steps of increasing amplitude (no rear steer), the linear model's steady "
            "value, the largest difference over the run divided by the IRS car's peak, and the "
            "largest front slip angle over the tire's saturation slip (> 1: the front axle "
            "slides).",
        ),
    ]
    for title, header, rows in similitude_tables(data["studies"]):
        blocks.append(_Block("p", title + ":"))
        blocks.append(_Block("table", (header, rows)))
    return blocks


def build_report(
    results: str | Path, title: str = "irs-gym benchmark", vehicle: str = "irs2"
) -> Path:
    """Write ``report.md``, ``report.html`` and ``figures/`` into a results folder.

    Parameters
    ----------
    results : str or Path
        An ``irs-eval`` output folder.
    title : str, optional
        Report title.
    vehicle : str, optional
        Catalogue car of the Bode plot (the evaluation's nominal car).

    Returns
    -------
    Path
        ``report.md``.

    Raises
    ------
    ParameterError
        If the folder has no ``metrics.csv``.
    """
    folder = Path(results)
    if not (folder / "metrics.csv").is_file():
        raise ParameterError(f"{str(folder)!r} is not an irs-eval output folder (no metrics.csv)")
    rows = read_csv(folder / "metrics.csv")
    freq = read_csv(folder / "frequency.csv")
    responses = read_csv(folder / "frequency_response.csv")
    traces = read_csv(folder / "traces.csv")
    cars = read_csv(folder / "cars.csv")
    meta = (
        json.loads((folder / "metrics.json").read_text())
        if (folder / "metrics.json").is_file()
        else {}
    )
    bench = (
        json.loads((folder / "bench.json").read_text()) if (folder / "bench.json").is_file() else {}
    )
    groups: dict[str, str] = dict(bench.get("groups", {}))
    settings = meta.get("settings", {})
    policies = _unique(r["policy"] for r in rows)
    shown = _display_policies(policies, groups)
    maneuvers = _unique(r["maneuver"] for r in rows)
    conditions = _unique(r["condition"] for r in rows)
    speeds = sorted({r["speed"] for r in rows})
    figures = folder / "figures"
    figures.mkdir(exist_ok=True)
    blocks: list[_Block] = [_Block("h1", title)]
    if bench.get("command"):
        blocks.append(_Block("p", "Made by:"))
        blocks.append(_Block("code", bench["command"]))
    n_seeds = len({r["seed"] for r in rows})
    intro = (
        f"{len(shown)} controllers, {len(maneuvers)} maneuver(s), {len(conditions)} plant "
        f"condition(s), {len(speeds)} speed(s), {n_seeds} seed(s) per cell. NRMSE = "
        "RMS(r - r_ref) / RMS(r_ref) of the true yaw rate against the reference model, in %; "
        "means over seeds"
        + (" with 95 % t-intervals" if n_seeds > 1 or groups else "")
        + f". Design speed {DESIGN_SPEED} m/s."
    )
    blocks.append(_Block("p", intro))

    # --- summary per maneuver
    blocks.append(_Block("h2", "Summary: mean NRMSE over the speed grid [%]"))
    agg = aggregate(rows, "nrmse", ("policy", "maneuver", "condition"), groups)
    header = ["controller"] + [f"{m} / {c}" for m in maneuvers for c in conditions]
    table = []
    for label in shown:
        table.append(
            [label]
            + [
                format_ci(agg[(label, m, c)], percent=True) if (label, m, c) in agg else "-"
                for m in maneuvers
                for c in conditions
            ]
        )
    blocks.append(_Block("table", (header, table)))

    # --- NRMSE tables and figures per maneuver
    for maneuver in maneuvers:
        blocks.append(_Block("h2", f"Maneuver `{maneuver}`"))
        desc = settings.get("maneuver_descriptions", {}).get(maneuver)
        if desc:
            blocks.append(_Block("p", desc + "."))
        sel = [r for r in rows if r["maneuver"] == maneuver]
        agg_speed = aggregate(sel, "nrmse", ("policy", "condition", "speed"), groups)
        for condition in conditions:
            blocks.append(_Block("h3", f"NRMSE [%], {condition}"))
            header = ["controller"] + [
                f"{u:g}" + (" (design)" if u == DESIGN_SPEED else "") for u in speeds
            ]
            table = []
            for label in shown:
                table.append(
                    [label]
                    + [
                        format_ci(agg_speed[(label, condition, u)], percent=True)
                        if (label, condition, u) in agg_speed
                        else "-"
                        for u in speeds
                    ]
                )
            blocks.append(_Block("table", (header, table)))
        name = f"figures/nrmse_{maneuver}.png"
        if _figure_nrmse(rows, shown, maneuver, conditions, groups, folder / name):
            blocks.append(_Block("figure", (name, f"NRMSE against speed, {maneuver}")))
        trace_labels = [p for p in policies if p in {t["policy"] for t in traces}]
        for condition in conditions:
            name = f"figures/traces_{maneuver}_{condition}.png"
            if _figure_traces(traces, trace_labels, maneuver, condition, folder / name):
                caption = f"yaw rate against the reference model, {maneuver}, {condition}"
                blocks.append(_Block("figure", (name, caption)))
        blocks.append(_Block("h3", "Other metrics at the trace speeds"))
        other = ("peak_error", "rear_cmd_rms", "saturation_rear", "rate_limit_rear", "return")
        if any(math.isfinite(r["max_lateral_excursion"]) for r in sel):
            other = (*other, "max_lateral_excursion", "belt_departures")
        trace_speeds = [u for u in settings.get("trace_speeds", [DESIGN_SPEED]) if u in speeds]
        table = _metric_table(sel, other, shown, conditions, trace_speeds, groups)
        blocks.append(_Block("table", table))
        blocks.append(
            _Block(
                "p",
                "peak_error [rad/s], rear_cmd_rms [V], saturation_rear and rate_limit_rear "
                "[fraction of time], return [-], max_lateral_excursion [m], belt_departures "
                "[fraction of episodes].",
            )
        )

    # --- frequency score
    if freq:
        blocks.append(_Block("h2", "Frequency-domain score (closed loop, measured on the env)"))
        blocks.append(
            _Block(
                "p",
                "Front command -> yaw rate, measured with a multisine (0.125-6 Hz) on the env "
                "with the controller in the loop, against the reference model measured in the "
                "same episode: gain error [dB] and phase error [deg] at 0.5, 1 and 2 Hz, and the "
                "-3 dB bandwidth [Hz] of the closed loop (reference's in the last column).",
            )
        )
        cols = [k for k in FREQUENCY_COLUMNS if k in freq[0]]
        fspeeds = sorted({r["speed"] for r in freq})
        blocks.append(
            _Block("table", _metric_table(freq, cols, shown, conditions, fspeeds, groups))
        )
        for condition in conditions:
            for u in fspeeds:
                name = f"figures/frequency_{condition}_{u:g}.png"
                labels = [p for p in policies if any(r["policy"] == p for r in responses)]
                if _figure_frequency(responses, labels, condition, u, folder / name):
                    caption = f"closed-loop frequency response, {condition}, {u:g} m/s"
                    blocks.append(_Block("figure", (name, caption)))

    # --- scale transfer (train.scale_transfer)
    from train.scale_transfer import read_scale_transfer

    transfer = read_scale_transfer(folder)
    if transfer:
        blocks.extend(_scale_transfer_blocks(transfer))

    # --- the model
    blocks.append(_Block("h2", "The model: command -> yaw rate of both steer paths"))
    name = "figures/bode.png"
    _figure_bode(vehicle, DESIGN_SPEED, folder / name)
    blocks.append(
        _Block(
            "figure",
            (
                name,
                f"Bode plot of {vehicle} at {DESIGN_SPEED} m/s, with and without actuator dynamics",
            ),
        )
    )

    # --- training, settings, versions
    if bench.get("training"):
        blocks.append(_Block("h2", "Training"))
        header = ["run", "algo", "seed", "timesteps", "wall [s]", "env kwargs", "folder"]
        table = [
            [
                t["label"],
                t["algo"],
                t["seed"],
                t["timesteps"],
                _format_number(float(t.get("wall_s", math.nan)), 4),
                json.dumps(t.get("env_kwargs", {})),
                t["run_dir"],
            ]
            for t in bench["training"]
        ]
        blocks.append(_Block("table", (header, table)))
    if cars:
        blocks.append(_Block("h2", "The as-built cars (factor over the nominal value)"))
        header = list(cars[0])
        table = [[int(c["seed"])] + [_format_number(c[k], 4) for k in header[1:]] for c in cars]
        blocks.append(_Block("table", (header, table)))
    blocks.append(_Block("h2", "Settings, seeds and versions"))
    info = {
        "settings": settings,
        "policies": meta.get("policies", []),
        "versions": meta.get("versions", {}),
    }
    if bench:
        info["bench"] = {k: v for k, v in bench.items() if k not in ("training",)}
    blocks.append(_Block("code", json.dumps(info, indent=2)))
    commit = meta.get("versions", {}).get("git_commit")
    blocks.append(_Block("p", f"git commit: `{commit}`"))
    md_path = folder / "report.md"
    md_path.write_text(_md(blocks))
    (folder / "report.html").write_text(_html(blocks, folder, title))
    return md_path
