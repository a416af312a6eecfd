"""The report as a list of blocks, written as Markdown or as self-contained HTML.

A ``"details"`` block folds its blocks behind a one-line summary (HTML's
``<details>``, which GitHub, MyST and every browser show closed until
clicked): the long tables of the report sit in them, so that the page reads
as its verdict, its lead table and its figures.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from train.report.tables import markdown_table

__all__ = ["Block", "details", "to_html", "to_markdown"]


@dataclass(frozen=True)
class Block:
    """One block of a report: a heading, paragraph, table, figure or code listing.

    Attributes
    ----------
    kind : str
        ``"h1"``, ``"h2"``, ``"h3"``, ``"p"``, ``"table"`` (content: header, rows),
        ``"figure"`` (content: path relative to the report, caption), ``"code"`` or
        ``"details"`` (content: summary, blocks; a heading inside is written as a
        bold line, since a folded section holds no page headings).
    content : object
        The text, or the pair described above.
    """

    kind: str  # "h1", "h2", "h3", "p", "table", "figure", "code", "details"
    content: Any


def details(summary: str, blocks: Sequence[Block]) -> list[Block]:
    """Return ``blocks`` folded behind ``summary`` (none when ``blocks`` is empty).

    Parameters
    ----------
    summary : str
        The one line shown while folded (``code`` spans allowed).
    blocks : sequence of Block
        What unfolds.

    Returns
    -------
    list of Block
        One ``"details"`` block, or an empty list.
    """
    return [Block("details", (summary, list(blocks)))] if blocks else []


def to_markdown(blocks: Sequence[Block], *, folded: bool = False) -> str:
    """Return the blocks as Markdown (``<details>`` for the folded ones)."""
    out: list[str] = []
    for b in blocks:
        if b.kind in ("h1", "h2", "h3") and folded:
            out.append(f"**{b.content}**")
        elif b.kind in ("h1", "h2", "h3"):
            out.append("#" * int(b.kind[1]) + " " + b.content)
        elif b.kind == "details":
            summary, inner = b.content
            # Blank lines around the inner Markdown, so that it is parsed as Markdown.
            out.append(f"<details>\n<summary>{_inline(summary)}</summary>\n")
            out.append(to_markdown(inner, folded=True).rstrip())
            out.append("\n</details>")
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


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f0f0f0; }
img { max-width: 100%; }
details { margin: 0.8em 0; }
summary { cursor: pointer; font-weight: 600; }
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


def to_html(blocks: Sequence[Block], folder: Path, title: str) -> str:
    """Return the blocks as one self-contained HTML page (figures from ``folder``, base64)."""
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
    ]
    out += _html_blocks(blocks, folder)
    out.append("</body></html>")
    return "\n".join(out)


def _html_blocks(blocks: Sequence[Block], folder: Path, folded: bool = False) -> list[str]:
    out = []
    for b in blocks:
        if b.kind in ("h1", "h2", "h3") and folded:
            out.append(f"<p><strong>{_inline(b.content)}</strong></p>")
        elif b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{_inline(b.content)}</{b.kind}>")
        elif b.kind == "details":
            summary, inner = b.content
            out.append(f"<details><summary>{_inline(summary)}</summary>")
            out += _html_blocks(inner, folder, folded=True)
            out.append("</details>")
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
    return out
