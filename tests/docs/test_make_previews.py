"""The env previews: one small GIF per env id, from the env's frames, in simulated real time."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from PIL import Image

import irs_gym

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "docs"))

import make_previews  # noqa: E402


def _gif(path: Path) -> tuple[int, list[int], tuple[int, int]]:
    with Image.open(path) as im:
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        return im.n_frames, durations, im.size


def test_make_previews_writes_gifs_that_play_in_simulated_real_time(tmp_path, monkeypatch):
    monkeypatch.setattr(make_previews, "OUT", tmp_path)
    monkeypatch.setattr(make_previews, "WARM_UP", 0.1)
    monkeypatch.setattr(make_previews, "SECONDS", 0.4)
    make_previews.main()
    for env_id in irs_gym.ENV_IDS:
        n, durations, size = _gif(tmp_path / make_previews.file_name(env_id))
        assert n == 10  # 0.4 s at one frame per 4 x 10 ms
        assert sum(durations) / 1000 == pytest.approx(0.4)
        assert size == (480, 360)


def test_make_previews_is_reproducible(tmp_path, monkeypatch):
    monkeypatch.setattr(make_previews, "WARM_UP", 0.1)
    monkeypatch.setattr(make_previews, "SECONDS", 0.2)
    written = []
    for run in ("a", "b"):
        monkeypatch.setattr(make_previews, "OUT", tmp_path / run)
        make_previews.main()
        written.append((tmp_path / run / "Treadmill.gif").read_bytes())
    assert written[0] == written[1]


@pytest.mark.parametrize("env_id", irs_gym.ENV_IDS)
def test_committed_preview_is_small_and_shown(env_id):
    path = make_previews.OUT / make_previews.file_name(env_id)
    assert path.stat().st_size < 1_000_000
    _, durations, _ = _gif(path)
    assert sum(durations) / 1000 == pytest.approx(make_previews.SECONDS, rel=0.05)
    link = f"_static/previews/{path.name}"
    assert link in (ROOT / "README.md").read_text()
    assert link in (ROOT / "docs" / "environments" / "index.md").read_text()
    assert re.search(rf"`{re.escape(env_id)}`", (ROOT / "README.md").read_text())
