"""Publish a benchmark run (quick or full): its report into the docs, its lead table in the README.

Run from the repository root after ``time irs-bench`` (or ``time irs-bench --full``)::

    python docs/publish_benchmark.py irs_bench_output --wall "5 min 12 s"
    python docs/publish_benchmark.py irs_bench_output/full --wall "1 h 5 min" \
        --machine "a 2-core machine (no GPU) that also ran the test suite"

The README's section says which preset it was (from the report's title).

It copies ``report.md`` and ``figures/`` of the run folder into
``docs/benchmark/latest/`` (replacing what was there) and rewrites the README's
section between ``<!-- results:start -->`` and ``<!-- results:end -->`` with the
run's command, its wall time, its lead table (controller x plant condition),
its verdict, its protocol checks and a link to the full report: all copied from the report,
none typed by hand.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "docs") not in sys.path:  # run as a script from anywhere: its sibling script
    sys.path.insert(0, str(ROOT / "docs"))

from publish_pretrained import portable_command  # noqa: E402

from train.report.build import benchmark_preset  # noqa: E402

LATEST = ROOT / "docs" / "benchmark" / "latest"
README = ROOT / "README.md"
START, END = "<!-- results:start -->", "<!-- results:end -->"
IDLE_MACHINE = "an idle 2-core machine (no GPU)"
"""What the README says the benchmark ran on, unless ``--machine`` says otherwise."""
LEAD_HEADING = "## Result: controller x plant condition"
VERDICT_HEADING = "### Verdict (generated from the numbers above)"
CHECKS_HEADING = "### Protocol checks"


def section(report: str, heading: str) -> str:
    """Return the body of the report's section under ``heading``, up to the next heading.

    Parameters
    ----------
    report : str
        The report's Markdown.
    heading : str
        The section's heading line, exactly.

    Returns
    -------
    str
        The section's lines after the heading, stripped.
    """
    lines = report.splitlines()
    try:
        first = lines.index(heading) + 1
    except ValueError:
        raise SystemExit(f"publish_benchmark: the report has no section {heading!r}") from None
    last = next((i for i in range(first, len(lines)) if lines[i].startswith("#")), len(lines))
    return "\n".join(lines[first:last]).strip()


def results_section(
    report: str, command: str, wall: str, commit: str, machine: str = IDLE_MACHINE
) -> str:
    """Build the README's results section from the report.

    Parameters
    ----------
    report : str
        The report's Markdown.
    command : str
        The command that made the run.
    wall : str
        Its wall time, as measured by ``time``.
    commit : str
        The git commit it ran.
    machine : str, optional
        The machine it ran on and what else ran there ("an idle 2-core
        machine (no GPU)").

    Returns
    -------
    str
        Markdown, between the two markers.
    """
    preset = benchmark_preset(report)
    lead = section(report, LEAD_HEADING)
    verdict = section(report, VERDICT_HEADING)
    checks = section(report, CHECKS_HEADING)
    return "\n".join(
        [
            START,
            f"## Results: the {preset} benchmark",
            "",
            f"`{command}` on {machine} took {wall} wall, at git commit "
            f"`{commit[:10]}`. Its lead table, verdict and protocol checks, copied from the report "
            "([`docs/benchmark/latest/report.md`](docs/benchmark/latest/report.md), with its "
            "figures, every cell and the settings):",
            "",
            lead,
            "",
            "The verdict, as the report words it from these numbers:",
            "",
            verdict,
            "",
            "The protocol's checks:",
            "",
            checks,
            END,
        ]
    )


def main(argv: list[str] | None = None) -> int:
    """Copy the run's report and figures into the docs and its lead table into the README."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the irs-bench output folder")
    parser.add_argument("--wall", required=True, help='the wall time `time` gave ("5 min 12 s")')
    parser.add_argument(
        "--machine",
        default=IDLE_MACHINE,
        help=f'the machine and what else ran on it (default "{IDLE_MACHINE}")',
    )
    args = parser.parse_args(argv)
    report_path = args.run / "report.md"
    if not report_path.is_file():
        parser.error(f"run: {report_path} does not exist (run irs-bench first)")
    report = report_path.read_text()
    bench = json.loads((args.run / "bench.json").read_text())
    commit = re.search(r"^git commit: `(\w+)`", report, re.M)
    if commit is None:
        parser.error(f"run: {report_path} names no git commit")
    readme = README.read_text()
    if START not in readme or END not in readme:
        parser.error(f"README.md has no {START} ... {END} section to replace")
    head, rest = readme.split(START, 1)
    tail = rest.split(END, 1)[1]
    new_readme = (
        head
        + results_section(
            report,
            portable_command(bench["command"], args.run.resolve()),
            args.wall,
            commit.group(1),
            args.machine,
        )
        + tail
    )
    if LATEST.exists():
        shutil.rmtree(LATEST)
    (LATEST / "figures").mkdir(parents=True)
    shutil.copy2(report_path, LATEST / "report.md")
    for figure in sorted((args.run / "figures").glob("*.png")):
        shutil.copy2(figure, LATEST / "figures" / figure.name)
    README.write_text(new_readme)
    print(f"publish_benchmark: {LATEST.relative_to(ROOT)} and README.md updated from {args.run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
