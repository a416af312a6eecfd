"""The report's lead: controller x condition statistics, the verdict, P(improvement).

What a benchmark claim rests on, in rliable's conventions
(:mod:`train.report.statistics`): per controller and plant condition the
interquartile mean and the mean NRMSE over every run (maneuver x speed x car x
training seed) with stratified-bootstrap 95 % intervals (the strata are the
(maneuver, speed) cells), a learned algorithm's training seeds pooled and
also listed one by one; the probability that a learned policy scores lower
than each classical controller on the same (maneuver, speed, car) tasks; the
verdict, generated from those numbers (which controller is best in each
condition, by how much, whether the intervals separate); and the checks the
protocol asks for (the nominal design-speed cell, DAC against P on the
as-built cars, the residual against its base).

An ``oracle`` (kind ``"oracle"`` in ``metrics.csv``: ``dac_oracle``, the DAC
designed on each test car's true parameters) is a row of every table and a
line of every figure, but never a contender: the verdict ranks the classical
and learned controllers without it, states the oracle's IQM as the bound, and
says for each learned controller what fraction of the gap between the best
classical controller and the best oracle it closes,
``(IQM_classical - IQM_learned) / (IQM_classical - IQM_oracle)`` (1: the
oracle's level; 0: no better than the best classical; a learned controller
worse than the best classical closes none of it, and the report says so).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from train.evaluation.protocol import DESIGN_SPEED, get_condition
from train.report.document import Block, details
from train.report.statistics import Interval, interval, probability_of_improvement

__all__ = [
    "Residual",
    "Runs",
    "benchmark_blocks",
    "condition_intervals",
    "gap_closed",
    "oracle_names",
]


@dataclass(frozen=True)
class Residual:
    """A residual run's base controller and the authority chosen for it on the validation cars.

    Parameters
    ----------
    base : str
        The scripted controller the correction is added to.
    speeds : tuple of float
        The schedule's speeds [m/s].
    gains : tuple of float
        The gain on the learned correction at each speed (0: the base exactly).
    """

    base: str
    speeds: tuple[float, ...]
    gains: tuple[float, ...]


@dataclass(frozen=True)
class Runs:
    """The NRMSE runs of one evaluation, indexed for the statistics.

    Parameters
    ----------
    rows : list of dict
        ``metrics.csv`` rows.
    groups : dict of str to str
        Run label -> its algorithm's name (several training seeds).
    residuals : dict of str to Residual, optional
        Run label -> its base controller and chosen authority, for the
        residual runs.
    """

    rows: list[dict[str, Any]]
    groups: dict[str, str]
    residuals: dict[str, Residual] = field(default_factory=dict)

    def name(self, label: str) -> str:
        """Return the name a run's label is reported under."""
        return self.groups.get(label, label)

    @property
    def controllers(self) -> list[str]:
        """Reported names, in the rows' order."""
        out: list[str] = []
        for r in self.rows:
            if self.name(r["policy"]) not in out:
                out.append(self.name(r["policy"]))
        return out

    @property
    def learned(self) -> list[str]:
        """Reported names of the learned controllers."""
        names = {self.name(r["policy"]) for r in self.rows if r["kind"] == "learned"}
        return [c for c in self.controllers if c in names]

    @property
    def oracles(self) -> list[str]:
        """Reported names of the oracle bounds (they read the true car)."""
        names = {self.name(r["policy"]) for r in self.rows if r["kind"] == "oracle"}
        return [c for c in self.controllers if c in names]

    @property
    def classical(self) -> list[str]:
        """Reported names of the classical controllers (neither learned nor oracle)."""
        other = {*self.learned, *self.oracles}
        return [c for c in self.controllers if c not in other]

    def kind(self, controller: str) -> str:
        """Return ``"learned"``, ``"oracle"`` or ``"classical"``."""
        if controller in self.learned:
            return "learned"
        return "oracle" if controller in self.oracles else "classical"

    @property
    def conditions(self) -> list[str]:
        """Plant conditions, in the rows' order."""
        return list(dict.fromkeys(r["condition"] for r in self.rows))

    def strata(self, controller: str, condition: str, labels: bool = False) -> dict:
        """Return ``(maneuver, speed) -> scores`` of a controller (or one run label)."""
        out: dict[Any, list[float]] = defaultdict(list)
        for r in self.rows:
            who = r["policy"] if labels else self.name(r["policy"])
            if who == controller and r["condition"] == condition and math.isfinite(r["nrmse"]):
                out[(r["maneuver"], r["speed"])].append(float(r["nrmse"]))
        return dict(out)

    def tasks(self, controller: str, condition: str) -> dict:
        """Return ``(maneuver, speed, car) -> scores`` (one per training seed)."""
        out: dict[Any, list[float]] = defaultdict(list)
        for r in self.rows:
            if self.name(r["policy"]) == controller and r["condition"] == condition:
                out[(r["maneuver"], r["speed"], r["seed"])].append(float(r["nrmse"]))
        return dict(out)

    def labels_of(self, controller: str) -> list[str]:
        """Return the run labels of a reported controller."""
        return list(
            dict.fromkeys(r["policy"] for r in self.rows if self.name(r["policy"]) == controller)
        )


