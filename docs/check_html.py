"""Check the built documentation: env pages, tutorials, markup, figure widths.

    python docs/check_html.py docs/_build/html [--screenshots DIR]

For each registered env id the page ``environments/<slug>.html`` must exist and
hold the action, observation and option tables, with every option the code
accepts in the option table (and no other), each with a default and a range,
and a rendered frame: an image whose file is a 640 x 480 PNG. Every tutorial
of ``docs/tutorials`` must have its page with its output. On every page, no
reST role may be left as text (``:mod:``, ``:func:``, ``:class:`` ... outside
code listings: a docstring rendered without its roles converted), and no image
may be wider than the theme's text column (:data:`CONTENT_WIDTH_PX`) unless the
page sizes it (a ``width`` attribute or style within the column). With
``--screenshots DIR`` and a headless Chromium on the machine (Debian:
``apt-get install chromium``), it also opens each env page in the browser and
writes a screenshot there. Exits 1 with one line per problem.
"""

from __future__ import annotations

import argparse
import re
import shutil
import struct
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS.parent))
sys.path.insert(0, str(DOCS / "_ext"))

from irs_docs.envpages import env_class, expected_options, page_slug  # noqa: E402

CONTENT_WIDTH_PX = 736
"""furo's text column: 46 em at 16 px [px]; a wider image is shrunk, its text unreadable."""

ROLES = ("mod", "func", "class", "meth", "attr", "data", "obj", "exc", "ref", "doc", "term")
"""The roles whose literal text on a page means a docstring was shown unconverted."""

_ROLE = re.compile(r":(?:py:)?(?:" + "|".join(ROLES) + r"):`?[\w~.<]")

SKIPPED_DIRS = ("_modules", "_sources", "_static", "_images", "_downloads")
"""Folders of the build whose pages are not prose (highlighted sources, copies)."""


class _Page(HTMLParser):
    """The tables (header cells, rows of cells with their ``<code>`` texts) and images."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[dict[str, list]] = []
        self.images: list[tuple[str, str]] = []
        self._cell: list[str] | None = None
        self._codes: list[str] | None = None
        self._code_depth = 0
        self._row: list[tuple[str, list[str]]] | None = None
        self._in_head = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "table":
            self.tables.append({"header": [], "rows": []})
        elif tag == "thead":
            self._in_head = True
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell, self._codes = [], []
        elif tag == "code" and self._cell is not None:
            self._code_depth += 1
            self._codes.append("")
        elif tag == "img":
            found = dict(attrs)
            if found.get("src"):
                self.images.append((found["src"] or "", found.get("alt") or ""))

    def handle_endtag(self, tag: str) -> None:
        if tag == "thead":
            self._in_head = False
        elif tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append((" ".join("".join(self._cell).split()), self._codes or []))
            self._cell = self._codes = None
        elif tag == "tr" and self._row is not None and self.tables:
            table = self.tables[-1]
            if self._in_head:
                table["header"] = [text for text, _ in self._row]
            else:
                table["rows"].append(self._row)
            self._row = None
        elif tag == "code" and self._code_depth:
            self._code_depth -= 1

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)
        if self._code_depth and self._codes:
            self._codes[-1] += data


class _Prose(HTMLParser):
    """A page's text outside code listings, and its images with their attributes."""

    SKIP = ("pre", "script", "style", "textarea")

    def __init__(self) -> None:
        super().__init__()
        self.text: list[str] = []
        self.images: list[dict[str, str]] = []
        self._skip = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in self.SKIP:
            self._skip += 1
        elif tag == "img":
            self.images.append({k: v or "" for k, v in attrs})

    def handle_endtag(self, tag: str) -> None:
        if tag in self.SKIP and self._skip:
            self._skip -= 1

    def handle_data(self, data: str) -> None:
        if not self._skip:
            self.text.append(data)


def _pages(html_dir: Path) -> list[Path]:
    return sorted(
        p
        for p in html_dir.rglob("*.html")
        if not set(p.relative_to(html_dir).parts[:-1]) & set(SKIPPED_DIRS)
    )


def _styled_width(image: dict[str, str]) -> float | None:
    # The width the page gives an image [px] (a width relative to the column, % or
    # vw, counts as 0: sized on purpose); None when it gives none.
    style = re.search(r"(?:^|;)\s*width\s*:\s*([\d.]+)\s*(px|%|em|rem|vw)?", image.get("style", ""))
    found = style or re.fullmatch(r"\s*([\d.]+)\s*(px|%)?\s*", image.get("width", ""))
    if found is None:
        return None
    number, unit = float(found.group(1)), found.group(2)
    if unit in ("%", "vw"):
        return 0.0
    return number * 16 if unit in ("em", "rem") else number


