"""The git commit a result records: this checkout's, never another repository's."""

from __future__ import annotations

import subprocess
from pathlib import Path

from train.common.versions import PROJECT_ROOT, git_commit


def _repo_with_a_commit(folder: Path) -> str:
    subprocess.run(["git", "init", "-q", str(folder)], check=True)
    (folder / "README").write_text("someone else's project\n")
    git = ["git", "-C", str(folder), "-c", "user.name=u", "-c", "user.email=u@example.com"]
    subprocess.run([*git, "add", "README"], check=True)
    subprocess.run([*git, "commit", "-qm", "theirs"], check=True)
    return subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()  # fmt: skip


def test_an_installed_copy_inside_another_repository_records_no_commit(tmp_path: Path) -> None:
    # A venv inside the user's own repository: site-packages is under a git
    # checkout, but not of irs-gym.
    _repo_with_a_commit(tmp_path)
    site = tmp_path / ".venv" / "lib" / "site-packages"
    site.mkdir(parents=True)
    assert git_commit(site) is None
    assert git_commit(tmp_path) is None  # a repository without irs-gym's pyproject.toml


def test_a_copy_of_irs_gym_inside_another_repository_records_no_commit(tmp_path: Path) -> None:
    # A vendored copy: irs-gym's pyproject.toml, but the git top level is the outer repo.
    _repo_with_a_commit(tmp_path)
    vendored = tmp_path / "third_party" / "irs-gym"
    vendored.mkdir(parents=True)
    (vendored / "pyproject.toml").write_text('[project]\nname = "irs-gym"\n')
    assert git_commit(vendored) is None


def test_this_checkout_records_its_commit() -> None:
    if not (PROJECT_ROOT / ".git").exists():  # an installed copy: nothing to record
        assert git_commit() is None
        return
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()  # fmt: skip
    assert git_commit().split("+")[0] == head
