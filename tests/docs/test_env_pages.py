"""The env pages of the docs say what the code does: every option, its default and range.

The pages are written from the env classes' docstrings when the docs build
(``docs/_ext/irs_docs/envpages.py``); these tests compare what a page's option
table lists with the options the code accepts (``irs_gym.envs.options.OPTIONS``,
``irs_gym.envs.treadmill.config.TREADMILL_OPTIONS``, ``render_mode``,
``config``), and check the table parser on the docstrings' conventions. They
need neither Sphinx nor a docs build; ``docs/check_html.py`` checks the built
HTML the same way.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import pytest

import irs_gym
from irs_gym.envs.options import OPTIONS
from irs_gym.envs.treadmill.config import TREADMILL_OPTIONS

DOCS = Path(__file__).resolve().parents[2] / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

from irs_docs.envpages import (  # noqa: E402
    env_class,
    env_facts,
    env_page,
    expected_options,
    option_table,
    page_slug,
)
from irs_docs.markdown import code_names, parse_docstring, parse_table, split_row  # noqa: E402

CODE_OPTIONS = {
    "IRS/YawTracking-v1": {*OPTIONS, "render_mode", "config"},
    "IRS/BicycleYaw-v1": {*OPTIONS, "render_mode", "config"},
    "IRS/Treadmill-v1": {
        *OPTIONS,
        *TREADMILL_OPTIONS,
        "driver",
        "driver_options",
        "render_mode",
        "config",
    },
}


def _documented(env_id: str) -> set[str]:
    table = option_table(env_class(env_id))
    return {name for cell in table.column("option") for name in code_names(cell)}


def test_every_env_id_has_its_expected_option_list():
    assert set(CODE_OPTIONS) == set(irs_gym.ENV_IDS)
    for env_id, names in CODE_OPTIONS.items():
        assert expected_options(env_class(env_id)) == names


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_every_option_of_the_code_is_in_the_page_table_and_no_other(env_id):
    documented = _documented(env_id)
    assert CODE_OPTIONS[env_id] - documented == set(), "options missing from the page"
    assert documented - CODE_OPTIONS[env_id] == set(), "the page lists options the env refuses"


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_every_option_row_has_a_default_and_a_range(env_id):
    table = option_table(env_class(env_id))
    assert table.header == ["option", "default", "range", "meaning"]
    for row in table.rows:
        _, default, value_range, meaning = row
        assert default, row
        assert value_range, row
        assert meaning, row


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_every_documented_option_is_accepted_by_the_env(env_id):
    # The page's names are real options: a bad value is refused as a bad value of that
    # option, not as an unknown option (which the env refuses too, naming the known ones).
    with pytest.raises(ValueError, match="unknown"):
        env_class(env_id)(not_an_option=1)
    for name in _documented(env_id):
        with pytest.raises(ValueError) as refused:
            env_class(env_id)(**{name: object()})
        assert "unknown" not in str(refused.value), name


def test_the_bicycle_page_shows_its_own_chain_default():
    cls = env_class("IRS/BicycleYaw-v1")
    assert cls.DEFAULTS == {"chain": "ideal"}
    table = option_table(cls)
    row = next(r for r in table.rows if code_names(r[0]) == ["chain"])
    assert row[1].startswith('``"ideal"``')


def test_a_page_holds_its_tables_its_frame_and_its_version_history():
    facts = env_facts("IRS/Treadmill-v1")
    page = env_page("IRS/Treadmill-v1", facts, "_frames/treadmill.png", "a caption")
    assert page.startswith("(treadmill)=\n\n# IRS/Treadmill-v1")
    assert "```{figure} _frames/treadmill.png" in page
    for title in ("Action space", "Observation space", "Reward", "Info", "Options"):
        assert f"## {title}" in page
    assert page.rstrip().endswith("* v0: initial release.")
    for name in CODE_OPTIONS["IRS/Treadmill-v1"]:
        assert f"``{name}``" in page
    # the treadmill's own entries and those of IRS/YawTracking-v1
    assert "``belt_pose``" in page
    assert "``rear_cmd_history``" in page
    assert facts.observation_shape == (gym.make("IRS/Treadmill-v1").observation_space.shape)


def test_page_slugs_are_the_env_names_in_snake_case():
    assert [page_slug(i) for i in irs_gym.ENV_IDS] == ["yaw_tracking", "bicycle_yaw", "treadmill"]


def test_a_pipe_inside_code_does_not_split_a_cell():
    assert split_row("| ``a`` | ``|atan2(v, U)|`` exceeds |") == [
        "``a``",
        "``|atan2(v, U)|`` exceeds",
    ]
    assert split_row(r"| a \| b | c |") == ["a | b", "c"]


def test_a_row_with_an_empty_first_cell_continues_the_row_above():
    table = parse_table(
        "| option | default | meaning |\n|---|---|---|\n"
        "| ``x`` | 1 | first half |\n| | | second half |"
    )
    assert table.rows == [["``x``", "1", "first half second half"]]
    with pytest.raises(ValueError, match="continues nothing"):
        parse_table("| a | b |\n|---|---|\n| | x |")


def test_a_docstring_splits_into_sections_and_drops_numpydoc_sections():
    doc = parse_docstring(
        "Summary.\n\nIntro.\n\n## Options (``make``)\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        "Parameters\n----------\nx : int\n    X."
    )
    assert doc.summary == "Summary."
    assert doc.intro == "Intro."
    assert list(doc.sections) == ["Options"]
    assert doc.titles["Options"] == "Options (``make``)"
    assert doc.tables("Options")[0].rows == [["1", "2"]]
    assert "Parameters" not in doc.sections["Options"]