def check_markup(html_dir: Path) -> list[str]:
    """Problems of every page: reST roles left as text, images wider than the text column."""
    problems = []
    for page in _pages(html_dir):
        prose = _Prose()
        prose.feed(page.read_text(errors="replace"))
        name = page.relative_to(html_dir)
        text = " ".join("".join(prose.text).split())
        for match in _ROLE.finditer(text):
            context = text[max(0, match.start() - 30) : match.end() + 40]
            problems.append(f"{name}: reST role left as text: ...{context}...")
        for image in prose.images:
            src = image.get("src", "")
            if not src or src.startswith(("data:", "http:", "https:")):
                continue
            file = (page.parent / src.split("#")[0].split("?")[0]).resolve()
            size = _png_size(file) if file.is_file() else None
            if size is None or size[0] <= CONTENT_WIDTH_PX:
                continue
            styled = _styled_width(image)
            if styled is None or styled > CONTENT_WIDTH_PX:
                shown = "no width" if styled is None else f"width {styled:g} px"
                problems.append(
                    f"{name}: image {src} is {size[0]} px wide ({shown}), wider than the "
                    f"{CONTENT_WIDTH_PX} px text column: make it at most that wide"
                )
    return problems


def _png_size(path: Path) -> tuple[int, int] | None:
    data = path.read_bytes()[:24]
    if len(data) < 24 or data[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def _table(page: _Page, *columns: str) -> dict[str, list] | None:
    for table in page.tables:
        if all(c in table["header"] for c in columns):
            return table
    return None


def check_env_page(html_dir: Path, env_id: str) -> list[str]:
    """Problems of one env page (none: it is complete)."""
    path = html_dir / "environments" / f"{page_slug(env_id)}.html"
    if not path.is_file():
        return [f"{env_id}: no page {path}"]
    page = _Page()
    page.feed(path.read_text())
    problems = []
    for what, columns in (
        ("action table", ("index", "meaning", "unit", "range")),
        ("observation table", ("index", "name", "meaning", "unit", "range")),
    ):
        if _table(page, *columns) is None:
            problems.append(f"{env_id}: no {what} with columns {columns} on {path.name}")
    options = _table(page, "option", "default", "range", "meaning")
    if options is None:
        problems.append(f"{env_id}: no option table on {path.name}")
    else:
        header = options["header"]
        shown: set[str] = set()
        for row in options["rows"]:
            cells = dict(zip(header, row, strict=False))
            names = cells["option"][1]
            shown.update(names)
            for column in ("default", "range"):
                if not cells[column][0]:
                    problems.append(f"{env_id}: option {names} has no {column} on {path.name}")
        expected = expected_options(env_class(env_id))
        if missing := sorted(expected - shown):
            problems.append(f"{env_id}: options missing from {path.name}: {missing}")
        if extra := sorted(shown - expected):
            problems.append(f"{env_id}: {path.name} lists options the env refuses: {extra}")
    frames = [src for src, alt in page.images if alt.startswith("a frame of")]
    if not frames:
        problems.append(f"{env_id}: no rendered frame on {path.name}")
    for src in frames:
        image = (path.parent / src).resolve()
        size = _png_size(image) if image.is_file() else None
        if size != (640, 480):
            problems.append(f"{env_id}: frame {src} is not a 640 x 480 PNG (got {size})")
    return problems


def check_tutorials(html_dir: Path) -> list[str]:
    """Problems of the tutorial pages: each script has a page with its output."""
    problems = []
    for script in sorted((DOCS / "tutorials").glob("tutorial_*.py")):
        page = html_dir / "auto_tutorials" / f"{script.stem}.html"
        if not page.is_file():
            problems.append(f"tutorial {script.name}: no page {page}")
        elif "sphx-glr-script-out" not in page.read_text():
            problems.append(f"tutorial {script.name}: its page shows no output")
    return problems


def screenshots(html_dir: Path, out: Path, env_ids: list[str]) -> list[str]:
    """Open each env page in headless Chromium and save a screenshot (if Chromium is here)."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        print("check_html: no chromium on this machine, no screenshots")
        return []
    out.mkdir(parents=True, exist_ok=True)
    problems = []
    for env_id in env_ids:
        page = html_dir / "environments" / f"{page_slug(env_id)}.html"
        shot = out / f"{page_slug(env_id)}.png"
        result = subprocess.run(
            [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--window-size=1280,2400", f"--screenshot={shot}", page.resolve().as_uri()],
            capture_output=True, text=True, timeout=120, check=False,
        )  # fmt: skip
        if result.returncode != 0 or not shot.is_file():
            problems.append(f"{env_id}: chromium could not render {page}: {result.stderr[-300:]}")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Check the built pages; print the problems; 0 when there are none."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html_dir", type=Path, help="the built HTML (docs/_build/html)")
    parser.add_argument("--screenshots", type=Path, help="also take Chromium screenshots here")
    args = parser.parse_args(argv)

    import irs_gym

    env_ids = list(irs_gym.ENV_IDS)
    problems = [p for env_id in env_ids for p in check_env_page(args.html_dir, env_id)]
    problems += check_tutorials(args.html_dir)
    problems += check_markup(args.html_dir)
    if args.screenshots:
        problems += screenshots(args.html_dir, args.screenshots, env_ids)
    for problem in problems:
        print(f"check_html: {problem}", file=sys.stderr)
    if not problems:
        print(
            f"check_html: {len(env_ids)} env pages complete, every tutorial ran, no raw "
            "markup, every image within the text column"
        )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
