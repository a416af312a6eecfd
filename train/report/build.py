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

import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from irs_gym.validation import ParameterError
from train.evaluation.frequency import FREQUENCY_COLUMNS
from train.evaluation.protocol import DESIGN_SPEED
from train.evaluation.scale_transfer import read_scale_transfer
from train.report.benchmark import Residual, benchmark_blocks, learned_names, oracle_names
from train.report.benchmark_figures import (
    figure_error_traces,
    figure_learning_curves,
    figure_profiles,
)
from train.report.document import Block, details, to_html, to_markdown
from train.report.figures import figure_bode, figure_frequency, figure_nrmse
from train.report.residuals import residual_runs
from train.report.scale_transfer import scale_transfer_blocks
from train.report.tables import aggregate, format_ci, format_number, read_csv

__all__ = ["benchmark_preset", "build_report"]


METRIC_COLUMNS = 4
"""Most metric columns in one table of the report (more are split over several tables)."""


def benchmark_preset(report: str) -> str:
    """Return the preset of an ``irs-bench`` report, read from its title.

    Parameters
    ----------
    report : str
        The report's Markdown (its first line ``# irs-gym benchmark (full, ...)``
        or ``# irs-gym benchmark (quick)``).

    Returns
    -------
    str
        ``"full"`` or ``"quick"`` (anything that is not a full report).
    """
    title = re.match(r"# irs-gym benchmark \((\w+)", report)
    return "full" if title is not None and title.group(1) == "full" else "quick"


def _unique(values: Iterable[Any]) -> list[Any]:
    seen: list[Any] = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def _display_policies(policies: Sequence[str], groups: dict[str, str]) -> list[str]:
    return _unique(groups.get(p, p) for p in policies)


def _metric_tables(
    rows: list[dict[str, Any]],
    metrics: Sequence[str],
    policies: Sequence[str],
    conditions: Sequence[str],
    speeds: Sequence[float],
    groups: dict[str, str],
) -> list[Block]:
    # Per plant condition a table of at most METRIC_COLUMNS metrics (several when there
    # are more, so that each fits a page's text column): one row per controller x
    # speed, one column per metric (its name with spaces, so that the header wraps).
    aggs = {m: aggregate(rows, m, ("policy", "condition", "speed"), groups) for m in metrics}
    chunks = [metrics[i : i + METRIC_COLUMNS] for i in range(0, len(metrics), METRIC_COLUMNS)]
    blocks = []
    for condition in conditions:
        keys = [
            (label, condition, u)
            for label in policies
            for u in speeds
            if (label, condition, u) in aggs[metrics[0]]
        ]
        if not keys:
            continue
        blocks.append(Block("h3", condition))
        for chunk in chunks:
            header = ["controller", "speed", *(m.replace("_", " ") for m in chunk)]
            table = [[k[0], f"{k[2]:g}"] + [format_ci(aggs[m][k]) for m in chunk] for k in keys]
            blocks.append(Block("table", (header, table)))
    return blocks


def _read_json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.is_file() else {}


@dataclass(frozen=True)
class _Results:
    # The tables of an irs-eval output folder, as the report sections read them.
    folder: Path
    rows: list[dict[str, Any]]
    freq: list[dict[str, Any]]
    responses: list[dict[str, Any]]
    traces: list[dict[str, Any]]
    cars: list[dict[str, Any]]
    meta: dict[str, Any]
    bench: dict[str, Any]

    @property
    def groups(self) -> dict[str, str]:
        return dict(self.bench.get("groups", {}))

    def run_folder(self, record: dict[str, Any]) -> Path:
        # A training record's run folder: under this folder's runs/ when it is
        # there (a moved or copied output folder), else where it was trained.
        local = self.folder / "runs" / Path(record["run_dir"]).name
        return local if local.is_dir() else Path(record["run_dir"])

    @property
    def residuals(self) -> dict[str, Residual]:
        return residual_runs(self.bench, self.meta, self.folder, self.run_folder)

    @property
    def settings(self) -> dict[str, Any]:
        return self.meta.get("settings", {})

    @property
    def policies(self) -> list[str]:
        return _unique(r["policy"] for r in self.rows)

    @property
    def shown(self) -> list[str]:
        return _display_policies(self.policies, self.groups)

    @property
    def maneuvers(self) -> list[str]:
        return _unique(r["maneuver"] for r in self.rows)

    @property
    def conditions(self) -> list[str]:
        return _unique(r["condition"] for r in self.rows)

    @property
    def speeds(self) -> list[float]:
        return sorted({r["speed"] for r in self.rows})


