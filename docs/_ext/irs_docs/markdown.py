"""Read the env classes' Markdown docstrings: sections, pipe tables, reST roles.

The env classes' docstrings are Gymnasium-style Markdown (``## Description``
sections, pipe tables) with a few reST habits (``:class:`...``` roles,
``::`` literal blocks). This module splits such a docstring into sections,
parses its pipe tables (a row whose first cell is empty continues the row
above it, so that a long cell can wrap in the source) and writes clean MyST
Markdown back. It imports nothing from Sphinx, so the tests can use it.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = [
    "Docstring",
    "Table",
    "code_names",
    "parse_docstring",
    "parse_table",
    "split_row",
    "to_myst",
]

_ROLE = re.compile(r":(?:py:)?(class|mod|func|meth|attr|data|exc|obj|doc|ref):`([^`]+)`")
_NUMPYDOC_HEADER = re.compile(r"^[A-Z][A-Za-z ]+$")
_CODE = re.compile(r"(`+)(.+?)\1")


@dataclass
class Table:
    """A pipe table: header cells and the rows, continuation rows merged."""

    header: list[str]
    rows: list[list[str]]

    def column(self, name: str) -> list[str]:
        """Return the cells of the column called ``name``."""
        index = self.header.index(name)
        return [row[index] for row in self.rows]

    def to_markdown(self) -> str:
        """Return the table as a Markdown pipe table (pipes inside cells escaped)."""
        lines = [_join(self.header), "|" + "---|" * len(self.header)]
        lines += [_join(row) for row in self.rows]
        return "\n".join(lines)


@dataclass
class Docstring:
    """An env docstring: its summary, its intro and its ``## `` sections in order."""

    summary: str
    intro: str
    sections: dict[str, str] = field(default_factory=dict)
    titles: dict[str, str] = field(default_factory=dict)

    def tables(self, section: str) -> list[Table]:
        """Return the pipe tables of a section (none if the section is missing)."""
        return [parse_table(block) for block in _table_blocks(self.sections.get(section, ""))]


def split_row(line: str) -> list[str]:
    """Split a pipe-table row into its cells; a ``|`` inside a code span is text.

    Parameters
    ----------
    line : str
        A row such as ``| ``a`` | ``|x|`` |``.

    Returns
    -------
    list of str
        The stripped cells.
    """
    text = line.strip()
    if text.startswith("|"):
        text = text[1:]
    if text.endswith("|") and not text.endswith("\\|"):
        text = text[:-1]
    cells, current, i, fence = [], [], 0, 0
    while i < len(text):
        char = text[i]
        if char == "`":
            run = len(text[i:]) - len(text[i:].lstrip("`"))
            if fence == 0:
                fence = run
            elif run == fence:
                fence = 0
            current.append("`" * run)
            i += run
            continue
        if char == "\\" and text[i + 1 : i + 2] == "|":
            current.append("|")
            i += 2
            continue
        if char == "|" and fence == 0:
            cells.append("".join(current).strip())
            current = []
        else:
            current.append(char)
        i += 1
    cells.append("".join(current).strip())
    return cells


def parse_table(block: str) -> Table:
    """Parse a pipe table; a row with an empty first cell continues the row above.

    Parameters
    ----------
    block : str
        The table's lines: header, the ``|---|`` rule, rows.

    Returns
    -------
    Table
        Header and rows, each row as long as the header.

    Raises
    ------
    ValueError
        If a row has more cells than the header or the first row continues nothing.
    """
    lines = [line for line in block.strip().splitlines() if line.strip()]
    header = split_row(lines[0])
    rows: list[list[str]] = []
    for line in lines[2:]:
        cells = split_row(line)
        if len(cells) > len(header):
            raise ValueError(f"table row has {len(cells)} cells, header {len(header)}: {line!r}")
        cells += [""] * (len(header) - len(cells))
        if cells[0] == "":
            if not rows:
                raise ValueError(f"the first table row continues nothing: {line!r}")
            for k, cell in enumerate(cells):
                if cell:
                    rows[-1][k] = f"{rows[-1][k]} {cell}".strip()
        else:
            rows.append(cells)
    return Table(header, rows)


