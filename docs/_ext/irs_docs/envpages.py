"""One page per registered env id, written from the env class's own docstring.

The page of an id is its entry point's docstring (:mod:`irs_docs.markdown`
reads it) plus what the docstring leaves to its parent class: an env class
that derives from another IRS env (``BicycleYawEnv``, ``TreadmillEnv`` derive
from ``YawTrackingEnv``) inherits the sections it does not write, and the
observation and option tables it extends. ``DEFAULTS`` of the class (the
options it sets differently from its parent) replace the parent's defaults
in the option table. A facts table (spaces, the vector env, the classes), the
default observation layout and a frame are read from an env made at build
time. Nothing here imports Sphinx.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import re
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from irs_docs.markdown import Docstring, Table, code_names, parse_docstring, to_myst
from irs_docs.names import canonical_name

__all__ = [
    "EnvFacts",
    "env_class",
    "env_facts",
    "env_page",
    "expected_options",
    "option_table",
    "page_slug",
]

MERGED_SECTIONS = ("Observation space", "Options")
"""Sections whose tables a derived env extends: the parent's table follows its own."""

LAST_SECTIONS = ("Version history",)
"""Sections kept at the end of a page."""


@dataclasses.dataclass(frozen=True)
class EnvFacts:
    """What an env made with its default options says about itself."""

    env_id: str
    class_path: str
    vector_class_path: str
    action_space: str
    observation_shape: tuple[int, ...]
    observation_dtype: str
    layout: tuple[tuple[str, int, int], ...]
    render_modes: tuple[str, ...]
    max_episode_steps: int | None


def _load(entry_point: str) -> Any:
    module, _, name = entry_point.partition(":")
    return getattr(importlib.import_module(module), name)


def env_class(env_id: str) -> type:
    """Return the class registered as ``env_id``'s entry point."""
    return _load(gym.spec(env_id).entry_point)


def page_slug(env_id: str) -> str:
    """File name of an id's page: ``"IRS/YawTracking-v1"`` -> ``"yaw_tracking"``."""
    name = env_id.rpartition("/")[2].rpartition("-v")[0]
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def env_facts(env_id: str) -> EnvFacts:
    """Make ``env_id`` with its default options and read its spaces and layout."""
    spec = gym.spec(env_id)
    cls, vec = _load(spec.entry_point), _load(spec.vector_entry_point)
    env = gym.make(env_id)
    try:
        layout = env.unwrapped.observation_layout
        entries = tuple(
            (name, sl.start, sl.stop) for name, sl in layout.slices.items() if sl.stop > sl.start
        )
        return EnvFacts(
            env_id=env_id,
            class_path=f"{cls.__module__}.{cls.__qualname__}",
            vector_class_path=f"{vec.__module__}.{vec.__qualname__}",
            action_space=str(env.action_space),
            observation_shape=tuple(env.observation_space.shape),
            observation_dtype=str(env.observation_space.dtype),
            layout=entries,
            render_modes=tuple(cls.metadata.get("render_modes", ())),
            max_episode_steps=spec.max_episode_steps,
        )
    finally:
        env.close()


def expected_options(cls: type) -> set[str]:
    """Return the options the code accepts for an env class (its page's table must list them).

    ``irs_gym.envs.options.OPTIONS``, ``render_mode`` and ``config``; the
    treadmill env adds ``irs_gym.envs.treadmill.config.TREADMILL_OPTIONS``
    (its ``driver`` and ``driver_options`` are of ``OPTIONS`` already).
    """
    from irs_gym.envs.options import OPTIONS
    from irs_gym.envs.treadmill.config import TREADMILL_OPTIONS

    names = {*OPTIONS, "render_mode", "config"}
    if getattr(cls, "TREADMILL", False):
        names |= set(TREADMILL_OPTIONS)
    return names


def _parent(cls: type) -> type | None:
    # The nearest base class that is itself a documented IRS env.
    for base in cls.__mro__[1:]:
        if "## " in (base.__doc__ or "") and hasattr(base, "ENV_NAME"):
            return base
    return None


def _doc(cls: type) -> Docstring:
    return parse_docstring(inspect.getdoc(cls) or "")


def _option_names(cell: str) -> list[str]:
    return code_names(cell)


def qualifier(cls: type) -> Callable[[str], str]:
    """Link targets of ``cls``'s docstring: a short or re-exported name -> its defining path."""

    def qualify(target: str) -> str:
        name = target.lstrip("~")
        if "<" in name:
            return target
        full = canonical_name(name, cls.__module__)
        if full is None or full == name:
            return target
        return f"~{full}" if target.startswith("~") or "." not in name else f"{name} <{full}>"

    return qualify


def option_table(cls: type) -> Table:
    """Return the env's option table: its own rows, then the parent's it does not replace.

    Defaults the class sets in ``DEFAULTS`` replace the parent's.

    Parameters
    ----------
    cls : type
        An env class.

    Returns
    -------
    Table
        Columns ``option``, ``default``, ``range``, ``meaning``.
    """
    own = _doc(cls).tables("Options")
    parent = _parent(cls)
    rows: list[list[str]] = []
    header: list[str] | None = None
    if own:
        header, rows = own[0].header, [list(r) for r in own[0].rows]
    if parent is not None:
        inherited = option_table(parent)
        header = header or inherited.header
        taken = {n for r in rows for n in _option_names(r[0])}
        rows += [list(r) for r in inherited.rows if not set(_option_names(r[0])) & taken]
        _apply_defaults(cls, parent, header, rows)
    if header is None:
        raise ValueError(f"{cls.__qualname__}'s docstring has no option table")
    return Table(header, rows)