def _intro_blocks(res: _Results, title: str) -> list[Block]:
    blocks = [Block("h1", title)]
    if res.bench.get("command"):
        blocks.append(Block("p", "Made by:"))
        blocks.append(Block("code", res.bench["command"]))
    n_seeds = len({r["seed"] for r in res.rows})
    cars = ", ".join(
        f"{k} {len({r['seed'] for r in res.rows if r['condition'] == k})}" for k in res.conditions
    )
    intro = (
        f"{len(res.shown)} controllers, {len(res.maneuvers)} maneuver(s), "
        f"{len(res.conditions)} plant condition(s), {len(res.speeds)} speed(s); cars per "
        f"cell: {cars}. NRMSE = RMS(r - r_ref) / RMS(r_ref) of the true yaw rate against "
        "the reference model, in %; means over seeds"
        + (" with 95 % t-intervals" if n_seeds > 1 or res.groups else "")
        + f". Design speed {DESIGN_SPEED} m/s."
    )
    blocks.append(Block("p", intro))
    budget = _budget_sentence(res.bench, res.meta)
    if budget:
        blocks.append(Block("p", budget))
    skipped = res.meta.get("skipped") or []
    if skipped:
        blocks.append(
            Block(
                "p", "Not evaluated: " + "; ".join(skipped) + ". The tables leave these cells out."
            )
        )
    return blocks


def _budget_sentence(bench: dict[str, Any], meta: dict[str, Any]) -> str:
    # The quick benchmark says its learned rows are a short-budget run; a
    # full run states its wall time and machine.
    steps = sorted({int(t["timesteps"]) for t in bench.get("training", []) if t.get("timesteps")})
    if bench.get("mode") == "quick" and steps:
        return (
            f"The learned rows are a short-budget run ({'/'.join(f'{n:,}' for n in steps)} env "
            "steps per policy, where their learning curves have not flattened): "
            "`irs-bench --full` trains every learned contender to its plateau on more seeds."
        )
    total = bench.get("timings_s", {}).get("total_s")
    if bench.get("mode") == "sweep" and total:
        machine = meta.get("versions", {}).get("platform", "an unrecorded machine")
        runs = bench.get("sweep", {}).get("invocations", [])
        ran = bench.get("sweep", {}).get("ran")
        if len(runs) <= 1 and ran != 0:
            return (
                f"Wall time of the sweep (its training and evaluation cells): "
                f"{total / 3600:.2f} h, on {machine}."
            )
        parts = "; ".join(
            f"`{r['invocation']}` {r['cells']} cell(s), {r['cells_wall_s'] / 3600:.2f} h of "
            "cell time"
            for r in runs
        )
        last = (
            f"The last invocation ran {ran} cell(s) in {total / 3600:.2f} h"
            if ran is not None
            else f"The last invocation's wall time: {total / 3600:.2f} h"
        )
        return (
            f"The results' cells come from {len(runs)} invocation(s) of the sweep (a re-run "
            f"reuses every finished cell whose settings did not change): {parts}. {last}, "
            f"on {machine}."
        )
    return ""


