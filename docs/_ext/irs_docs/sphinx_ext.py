"""The Sphinx extension of the irs-gym docs: pages written from the code.

At ``builder-inited`` it writes, before Sphinx reads the sources:

- ``environments/<slug>.md``: one page per registered env id, from the env
  class's docstring (:mod:`irs_docs.envpages`), with a frame rendered with
  ``render_mode="rgb_array"`` (``environments/_frames/<slug>.png``,
  :mod:`irs_docs.frames`);
- ``_generated/*.md``: the vehicle catalogue and its sources, the similitude
  table, the controllers' table, the benchmark protocol
  (:mod:`irs_docs.tables`), included by the hand-written pages;
- ``benchmark/report.md``: the committed benchmark report of
  ``benchmark/latest/`` when it is there, else a page that says it is not.

It also adds the ``program-help`` directive (a program's ``--help``, from its
``build_parser()``), shows the env classes' Markdown docstrings in the API
reference as a link to their page, resolves cross-references to re-exported
names, and checks that every registered controller has its section on the
controllers page.
"""

from __future__ import annotations

import os
import re
import types
from pathlib import Path
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

from irs_docs import apipages, envpages, frames, names, tables

__all__ = ["setup"]

logger = logging.getLogger(__name__)

ENV_DIR = "environments"
"""Folder of the env pages, under the docs' source folder."""

GENERATED_DIR = "_generated"
"""Folder of the generated includes (excluded from the sources)."""

REPORT_DIR = "benchmark/latest"
"""The committed benchmark report (``report.md`` and ``figures/``)."""


def _write(path: Path, text: str) -> None:
    # Write only on change, so that Sphinx does not re-read unchanged pages.
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _env_pages(src: Path) -> None:
    import irs_gym

    pages = {envpages.env_class(i).ENV_NAME: envpages.page_slug(i) for i in irs_gym.ENV_IDS}
    for env_id in irs_gym.ENV_IDS:
        slug = envpages.page_slug(env_id)
        frame = src / ENV_DIR / "_frames" / f"{slug}.png"
        shape, caption = frames.render_frame(env_id, frame)
        caption = f"A `{shape[1]} x {shape[0]}` frame of {caption}"
        facts = envpages.env_facts(env_id)
        text = envpages.env_page(env_id, facts, f"_frames/{slug}.png", caption, pages)
        _write(src / ENV_DIR / f"{slug}.md", text)
    toctree = ["```{toctree}", ":maxdepth: 1", "", *pages.values(), "```"]
    _write(src / GENERATED_DIR / "env_toctree.md", "\n".join(toctree) + "\n")


def _report_page(src: Path) -> None:
    report = src / REPORT_DIR / "report.md"
    from train.report.build import benchmark_preset

    full = report.exists() and benchmark_preset(report.read_text()) == "full"
    preset, command = ("full", "irs-bench --full") if full else ("quick", "irs-bench")
    out = "irs_bench_output/full" if full else "irs_bench_output"
    head = [
        "(benchmark-report)=",
        "",
        f"# The latest {preset}-benchmark report",
        "",
    ]
    if report.exists():
        body = [
            f"The report below is the committed output of a run of `{command}` (the {preset} "
            f"benchmark): `docs/{REPORT_DIR}/report.md` and its `figures/`, as the program "
            "wrote them; its first section gives the command that made it, its last the "
            f"settings, seeds, versions and git commit. To refresh it, run `time {command}`, "
            f"then `python docs/publish_benchmark.py {out} --wall TIME` (it "
            f"copies the report and its figures into `docs/{REPORT_DIR}/` and the lead table "
            f"into the README) and `python docs/publish_pretrained.py {out}` (the shipped "
            "runs), and commit them.",
            "",
            "```{include} latest/report.md",
            ":relative-images:",
            ":heading-offset: 1",
            "```",
        ]
    else:
        body = [
            f"**No report is committed**: `docs/{REPORT_DIR}/report.md` is not in this "
            "checkout, so this page has no results. Run `irs-bench` (3-6 minutes on 2 "
            "CPU cores), then `python docs/publish_benchmark.py irs_bench_output --wall "
            "TIME`, and rebuild the docs to show one here.",
        ]
    _write(src / "benchmark" / "report.md", "\n".join(head + body) + "\n")


def generate(app: Sphinx) -> None:
    """Write the generated pages and includes (``builder-inited``)."""
    src = Path(app.srcdir)
    gen = src / GENERATED_DIR
    _env_pages(src)
    _write(gen / "catalogue.md", tables.catalogue_table() + "\n")
    _write(gen / "catalogue_sources.md", tables.catalogue_sources() + "\n")
    _write(gen / "similitude.md", tables.similitude_markdown() + "\n")
    defaults = []
    for path in tables.PARAMETER_CLASSES:
        defaults += [f"{{py:class}}`{path}`:", "", tables.parameter_defaults(path), ""]
    _write(gen / "parameter_defaults.md", "\n".join(defaults))
    _write(gen / "controllers.md", tables.controllers_table() + "\n")
    _write(gen / "protocol.md", tables.module_constants("train.evaluation.protocol"))
    _write(gen / "bench_constants.md", tables.module_constants("train.bench.config"))
    _write(gen / "bench_presets.md", tables.preset_tables("train.bench.config"))
    for name, module, mapping in (
        ("metrics_columns", "train.evaluation.results", "COLUMNS"),
        ("frequency_columns", "train.evaluation.frequency", "FREQUENCY_COLUMNS"),
    ):
        table = tables.descriptions_table(module, mapping, ["column", "meaning"])
        _write(gen / f"{name}.md", table + "\n")
    _report_page(src)
    for module in app.config.autosummary_context.get("shadowed_modules", ()):
        _write(src / "api" / "modules" / f"{module}.rst", apipages.shadowed_page(module))