def _apply_defaults(cls: type, parent: type, header: list[str], rows: list[list[str]]) -> None:
    changed = {
        k: v
        for k, v in getattr(cls, "DEFAULTS", {}).items()
        if getattr(parent, "DEFAULTS", {}).get(k, object()) != v
    }
    column = header.index("default")
    for name, value in changed.items():
        for row in rows:
            if name in _option_names(row[0]):
                shown = json.dumps(value) if isinstance(value, str) else repr(value)
                row[column] = f"``{shown}`` ({parent.ENV_NAME}: {row[column]})"


def _section_order(cls: type) -> list[tuple[str, str, str, type]]:
    # (key, title, text, class whose docstring wrote it), the parents' order first.
    doc = _doc(cls)
    parent = _parent(cls)
    own = {k: (doc.titles.get(k, k), text) for k, text in doc.sections.items()}
    if "Description" not in own and doc.intro:
        own = {"Description": ("Description", doc.intro), **own}
    if parent is None:
        return [(k, t, s, cls) for k, (t, s) in own.items()]
    out = []
    for key, title, text, origin in _section_order(parent):
        if key in own:
            mine = own.pop(key)
            out.append((key, mine[0], mine[1], cls))
        elif key not in LAST_SECTIONS:
            out.append((key, title, text, origin))
    rest = [(k, t, s, cls) for k, (t, s) in own.items()]
    return (
        out
        + [r for r in rest if r[0] not in LAST_SECTIONS]
        + [r for r in rest if r[0] in LAST_SECTIONS]
    )


def _facts_table(facts: EnvFacts) -> str:
    steps = f"{facts.max_episode_steps}" if facts.max_episode_steps else "none"
    rows = [
        ("Action space", f"`{facts.action_space}`"),
        (
            "Observation space",
            f"`Box` of shape `{facts.observation_shape}`, `{facts.observation_dtype}` "
            "(default options; the shape grows with `history`)",
        ),
        ("Make", f'`gymnasium.make("{facts.env_id}")`'),
        (
            "Vector env",
            f'`gymnasium.make_vec("{facts.env_id}", num_envs=N, '
            'vectorization_mode="vector_entry_point")`: '
            f"{{py:class}}`~{facts.vector_class_path}`",
        ),
        ("Class", f"{{py:class}}`{facts.class_path}`"),
        ("Registered `max_episode_steps`", steps),
        ("Render modes", ", ".join(f'`"{m}"`' for m in facts.render_modes)),
    ]
    lines = ["| | |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)


def _layout_table(facts: EnvFacts) -> str:
    lines = ["| entry | indices |", "|---|---|"]
    for name, start, stop in facts.layout:
        where = f"{start}" if stop == start + 1 else f"{start} .. {stop - 1}"
        lines.append(f"| `{name}` | {where} |")
    return "\n".join(lines)


def env_page(
    env_id: str,
    facts: EnvFacts,
    frame: str | None = None,
    frame_caption: str = "",
    page_of: dict[str, str] | None = None,
) -> str:
    """Return the MyST page of an env id.

    Parameters
    ----------
    env_id : str
        Registered id.
    facts : EnvFacts
        From :func:`env_facts`.
    frame : str, optional
        Path of the rendered frame, relative to the page.
    frame_caption : str, optional
        What the frame shows.
    page_of : dict, optional
        Env name -> page document name, to link inherited sections.

    Returns
    -------
    str
        The page.
    """
    cls = env_class(env_id)
    doc = _doc(cls)
    page_of = page_of or {}
    out = [
        f"({page_slug(env_id)})=",
        "",
        f"# {env_id}",
        "",
        to_myst(doc.summary, qualifier(cls)),
        "",
    ]
    if frame:
        out += [
            f"```{{figure}} {frame}",
            f':alt: a frame of {env_id} (render_mode="rgb_array")',
            ":width: 640px",
            "",
            frame_caption,
            "```",
            "",
        ]
    out += [_facts_table(facts), ""]
    out += [
        "This page is generated from the docstring of "
        f"{{py:class}}`{facts.class_path}` when the documentation is built.",
        "",
    ]
    for key, title, text, origin in _section_order(cls):
        out += [f"## {title}", ""]
        qualify = qualifier(origin)
        if origin is not cls:
            link = page_of.get(origin.ENV_NAME)
            name = f"{{doc}}`{origin.ENV_NAME} <{link}>`" if link else f"`{origin.ENV_NAME}`"
            out += [f"*As in {name}:*", ""]
        if key == "Options":
            out += _options_section(cls, text, qualify)
        else:
            out += [to_myst(text, qualify), ""]
            parent = _parent(cls)
            if key in MERGED_SECTIONS and origin is cls and parent is not None:
                tables = _doc(parent).tables(key)
                if tables:
                    md = to_myst(tables[0].to_markdown(), qualifier(parent))
                    out += [f"Entries of `{parent.ENV_NAME}`:", "", md, ""]
        if key == "Observation space":
            out += [
                "Default layout (default options, so `history = 0`), from "
                "`env.unwrapped.observation_layout`:",
                "",
                _layout_table(facts),
                "",
            ]
    return "\n".join(out).rstrip() + "\n"


def _options_section(cls: type, text: str, qualify: Callable[[str], str]) -> list[str]:
    # The merged option table in place of the section's first table, the prose kept.
    table = option_table(cls).to_markdown()
    lines, out, done = text.splitlines(), [], False
    i = 0
    while i < len(lines):
        if lines[i].lstrip().startswith("|"):
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                i += 1
            if not done:
                out.append(table)
                done = True
            continue
        out.append(lines[i])
        i += 1
    if not done:
        out = [table, "", *out]
    return [to_myst("\n".join(out), qualify), ""]