def _summary_blocks(res: _Results) -> list[Block]:
    # Per maneuver a table: controller x plant condition, folded.
    agg = aggregate(res.rows, "nrmse", ("policy", "maneuver", "condition"), res.groups)
    inner = []
    for m in res.maneuvers:
        table = [
            [label]
            + [
                format_ci(agg[(label, m, c)], percent=True) if (label, m, c) in agg else "-"
                for c in res.conditions
            ]
            for label in res.shown
        ]
        inner += [Block("h3", f"`{m}`"), Block("table", (["controller", *res.conditions], table))]
    summary = "Mean NRMSE over the speed grid [%], per maneuver and plant condition"
    return [Block("h2", "Summary over the speed grid"), *details(summary, inner)]


def _nrmse_tables(res: _Results, sel: list[dict[str, Any]]) -> list[Block]:
    # One table per plant condition: NRMSE [%] per controller x speed.
    agg_speed = aggregate(sel, "nrmse", ("policy", "condition", "speed"), res.groups)
    blocks = [
        Block(
            "p",
            "NRMSE [%] per controller and speed [m/s] (* the design speed), one table per "
            "plant condition; mean over seeds with its 95 % interval.",
        )
    ]
    for condition in res.conditions:
        blocks.append(Block("h3", f"NRMSE [%], {condition}"))
        header = ["controller"] + [
            f"{u:g}" + ("*" if u == DESIGN_SPEED else "") for u in res.speeds
        ]
        table = []
        for label in res.shown:
            table.append(
                [label]
                + [
                    format_ci(agg_speed[(label, condition, u)], percent=True)
                    if (label, condition, u) in agg_speed
                    else "-"
                    for u in res.speeds
                ]
            )
        blocks.append(Block("table", (header, table)))
    return blocks


def _maneuver_blocks(res: _Results, maneuver: str) -> list[Block]:
    blocks = [Block("h2", f"Maneuver `{maneuver}`")]
    desc = res.settings.get("maneuver_descriptions", {}).get(maneuver)
    if desc:
        blocks.append(Block("p", desc + "."))
    sel = [r for r in res.rows if r["maneuver"] == maneuver]
    folder, conditions = res.folder, res.conditions
    name = f"figures/nrmse_{maneuver}.png"
    if figure_nrmse(res.rows, res.shown, maneuver, conditions, res.groups, folder / name):
        blocks.append(Block("figure", (name, f"NRMSE against speed, {maneuver}")))
    blocks += details(f"NRMSE [%] per speed, `{maneuver}`", _nrmse_tables(res, sel))
    trace_labels = [p for p in res.policies if p in {t["policy"] for t in res.traces}]
    traces = []
    for condition in conditions:
        name = f"figures/error_{maneuver}_{condition}.png"
        if figure_error_traces(res.traces, trace_labels, maneuver, condition, folder / name):
            caption = f"tracking error r - r_ref against time, {maneuver}, {condition}"
            traces.append(Block("figure", (name, caption)))
    blocks += details(f"Tracking error against time, `{maneuver}`", traces)
    other = ("peak_error", "rear_cmd_rms", "saturation_rear", "rate_limit_rear", "return")
    if any(math.isfinite(r["max_lateral_excursion"]) for r in sel):
        other = (*other, "max_lateral_excursion", "belt_departures")
    trace_speeds = [u for u in res.settings.get("trace_speeds", [DESIGN_SPEED]) if u in res.speeds]
    tables = _metric_tables(sel, other, res.shown, conditions, trace_speeds, res.groups)
    note = Block(
        "p",
        "peak error [rad/s], rear cmd rms [V], saturation rear and rate limit rear "
        "[fraction of time], return [-], max lateral excursion [m], belt departures "
        "[fraction of episodes] (the columns of `metrics.csv` of those names).",
    )
    blocks += details(f"Other metrics at the trace speeds, `{maneuver}`", [note, *tables])
    return blocks