def code_names(cell: str) -> list[str]:
    """Return the code spans of a cell, unquoted: ``"``a``, ``b``"`` -> ``["a", "b"]``."""
    return [m.group(2).strip() for m in _CODE.finditer(cell)]


def parse_docstring(doc: str) -> Docstring:
    """Split a dedented env docstring into summary, intro and ``## `` sections.

    Trailing numpydoc sections (``Parameters`` underlined with dashes) are
    left out: they document the constructor, which the API reference shows.

    Parameters
    ----------
    doc : str
        ``inspect.getdoc(cls)``.

    Returns
    -------
    Docstring
        The parts.
    """
    lines = doc.splitlines()
    # Drop numpydoc sections: a capitalized title line underlined with dashes.
    for k in range(len(lines) - 1):
        title, rule = lines[k].strip(), lines[k + 1].strip()
        if rule and set(rule) == {"-"} and _NUMPYDOC_HEADER.match(title):
            lines = lines[:k]
            break
    summary = lines[0].strip() if lines else ""
    intro: list[str] = []
    sections: dict[str, list[str]] = {}
    titles: dict[str, str] = {}
    current: list[str] = intro
    for line in lines[1:]:
        if line.startswith("## "):
            title = line[3:].strip()
            key = title.split(" (")[0].strip()
            titles[key] = title
            current = sections.setdefault(key, [])
        else:
            current.append(line)
    return Docstring(
        summary=summary,
        intro="\n".join(intro).strip(),
        sections={k: "\n".join(v).strip() for k, v in sections.items()},
        titles=titles,
    )


def to_myst(text: str, qualify: Callable[[str], str] | None = None) -> str:
    """Write docstring Markdown as MyST: roles, literal blocks and tables made clean.

    ``:class:`x``` becomes ``{py:class}`x```, a paragraph ending in ``::``
    and its indented block become a paragraph ending in ``:`` and a fenced
    block, and every pipe table is re-written with its continuation rows
    merged and the pipes inside its cells escaped.

    Parameters
    ----------
    text : str
        A section's text.
    qualify : callable, optional
        Maps a role's target to the name it should link to (for example a
        short class name to its full dotted name); by default unchanged.

    Returns
    -------
    str
        MyST Markdown.
    """
    qualify = qualify or (lambda target: target)
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith("|"):
            j = i
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                j += 1
            out.append(_roles(parse_table("\n".join(lines[i:j])).to_markdown(), qualify))
            i = j
            continue
        if line.rstrip().endswith("::") and not line.strip().startswith(".."):
            out.append(_roles(line.rstrip()[:-1], qualify))
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            block = []
            while j < len(lines) and (not lines[j].strip() or lines[j].startswith("    ")):
                block.append(lines[j][4:])
                j += 1
            while block and not block[-1].strip():
                block.pop()
            out += ["", "```text", *block, "```", ""]
            i = j
            continue
        out.append(_roles(line, qualify))
        i += 1
    return "\n".join(out).strip()


def _roles(line: str, qualify: Callable[[str], str]) -> str:
    def convert(m: re.Match[str]) -> str:
        if m.group(1) in ("doc", "ref"):
            return f"{{{m.group(1)}}}`{m.group(2)}`"
        return f"{{py:{m.group(1)}}}`{qualify(m.group(2))}`"

    return _ROLE.sub(convert, line)


def _join(cells: list[str]) -> str:
    return "| " + " | ".join(_escape_pipes(c) for c in cells) + " |"


def _escape_pipes(cell: str) -> str:
    return cell.replace("|", "\\|")


def _table_blocks(text: str) -> list[str]:
    blocks, current = [], []
    for line in text.splitlines():
        if line.lstrip().startswith("|"):
            current.append(line)
        elif current:
            blocks.append("\n".join(current))
            current = []
    if current:
        blocks.append("\n".join(current))
    return blocks