def condition_intervals(runs: Runs, statistic: str = "iqm") -> dict[tuple[str, str], Interval]:
    """Return ``(controller, condition) -> Interval`` of the NRMSE runs.

    Parameters
    ----------
    runs : Runs
        The runs.
    statistic : {"iqm", "mean"}, optional
        The aggregate.

    Returns
    -------
    dict
        The statistic and its stratified-bootstrap interval per cell.
    """
    out = {}
    for c in runs.controllers:
        for k in runs.conditions:
            strata = runs.strata(c, k)
            if strata:
                out[(c, k)] = interval(strata, statistic)
    return out


def _pct(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    v = 100 * x
    return f"{v:.3g}" if abs(v) >= 0.01 else f"{v:.2g}"


def _ci(iv: Interval) -> str:
    return f"{_pct(iv.value)} [{_pct(iv.low)}, {_pct(iv.high)}]"


def _run_counts(runs: Runs) -> str:
    n = {
        k: sum(len(v) for v in runs.strata(runs.controllers[0], k).values())
        for k in runs.conditions
    }
    return ", ".join(f"{k} {n[k]}" for k in runs.conditions)


def _lead_table(runs: Runs, iqms: dict) -> list[Block]:
    # The one table the report leads with: IQM [95 % CI] per condition (means: below).
    header = ["controller", "kind"] + [f"{k} IQM [95 % CI]" for k in runs.conditions]
    rows = []
    for c in runs.controllers:
        row = [f"`{c}`", runs.kind(c)]
        row += [_ci(iqms[(c, k)]) if (c, k) in iqms else "-" for k in runs.conditions]
        rows.append(row)
    caption = (
        "Yaw-rate NRMSE [%] per controller and plant condition: the interquartile mean (IQM) "
        "over every run (maneuver x speed x car x training seed; runs per classical "
        f"controller: {_run_counts(runs)}), with 95 % stratified-bootstrap intervals (runs "
        "resampled within each maneuver and speed; scipy.stats.bootstrap, percentile, 2000 "
        "resamples). Lower is better. The means are in the statistics below."
        + (
            " Kind `oracle`: a bound that reads each car's true parameters (no testbed "
            "controller can), not a contender; a bound on the aggregate, not on every run "
            "(another controller may score below it on some)."
            if runs.oracles
            else ""
        )
    )
    points = [
        k
        for k in runs.conditions
        if any((c, k) in iqms and iqms[(c, k)].low == iqms[(c, k)].high for c in runs.classical)
    ]
    if points:
        fixed = all(not get_condition(k).random_cars for k in points)
        caption += (
            f" In {', '.join(f'`{k}`' for k in points)} a scripted controller has one run per "
            "maneuver and speed"
            + (" (one fixed car, no randomness)" if fixed else "")
            + ", so its interval is the point itself; a learned controller's spans its "
            "training seeds."
        )
    return [Block("p", caption), Block("table", (header, rows))]


def _mean_table(runs: Runs, means: dict) -> list[Block]:
    header = ["controller"] + [f"{k} mean [95 % CI]" for k in runs.conditions]
    rows = [
        [f"`{c}`"] + [_ci(means[(c, k)]) if (c, k) in means else "-" for k in runs.conditions]
        for c in runs.controllers
    ]
    caption = (
        "The mean NRMSE [%] over the same runs, with the same stratified-bootstrap intervals "
        "(the mean weighs the worst runs more than the IQM does)."
    )
    return details(
        "Mean NRMSE per controller and plant condition",
        [Block("p", caption), Block("table", (header, rows))],
    )


def _seed_table(runs: Runs) -> list[Block]:
    if not runs.learned:
        return []
    header = ["run", "controller"] + [f"{k} IQM [95 % CI]" for k in runs.conditions]
    rows = []
    for c in runs.learned:
        for label in runs.labels_of(c):
            row = [f"`{label}`", f"`{c}`"]
            for k in runs.conditions:
                strata = runs.strata(label, k, labels=True)
                row.append(_ci(interval(strata)) if strata else "-")
            rows.append(row)
    return details(
        "Each training seed of the learned policies",
        [
            Block("p", "The learned policies run by run (the same test cars), IQM NRMSE [%]."),
            Block("table", (header, rows)),
        ],
    )


def gap_closed(classical: float, learned: float, oracle: float) -> float:
    """Return the fraction of the gap from the best classical controller to the oracle closed.

    Parameters
    ----------
    classical, learned, oracle : float
        The three IQMs (NRMSE) [-].

    Returns
    -------
    float
        ``(classical - learned) / (classical - oracle)``: 1 at the oracle's
        level, 0 at the classical one's, negative when worse; NaN when the
        oracle is not better than the classical controller (no gap).
    """
    gap = classical - oracle
    return (classical - learned) / gap if gap > 0 else math.nan


def _verdict(runs: Runs, iqms: dict) -> list[str]:
    lines = []
    oracles = set(runs.oracles)
    for k in runs.conditions:
        ranked = sorted(
            (iqms[(c, k)].value, c) for c in runs.controllers if (c, k) in iqms and c not in oracles
        )
        bounds = sorted((iqms[(c, k)].value, c) for c in runs.oracles if (c, k) in iqms)
        if len(ranked) >= 2:
            (v1, c1), (v2, c2) = ranked[0], ranked[1]
            first, second = iqms[(c1, k)], iqms[(c2, k)]
            ratio = v2 / v1 if v1 > 0 else math.inf
            if first.low == first.high and second.low == second.high:
                # (one run per maneuver and speed each: the stratified bootstrap has nothing to
                # resample, so the intervals are points and their separation means nothing)
                tail = (
                    "both have one run per maneuver and speed, so their intervals have no width "
                    "and measure no spread: the ranking holds on this grid only."
                )
            elif first.separates_from(second):
                tail = "their intervals separate."
            else:
                tail = "their intervals overlap: the ranking of the two is not resolved."
            lines.append(
                f"`{k}`: best `{c1}` (IQM {_pct(v1)} %), then `{c2}` ({_pct(v2)} %, "
                f"{ratio:.2f}x higher); {tail}"
            )
        learned = set(runs.learned)
        best_classical = next((c for _, c in ranked if c not in learned), None)
        if bounds and best_classical is not None:
            vo, co = bounds[0]
            vc = iqms[(best_classical, k)].value
            lines.append(
                f"`{k}`: the oracle bound `{co}` (it reads each car's true parameters, not a "
                f"contender) has IQM {_pct(vo)} %, against {_pct(vc)} % for the best classical "
                f"controller `{best_classical}`."
            )
            for c in runs.learned:
                if (c, k) not in iqms:
                    continue
                frac = gap_closed(vc, iqms[(c, k)].value, vo)
                if not math.isfinite(frac):
                    closed = "no gap to close (the oracle is not better)"
                elif frac < 0:
                    closed = (
                        f"closes none of the gap between `{best_classical}` and `{co}` (it is "
                        f"worse than `{best_classical}`)"
                    )
                else:
                    closed = (
                        f"closes {100 * frac:.0f} % of the gap between `{best_classical}` and "
                        f"`{co}`"
                    )
                lines.append(f"`{k}`: `{c}` (IQM {_pct(iqms[(c, k)].value)} %) {closed}.")
        for c in runs.learned:
            if (c, k) not in iqms or best_classical is None:
                continue
            poi = probability_of_improvement(runs.tasks(c, k), runs.tasks(best_classical, k))
            verdict = "better" if poi.low > 0.5 else "worse" if poi.high < 0.5 else "not resolved"
            mine, theirs = iqms[(c, k)].value, iqms[(best_classical, k)].value
            ratio = f" ({mine / theirs:.2f}x)" if theirs > 0 else ""
            lines.append(
                f"`{k}`: `{c}` against the best classical controller `{best_classical}`: "
                f"IQM {_pct(mine)} % vs {_pct(theirs)} %{ratio}, "
                f"P(`{c}` < `{best_classical}`) = {poi.value:.2f} [{poi.low:.2f}, "
                f"{poi.high:.2f}]: {verdict}."
            )
    return lines


def _poi_table(runs: Runs) -> list[Block]:
    # One table per learned policy: a row per classical controller, a column per condition.
    classical = runs.classical
    if not runs.learned or not classical:
        return []
    inner = [
        Block(
            "p",
            "P(learned < classical): the probability that a run of the learned policy has a "
            "lower NRMSE than the classical controller's run on the same (maneuver, speed, "
            "car) task, averaged over tasks (each task's pairs of training seeds compared), "
            "with a 95 % bootstrap interval over tasks. Above 0.5 favours the learned policy; "
            "an interval that excludes 0.5 resolves the comparison.",
        )
    ]
    for c in runs.learned:
        conditions = [k for k in runs.conditions if runs.tasks(c, k)]
        if not conditions:
            continue
        header = ["classical controller", *conditions]
        rows = []
        for other in classical:
            row = [f"`{other}`"]
            for k in conditions:
                theirs = runs.tasks(other, k)
                if not theirs:
                    row.append("-")
                    continue
                p = probability_of_improvement(runs.tasks(c, k), theirs)
                row.append(f"{p.value:.2f} [{p.low:.2f}, {p.high:.2f}]")
            rows.append(row)
        inner += [Block("h3", f"P(`{c}` < classical controller)"), Block("table", (header, rows))]
    return details("Probability of improvement of each learned policy", inner)


def _median_worst(runs: Runs, c: str, k: str, speed: float | None = None) -> tuple[float, float]:
    vals = [
        v
        for (m, u), vs in runs.strata(c, k).items()
        for v in vs
        if m == "sine" and (speed is None or math.isclose(u, speed))
    ]
    return (float(np.median(vals)), float(np.max(vals))) if vals else (math.nan, math.nan)


def _checks(runs: Runs, iqms: dict) -> list[str]:
    out = []
    have = set(runs.controllers)
    nominal = runs.strata("dac_inverse", "nominal") if "dac_inverse" in have else {}
    cell = nominal.get(("sine", DESIGN_SPEED))
    if cell:
        out.append(
            f"The nominal car at the design speed is a sanity check, not a benchmark: "
            f"`dac_inverse`, a fixed inverse-model filter on the driver's command with an "
            f"internal copy of the reference, tracks it to {_pct(float(np.mean(cell)))} % "
            "NRMSE (sine)."
        )
    if {"dac", "p"} <= have and "as_built" in runs.conditions:
        dm, dw = _median_worst(runs, "dac", "as_built", DESIGN_SPEED)
        pm, pw = _median_worst(runs, "p", "as_built", DESIGN_SPEED)
        holds = dm < pm and dw < pw
        out.append(
            f"The paper's finding on its as-built car, DAC far better than P: on the "
            f"`as_built` test cars at {DESIGN_SPEED:g} m/s (sine) `dac` has median "
            f"{_pct(dm)} % and worst {_pct(dw)} %, `p` {_pct(pm)} % and {_pct(pw)} %: "
            + ("reproduced." if holds else "NOT reproduced in median and worst case.")
        )
    for c in runs.learned:
        if "dac" not in have:
            break
        nominal_c = runs.strata(c, "nominal").get(("sine", DESIGN_SPEED))
        nominal_dac = runs.strata("dac", "nominal").get(("sine", DESIGN_SPEED))
        if nominal_c and nominal_dac:
            gap = 100 * (np.mean(nominal_c) - np.mean(nominal_dac))
            out.append(
                f"`{c}` on the nominal car at {DESIGN_SPEED:g} m/s (sine): "
                f"{_pct(np.mean(nominal_c))} % against `dac` {_pct(np.mean(nominal_dac))} % "
                f"({gap:+.3f} points; the protocol asks for at most +0.1)."
            )
    bases = {runs.name(label): r.base for label, r in runs.residuals.items()}
    for c in runs.learned:
        base = bases.get(c)
        if base is None or base not in have:
            continue
        worse = []
        for k in runs.conditions:
            if not get_condition(k).in_distribution:
                continue
            mine, theirs = runs.strata(c, k), runs.strata(base, k)
            for key, vals in mine.items():
                if key in theirs and np.mean(vals) > np.mean(theirs[key]) + 1e-12:
                    worse.append(f"{k} {key[0]} {key[1]:g} m/s")
        out.append(
            f"`{c}` against its base `{base}` in the in-distribution cells (mean over cars "
            "and seeds): "
            + ("never worse." if not worse else f"worse in {len(worse)}: {', '.join(worse)}.")
        )
    for c in runs.learned:
        labels = [lb for lb in runs.labels_of(c) if lb in runs.residuals]
        if not labels:
            continue
        speeds = runs.residuals[labels[0]].speeds
        parts = []
        for lb in labels:
            gains = runs.residuals[lb].gains
            text = ", ".join(f"{g:g}" for g in gains)
            if not any(gains):
                text += f" (exactly its base `{runs.residuals[lb].base}` everywhere)"
            parts.append(f"`{lb}` {text}")
        out.append(
            f"`{c}`: the gain on the learned correction at "
            f"{', '.join(f'{u:g}' for u in speeds)} m/s, chosen on the validation cars "
            f"(gain 0 is the base controller exactly): {'; '.join(parts)}."
        )
    return out


def _missing_runs(runs: Runs) -> str:
    # Runs without a finite NRMSE are left out of every statistic: say which.
    missing: dict[tuple[str, str], int] = defaultdict(int)
    total: dict[tuple[str, str], int] = defaultdict(int)
    for r in runs.rows:
        key = (runs.name(r["policy"]), r["condition"])
        total[key] += 1
        if not math.isfinite(r.get("nrmse", math.nan)):
            missing[key] += 1
    if not missing:
        return "Every run has a finite NRMSE (none is left out of the statistics)."
    listed = ", ".join(f"`{c}` {k} {n} of {total[(c, k)]}" for (c, k), n in missing.items())
    return (
        f"Runs without a finite NRMSE, left out of every statistic above: {listed}. "
        "Those controllers' statistics cover only the runs that were scored."
    )


def benchmark_blocks(
    rows: list[dict[str, Any]],
    groups: dict[str, str],
    residuals: dict[str, Residual] | None = None,
) -> list[Block]:
    """Return the report's lead: the IQM table, the verdict, the checks; the rest folded.

    The lead (what the README copies) is one compact table, the verdict and the
    checks; the means, each training seed and the probability of improvement
    follow under "The statistics in full", each folded (``<details>``).

    Parameters
    ----------
    rows : list of dict
        ``metrics.csv`` rows.
    groups : dict of str to str
        Run label -> algorithm name (``bench.json``).
    residuals : dict of str to Residual, optional
        Run label -> base and chosen authority of each residual run (its
        checks compare it with its own base and list the gains).

    Returns
    -------
    list of Block
        The blocks (empty without rows). Runs without a finite NRMSE are left
        out of the statistics, and the checks count them.
    """
    valid = [r for r in rows if math.isfinite(r.get("nrmse", math.nan))]
    if not valid:
        return []
    runs = Runs(valid, groups, residuals or {})
    iqms = condition_intervals(runs, "iqm")
    means = condition_intervals(runs, "mean")
    blocks = [Block("h2", "Result: controller x plant condition")]
    blocks += _lead_table(runs, iqms)
    blocks.append(Block("h3", "Verdict (generated from the numbers above)"))
    blocks += [Block("p", line) for line in _verdict(runs, iqms)]
    checks = [*_checks(runs, iqms), _missing_runs(Runs(rows, groups))]
    if checks:
        blocks.append(Block("h3", "Protocol checks"))
        blocks += [Block("p", line) for line in checks]
    # Everything else of the statistics, folded.
    folded = _mean_table(runs, means) + _seed_table(runs) + _poi_table(runs)
    if folded:
        blocks.append(Block("h2", "The statistics in full"))
        blocks += folded
    return blocks


def learned_names(rows: Sequence[dict[str, Any]], groups: dict[str, str]) -> list[str]:
    """Return the reported names of the learned controllers of some rows."""
    return Runs(list(rows), groups).learned


def oracle_names(rows: Sequence[dict[str, Any]], groups: dict[str, str]) -> list[str]:
    """Return the reported names of the oracle bounds of some rows."""
    return Runs(list(rows), groups).oracles