def _lead_blocks(res: _Results) -> list[Block]:
    # The statistics, verdict and checks, then the performance profiles.
    blocks = benchmark_blocks(res.rows, res.groups, res.residuals)
    name = "figures/performance_profiles.png"
    learned = learned_names(res.rows, res.groups)
    oracles = oracle_names(res.rows, res.groups)
    if blocks and figure_profiles(res.rows, res.groups, learned, res.folder / name, oracles):
        blocks.append(Block("h2", "Performance profiles"))
        blocks.append(
            Block(
                "p",
                "The fraction of runs (maneuver x speed x car x training seed) with an NRMSE "
                "at most tau, per plant condition; learned policies drawn thick"
                + ("; the oracle bound grey and dashed." if oracles else "."),
            )
        )
        blocks.append(Block("figure", (name, "performance profiles")))
    return blocks


def _learning_blocks(res: _Results) -> list[Block]:
    runs = {
        t["label"]: (res.groups.get(t["label"], t["label"]), res.run_folder(t))
        for t in res.bench.get("training", [])
    }
    name = "figures/learning_curves.png"
    if not runs or not figure_learning_curves(runs, res.folder / name):
        return []
    return [
        Block("h2", "Learning curves"),
        Block(
            "p",
            "Each training run's evaluation NRMSE (the sine on its training distribution, the "
            "same episodes every time) against the env steps trained, one line per seed.",
        ),
        Block("figure", (name, "learning curves")),
    ]


def _adaptation_blocks(res: _Results) -> list[Block]:
    rows = read_csv(res.folder / "adaptation.csv")
    if not rows:
        return []
    header = ["controller", "NRMSE episode median [%]", "worst", "after window median [%]", "worst"]
    table = []
    for policy in _unique(r["policy"] for r in rows):
        ep = [r["nrmse_episode"] for r in rows if r["policy"] == policy]
        late = [r["nrmse_after_window"] for r in rows if r["policy"] == policy]
        table.append(
            [f"`{policy}`"]
            + [format_number(100 * f(v), 3) for v in (ep,) for f in (_median, max)]
            + [format_number(100 * f(v), 3) for v in (late,) for f in (_median, max)]
        )
    r0 = rows[0]
    blocks = [
        Block("h2", "The adaptive DAC after identification"),
        Block(
            "p",
            f"`adaptive_dac` identifies the car during its window (20 s) and then redesigns; "
            f"a 10 s episode ends inside the window, so here it runs with the fixed `dac` on "
            f"the {len(table and [r for r in rows if r['policy'] == rows[0]['policy']])} "
            f"{r0['condition']} test cars, 30 s of the sine at {r0['speed']:g} m/s, scored over "
            "the whole episode and after the window.",
        ),
        Block("table", (header, table)),
    ]
    figure = "figures/adaptation_parameter_error.png"
    if (res.folder / figure).is_file():
        blocks.append(Block("figure", (figure, "adaptive DAC: parameter error over time")))
    return blocks


