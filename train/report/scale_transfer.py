"""The scale transfer in the report: the cars, the summary, the similitude study.

The tables of :mod:`train.evaluation.scale_transfer`'s results, as
``(header, rows)`` pairs of strings (:func:`~train.report.tables.markdown_table`
prints them), and the report section built from them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from train.report.document import Block
from train.report.tables import format_percent

__all__ = ["scale_transfer_blocks", "similitude_tables", "summary_table", "twin_table"]


def summary_table(summary: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Return the summary as a table: NRMSE [%] on each car and the carried-over fractions [%].

    Parameters
    ----------
    summary : sequence of dict
        ``ScaleTransferResult.summary`` rows.

    Returns
    -------
    header : list of str
    rows : list of list of str
    """
    header = [
        "controller", "maneuver", "condition", "IRS NRMSE [%]", "Pi twin NRMSE [%]",
        "carried [%]", "friction twin NRMSE [%]", "carried [%]",
    ]  # fmt: skip
    table = [
        [
            r["policy"],
            r["maneuver"],
            r["condition"],
            format_percent(r["nrmse_irs"]),
            format_percent(r["nrmse_pi_twin"]),
            format_percent(r["carried_pi_twin"]),
            format_percent(r["nrmse_friction_twin"]),
            format_percent(r["carried_friction_twin"]),
        ]
        for r in summary
    ]
    return header, table


def twin_table(twins: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Return the cars as a table: speed, size, friction, time ratio, friction group, mismatch.

    Parameters
    ----------
    twins : sequence of dict
        ``ScaleTransferResult.twins`` rows.

    Returns
    -------
    header : list of str
    rows : list of list of str
    """
    header = [
        "car", "vehicle", "speed [m/s]", "mass [kg]", "wheelbase [m]", "mu [-]",
        "time ratio lambda [-]", "mu g L / U^2 [-]", "Pi mismatch [-]",
    ]  # fmt: skip
    table = [
        [
            t["car"],
            t["vehicle"],
            f"{t['speed']:.4g}",
            f"{t['mass']:.4g}",
            f"{t['wheelbase']:.4g}",
            f"{t['friction_coefficient']:.4g}",
            f"{t['time_ratio']:.4g}",
            f"{t['friction_group']:.4g}",
            f"{t['pi_mismatch']:.1e}",
        ]
        for t in twins
    ]
    return header, table


def similitude_tables(
    studies: Sequence[dict[str, Any]],
) -> list[tuple[str, list[str], list[list[str]]]]:
    """Return one table per twin of the nonlinear-range similitude study.

    Parameters
    ----------
    studies : sequence of dict
        ``ScaleTransferResult.studies`` records.

    Returns
    -------
    list of (title, header, rows)
        Per front command step: the steady front angle, the final and peak
        normalized yaw rates ``r L / U`` of both cars and of the linear model,
        the largest difference over the IRS car's peak, and the largest front
        slip over the saturation slip of each car.
    """
    header = [
        "cmd [V]", "delta_f [rad]", "rho final IRS", "rho final twin", "rho final linear",
        "rho peak IRS", "rho peak twin", "max diff / peak", "slip / slip_sat IRS",
        "slip / slip_sat twin",
    ]  # fmt: skip
    out = []
    for s in studies:
        title = (
            f"{s['car']}: {s['scale_name']} at {s['scale_speed']:g} m/s vs {s['full_name']} at "
            f"{s['full_speed']:.4g} m/s, {s['tire_model']} tires, friction groups "
            f"{s['scale_friction_group']:.3g} vs {s['full_friction_group']:.3g}, "
            f"{s['duration']:g} L/U per step"
        )
        rows = [
            [
                f"{r['amplitude']:.3g}",
                f"{r['steer_angle']:.4f}",
                f"{r['scale_final']:.4f}",
                f"{r['full_final']:.4f}",
                f"{r['linear_final']:.4f}",
                f"{r['scale_peak']:.4f}",
                f"{r['full_peak']:.4f}",
                f"{r['difference']:.2e}",
                f"{r['scale_slip']:.3f}",
                f"{r['full_slip']:.3f}",
            ]
            for r in s["rows"]
        ]
        out.append((title, header, rows))
    return out


def scale_transfer_blocks(data: dict[str, Any]) -> list[Block]:
    """Return the report's scale-transfer section.

    Parameters
    ----------
    data : dict
        The content of ``scale_transfer.json``
        (:func:`~train.evaluation.scale_transfer.write_scale_transfer`).

    Returns
    -------
    list of Block
        The section.
    """
    s = data["settings"]
    episode = f"{s['episode_length']:g} s episodes" if s.get("episode_length") else "full episodes"
    blocks = [
        Block("h2", "Scale transfer: the IRS controllers on the Pi-matched full-size car"),
        Block(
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
        Block("table", twin_table(data["twins"])),
        Block("table", summary_table(data["summary"])),
        Block("h3", "Nonlinear-range similitude: front command steps"),
        Block(
            "p",
            "Normalized yaw rate rho = r L / U of the IRS car and each twin after front "
            "command steps of increasing amplitude (no rear steer), the linear model's steady "
            "value, the largest difference over the run divided by the IRS car's peak, and the "
            "largest front slip angle over the tire's saturation slip (> 1: the front axle "
            "slides).",
        ),
    ]
    for title, header, rows in similitude_tables(data["studies"]):
        blocks.append(Block("p", title + ":"))
        blocks.append(Block("table", (header, rows)))
    return blocks