def markdown_docstring(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Show an env class's Markdown docstring as its summary and a link to its page.

    The env pages render these docstrings; reST cannot. The numpydoc sections
    after the Markdown (the constructor's ``Parameters``) are kept.
    """
    if what != "class" or not any(line.startswith("## ") for line in lines):
        return
    env_name = getattr(obj, "ENV_NAME", None)
    if env_name is None:
        return
    import gymnasium as gym

    slug = envpages.page_slug(gym.spec(env_name).id)
    tail: list[str] = []
    for k in range(len(lines) - 1):
        rule = lines[k + 1].strip()
        if rule and set(rule) == {"-"} and lines[k].strip() and not lines[k].startswith("#"):
            tail = lines[k:]
            break
    summary = lines[0]
    lines[:] = [
        summary,
        "",
        f"Its manual (spaces, reward, ``info``, every option, a rendered frame) is the page "
        f":doc:`/{ENV_DIR}/{slug}`, generated from this docstring.",
        "",
        *tail,
    ]


def resolve_reexport(app: Sphinx, env: Any, node: Any, contnode: Any) -> Any:
    """Resolve a Python cross-reference to a re-exported or short name (``missing-reference``)."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    full = names.canonical_name(target, node.get("py:module"), node.get("py:class"))
    if full is None:
        return None
    domain = env.get_domain("py")
    candidates = [full]
    obj = names.lookup(target, node.get("py:module"), node.get("py:class"))
    if obj is not None and not isinstance(obj, (type, types.ModuleType, types.FunctionType)):
        # Data: documented where it is defined, found by identity among the documented names.
        last = "." + target.rpartition(".")[2]
        candidates += [n for n in domain.objects if n.endswith(last) and names.lookup(n) is obj]
    for candidate in candidates:
        for reftype in (node["reftype"], "obj"):
            found = domain.resolve_xref(
                env, node["refdoc"], app.builder, reftype, candidate, node, contnode
            )
            if found is not None:
                return found
    return None


def no_signature(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, signature: Any, annotation: Any
) -> tuple[()] | None:
    """Keep an object that has no signature without one (``autodoc-process-signature``).

    Sphinx 9.0 fails with "list assignment index out of range" when a handler
    (numpydoc's) gives a signature to an object autodoc found none for (a
    type alias such as ``PolicyState = dict[str, NDArray]``). An empty tuple
    ends the event (it is not ``None``) and changes nothing (it is false).
    """
    return () if signature is None else None


class ProgramHelp(SphinxDirective):
    """``.. program-help:: train.commands.train``: the program's ``--help`` text.

    The module's ``build_parser()`` formats it, 100 columns wide; the path of
    the source checkout is shown relative to it.
    """

    required_arguments = 1
    option_spec: ClassVar[dict[str, Any]] = {"width": directives.positive_int}

    def run(self) -> list[nodes.Node]:
        import importlib

        module = importlib.import_module(self.arguments[0])
        width = self.options.get("width", 100)
        previous = os.environ.get("COLUMNS")
        os.environ["COLUMNS"] = str(width)
        try:
            text = module.build_parser().format_help()
        finally:
            if previous is None:
                os.environ.pop("COLUMNS", None)
            else:
                os.environ["COLUMNS"] = previous
        root = str(Path(self.env.srcdir).parent) + os.sep
        text = text.replace(root, "")
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def check_controllers(app: Sphinx, env: Any) -> None:
    """Warn for a registered controller without its section on the controllers page."""
    import baselines

    labels = env.domaindata["std"]["labels"]
    for name in baselines.list_policies():
        label = f"controller-{name.replace('_', '-')}"
        if label not in labels:
            logger.warning(
                "controller %r has no section on the controllers page (label (%s)=)", name, label
            )


def check_programs(app: Sphinx, env: Any) -> None:
    """Warn for a console script of ``pyproject.toml`` without its ``--help`` in the docs."""
    root = Path(app.srcdir).parent
    scripts = re.findall(
        r'^([\w-]+)\s*=\s*"([\w.]+):main"', (root / "pyproject.toml").read_text(), re.M
    )
    page = (Path(app.srcdir) / "api" / "programs.md").read_text()
    for program, module in scripts:
        if f"```{{program-help}} {module}" not in page:
            logger.warning(
                "program %s (%s) has no program-help on api/programs.md", program, module
            )


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the extension."""
    app.connect("builder-inited", generate)
    app.connect("autodoc-process-docstring", markdown_docstring, priority=400)
    app.connect("missing-reference", resolve_reexport)
    app.connect("autodoc-process-signature", no_signature, priority=400)
    app.connect("env-check-consistency", check_controllers)
    app.connect("env-check-consistency", check_programs)
    app.add_directive("program-help", ProgramHelp)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