def _median(values: list[float]) -> float:
    return (
        float(sorted(values)[len(values) // 2])
        if len(values) % 2
        else float(sum(sorted(values)[len(values) // 2 - 1 : len(values) // 2 + 1]) / 2)
    )


def _frequency_blocks(res: _Results) -> list[Block]:
    if not res.freq:
        return []
    blocks = [
        Block("h2", "Frequency-domain score (closed loop, measured on the env)"),
        Block(
            "p",
            "Front command -> yaw rate, measured with a multisine (0.125-6 Hz) on the env "
            "with the controller in the loop, against the reference model measured in the "
            "same episode: gain error [dB] and phase error [deg] at 0.5, 1 and 2 Hz, and the "
            "-3 dB bandwidth [Hz] of the closed loop (reference's in the last column).",
        ),
    ]
    cols = [k for k in FREQUENCY_COLUMNS if k in res.freq[0]]
    fspeeds = sorted({r["speed"] for r in res.freq})
    tables = _metric_tables(res.freq, cols, res.shown, res.conditions, fspeeds, res.groups)
    blocks += details("The frequency scores, per controller and speed", tables)
    for condition in res.conditions:
        for u in fspeeds:
            name = f"figures/frequency_{condition}_{u:g}.png"
            labels = [p for p in res.policies if any(r["policy"] == p for r in res.responses)]
            if figure_frequency(res.responses, labels, condition, u, res.folder / name):
                caption = f"closed-loop frequency response, {condition}, {u:g} m/s"
                blocks.append(Block("figure", (name, caption)))
    return blocks


def _model_blocks(res: _Results, vehicle: str) -> list[Block]:
    name = "figures/bode.png"
    figure_bode(vehicle, DESIGN_SPEED, res.folder / name)
    caption = f"Bode plot of {vehicle} at {DESIGN_SPEED} m/s, with and without actuator dynamics"
    return [
        Block("h2", "The model: command -> yaw rate of both steer paths"),
        Block("figure", (name, caption)),
    ]


def _appendix_blocks(res: _Results) -> list[Block]:
    # Training runs, the as-built cars, settings, seeds and versions.
    blocks = []
    bench, cars, meta = res.bench, res.cars, res.meta
    if bench.get("training"):
        blocks.append(Block("h2", "Training"))
        header = ["run", "algo", "seed", "timesteps", "wall [s]", "env kwargs", "folder"]
        table = [
            [
                t["label"],
                t["algo"],
                t["seed"],
                t["timesteps"],
                format_number(float(t.get("wall_s", math.nan)), 4),
                json.dumps(t.get("env_kwargs", {})),
                t["run_dir"],
            ]
            for t in bench["training"]
        ]
        blocks += details("The training runs", [Block("table", (header, table))])
    if cars:
        blocks.append(Block("h2", "The as-built cars"))
        header = list(cars[0])
        table = [[_car_cell(k, c[k]) for k in header] for c in cars]
        blocks += details(
            f"{len(cars)} test cars: each parameter's factor over the nominal value",
            [Block("table", (header, table))],
        )
    blocks.append(Block("h2", "Settings, seeds and versions"))
    info = {
        "settings": res.settings,
        "policies": meta.get("policies", []),
        "versions": meta.get("versions", {}),
    }
    if bench:
        info["bench"] = {k: v for k, v in bench.items() if k not in ("training",)}
    blocks += details(
        "settings, policies, versions (JSON)", [Block("code", json.dumps(info, indent=2))]
    )
    found = meta.get("versions", {})
    if found.get("git_commit"):
        blocks.append(Block("p", f"git commit: `{found['git_commit']}`"))
    else:
        blocks.append(
            Block(
                "p",
                f"git commit: unknown (not run from a git checkout of irs-gym); irs_gym "
                f"version `{found.get('irs_gym')}`",
            )
        )
    return blocks


def _car_cell(column: str, value: Any) -> str:
    # A cell of the as-built cars table: the condition's name, the seed, or a factor.
    if column == "seed":
        return str(int(value))
    if isinstance(value, str):
        return value
    return format_number(float(value), 4)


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
    res = _Results(
        folder=folder,
        rows=read_csv(folder / "metrics.csv"),
        freq=read_csv(folder / "frequency.csv"),
        responses=read_csv(folder / "frequency_response.csv"),
        traces=read_csv(folder / "traces.csv"),
        cars=read_csv(folder / "cars.csv"),
        meta=_read_json(folder / "metrics.json"),
        bench=_read_json(folder / "bench.json"),
    )
    (folder / "figures").mkdir(exist_ok=True)
    blocks = _intro_blocks(res, title) + _lead_blocks(res) + _learning_blocks(res)
    blocks += _summary_blocks(res)
    for maneuver in res.maneuvers:
        blocks += _maneuver_blocks(res, maneuver)
    blocks += _adaptation_blocks(res)
    blocks += _frequency_blocks(res)
    transfer = read_scale_transfer(folder)
    if transfer:
        section = scale_transfer_blocks(transfer)
        blocks += section[:2] + details("The cars and every controller's scores", section[2:])
    blocks += _model_blocks(res, vehicle)
    blocks += _appendix_blocks(res)
    md_path = folder / "report.md"
    md_path.write_text(to_markdown(blocks))
    (folder / "report.html").write_text(to_html(blocks, folder, title))
    return md_path
