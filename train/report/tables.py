"""Report tables: reading results CSVs, means with 95 % intervals, number formats, Markdown.

Means over several seeds come with 95 % confidence intervals (Student-t
across seeds). When several trained runs form one group (one run per
training seed), the group's value is the mean over its runs, each run first
averaged over the evaluation seeds, and the interval is across training
seeds (:func:`aggregate`).
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Aggregate",
    "aggregate",
    "format_ci",
    "format_number",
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


def format_number(value: float, digits: int = 3) -> str:
    """Format a number with ``digits`` significant digits; ``"-"`` for NaN."""
    if not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def format_ci(agg: Aggregate, percent: bool = False, digits: int = 3) -> str:
    """Format ``mean`` or ``mean ± half width`` (95 %), as percent when ``percent``."""
    fmt = format_percent if percent else (lambda v: format_number(v, digits))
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
