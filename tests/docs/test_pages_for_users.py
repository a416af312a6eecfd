"""Generated pages a wheel user can read: no repository paths, no raw roles, narrow tables."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

import irs_gym
from tests.train.report.test_layout import COLUMN_PX, markdown_tables, min_width_px

DOCS = Path(__file__).resolve().parents[2] / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

from irs_docs import tables  # noqa: E402
from irs_docs.envpages import env_facts, env_page, page_slug  # noqa: E402

REPOSITORY_PATH = re.compile(r"(?<![\w/.])(tests|benchmarks|docs|\.ci)/\w")


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_env_pages_cite_no_repository_path(env_id):
    # A wheel holds irs_gym, baselines and train only: no tests/, benchmarks/, docs/.
    page = env_page(env_id, env_facts(env_id), f"_frames/{page_slug(env_id)}.png", "a caption")
    assert not REPOSITORY_PATH.search(page), REPOSITORY_PATH.search(page)


@pytest.mark.parametrize("module", ["train.evaluation.protocol", "train.bench.config"])
def test_protocol_constants_have_converted_roles_and_narrow_tables(module):
    text = tables.module_constants(module)
    assert not re.search(r"(?<![{\w]):(mod|func|class|data|meth|attr):`", text), text
    for header, rows in markdown_tables(text):
        assert min_width_px(header, rows) <= COLUMN_PX, header


def test_the_conditions_table_is_name_description_settings():
    text = tables.module_constants("train.evaluation.protocol")
    assert "{py:mod}`train.training.config`" in text
    assert "| name | description | settings |" in text
    row = next(line for line in text.splitlines() if line.startswith("| `as_built_ood` |"))
    assert "randomize `as_built_ood`" in row
    assert "in_distribution `False`" in row
