"""irs-eval on damaged run folders: one line naming the file and what is wrong, status 2.

SB3's own files are read only for a folder without ``policy.json`` (written
by an older irs-gym): those damages remove it first, and then the one-line
warning that the folder must be trusted comes before the error.
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import pytest

from tests.train.training.test_loading import garbage_policy
from train.commands.evaluate import main


def truncate(path: Path, size: int) -> None:
    path.write_bytes(path.read_bytes()[:size])


def misspell_an_option(path: Path) -> None:
    """Misspell ``history`` in the run's env_kwargs (the top-level entry)."""
    path.write_text(path.read_text().replace("\n  history: 8", "\n  histroy: 8", 1))


DAMAGES = {
    "truncated model.zip": ("model.zip", lambda p: truncate(p, p.stat().st_size // 3),
                            "is not a loadable PPO model"),
    "garbage policy.pth": ("model.zip", garbage_policy, "is not a loadable PPO model"),
    "truncated vecnormalize.pkl": ("vecnormalize.pkl", lambda p: truncate(p, 200),
                                   "holds no readable VecNormalize statistics"),
    "vecnormalize.pkl of another object": (
        "vecnormalize.pkl", lambda p: p.write_bytes(pickle.dumps({"a": 1})), "holds a dict"),
    "malformed config.yaml": ("config.yaml", lambda p: p.write_text("irs_train: {algo: [ppo\n"),
                              "is not valid YAML"),
    "config.yaml with a bad env option": (
        "config.yaml", misspell_an_option, "is not a valid irs-train config"),
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_run_file_is_one_line_naming_it(
    damage: str, tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name, spoil, needle = DAMAGES[damage]
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    legacy = name in ("model.zip", "vecnormalize.pkl")
    if legacy:
        (run / "policy.json").unlink()
    spoil(run / name)
    argv = ["--policies", str(run), "--speeds", "3", "--maneuvers", "sine", "--seeds", "1",
            "--no-frequency", "--no-progress", "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    if legacy:
        warning, err = err.split("\n", 1)
        assert "load only run folders you trust" in warning
    assert err.count("\n") == 1, err
    assert err.startswith("irs-eval: error: ")
    assert f"'{run / name}'" in err
    assert needle in err
    assert "Traceback" not in err


def test_a_device_torch_cannot_use_is_named_not_blamed_on_the_weights(capsys) -> None:
    import torch

    argv = ["--policies", "pretrained:ppo_s0", "--speeds", "3.0", "--maneuvers", "sine",
            "--conditions", "nominal", "--no-frequency", "--no-progress"]  # fmt: skip
    assert main([*argv, "--device", "foo"]) == 2
    assert "'foo' is not a torch device" in capsys.readouterr().err
    if not torch.cuda.is_available():
        assert main([*argv, "--device", "cuda"]) == 2
        err = capsys.readouterr().err
        assert "'cuda': this machine has no CUDA device" in err
        assert "weights" not in err
