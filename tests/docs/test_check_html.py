"""``docs/check_html.py`` finds what a built env page lacks: an option, a table, the frame."""

from __future__ import annotations

import struct
import sys
import zlib
from pathlib import Path

import pytest

import irs_gym

DOCS = Path(__file__).resolve().parents[2] / "docs"
sys.path.insert(0, str(DOCS))
sys.path.insert(0, str(DOCS / "_ext"))

import check_html  # noqa: E402
from irs_docs.envpages import env_class, expected_options, page_slug  # noqa: E402


def _png(path: Path, width: int, height: int) -> None:
    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    pixels = zlib.compress(b"".join(b"\0" + b"\0" * 3 * width for _ in range(height)))
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", pixels) + chunk(b"IEND", b"")
    )


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{h}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _page(html_dir: Path, env_id: str, options: set[str], frame: tuple[int, int]) -> None:
    images = html_dir / "_images"
    images.mkdir(parents=True, exist_ok=True)
    _png(images / "frame.png", *frame)
    rows = [[f"<code>{name}</code>", "1", "&gt;= 0", "what it does"] for name in sorted(options)]
    html = "".join(
        [
            '<img alt="a frame of the env" src="../_images/frame.png">',
            _table(["index", "meaning", "unit", "range"], [["0", "rear", "-", "[-1, 1]"]]),
            _table(["index", "name", "meaning", "unit", "range"], [["0", "r", "r", "rad/s", "x"]]),
            _table(["option", "default", "range", "meaning"], rows),
        ]
    )
    (html_dir / "environments").mkdir(parents=True, exist_ok=True)
    (html_dir / "environments" / f"{page_slug(env_id)}.html").write_text(html)


def test_a_complete_page_passes(tmp_path):
    env_id = irs_gym.ENV_IDS[0]
    _page(tmp_path, env_id, expected_options(env_class(env_id)), (640, 480))
    assert check_html.check_env_page(tmp_path, env_id) == []


def test_a_missing_option_a_wrong_frame_and_a_missing_page_are_reported(tmp_path):
    env_id = irs_gym.ENV_IDS[0]
    options = expected_options(env_class(env_id)) - {"history"}
    _page(tmp_path, env_id, options | {"no_such_option"}, (320, 240))
    problems = " ".join(check_html.check_env_page(tmp_path, env_id))
    assert "options missing" in problems
    assert "'history'" in problems
    assert "refuses: ['no_such_option']" in problems
    assert "not a 640 x 480 PNG" in problems
    assert check_html.check_env_page(tmp_path, irs_gym.ENV_IDS[1])[0].startswith(
        f"{irs_gym.ENV_IDS[1]}: no page"
    )


@pytest.mark.parametrize("column", ["default", "range"])
def test_an_option_without_a_default_or_range_is_reported(tmp_path, column):
    env_id = irs_gym.ENV_IDS[0]
    _page(tmp_path, env_id, expected_options(env_class(env_id)), (640, 480))
    page = tmp_path / "environments" / f"{page_slug(env_id)}.html"
    cell = "<td>1</td>" if column == "default" else "<td>&gt;= 0</td>"
    page.write_text(page.read_text().replace(cell, "<td></td>", 1))
    assert any(f"no {column}" in p for p in check_html.check_env_page(tmp_path, env_id))


def _prose_page(html_dir: Path, body: str, name: str = "page.html") -> None:
    (html_dir / name).write_text(f"<html><body>{body}</body></html>")


@pytest.mark.parametrize(
    "text",
    [
        "(:mod:<code>train.training.config</code>)",
        "see :func:`make_policy`",
        "a :class:Vehicle here",
        "the :py:meth:`~irs_gym.envs.YawTrackingEnv.step`",
    ],
)
def test_a_role_left_as_text_is_reported(tmp_path, text):
    _prose_page(tmp_path, f"<p>The constant {text} is documented.</p>")
    problems = check_html.check_markup(tmp_path)
    assert len(problems) == 1
    assert problems[0].startswith("page.html: reST role left as text")


def test_roles_in_code_listings_and_plain_colons_are_not_reported(tmp_path):
    _prose_page(
        tmp_path,
        "<p>ratio 3:1, time 10:30, a dict {'a': 1}, the module's classes: two.</p>"
        "<pre>Reads :mod:`train.training.config` (a docstring shown as source)</pre>",
    )
    # Highlighted sources (viewcode) hold docstrings verbatim: not prose.
    (tmp_path / "_modules").mkdir()
    _prose_page(tmp_path / "_modules", "<p>see :mod:`x`</p>", "source.html")
    assert check_html.check_markup(tmp_path) == []


@pytest.mark.parametrize(
    ("width", "attrs", "reported"),
    [
        (720, "", False),  # fits the column at its own size
        (736, "", False),
        (1278, "", True),  # shrunk into the column: its legend unreadable
        (1485, 'style="width: 1485px"', True),
        (1440, 'style="width: 720px"', False),  # a 2x image shown at the column's width
        (1440, 'width="700"', False),
        (1440, 'style="width: 100%"', False),
        (1440, 'style="max-width: 100%"', True),  # max-width shrinks, it does not size
    ],
)
def test_an_image_wider_than_the_text_column_is_reported(tmp_path, width, attrs, reported):
    images = tmp_path / "_images"
    images.mkdir()
    _png(images / "figure.png", width, 10)
    _prose_page(tmp_path, f'<p><img alt="a figure" src="_images/figure.png" {attrs}></p>')
    problems = check_html.check_markup(tmp_path)
    assert bool(problems) is reported, problems
    if reported:
        assert f"is {width} px wide" in problems[0]
        assert f"{check_html.CONTENT_WIDTH_PX} px text column" in problems[0]
