"""The benchmark fields the oracle bound ``dac_oracle`` (kind ``oracle``)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from train.bench.config import full_config, quick_config
from train.bench.run import run_bench
from train.evaluation.policies import resolve_policies
from train.evaluation.scale_transfer import ScaleTransferSettings, evaluate_scale_transfer


def test_both_presets_evaluate_the_oracle():
    assert "dac_oracle" in quick_config().baselines
    assert "dac_oracle" in full_config().baselines
    sources = {s.label: s for s in resolve_policies(list(quick_config().baselines))}
    assert sources["dac_oracle"].kind == "oracle"
    assert sources["dac_oracle"].env_kwargs == {"privileged": True}
    assert {s.kind for name, s in sources.items() if name != "dac_oracle"} == {"baseline"}


def test_scale_transfer_skips_the_oracle_and_says_so():
    settings = ScaleTransferSettings(episode_length=1.0, study_duration=1.0)
    result = evaluate_scale_transfer(resolve_policies(["p", "dac_oracle"]), settings)
    assert {r["policy"] for r in result.rows} == {"p"}
    assert any(s.startswith("dac_oracle: scale transfer") for s in result.skipped)


def test_tiny_bench_reports_the_oracle_as_a_bound(tmp_path: Path) -> None:
    config = quick_config(
        out=str(tmp_path / "bench"),
        jobs=(),
        baselines=("dac", "robust_dac", "dac_oracle"),
        speeds=(3.0,),
        maneuvers=("sine",),
        seeds=2,
        frequency_speeds=(3.0,),
        adaptation=False,
        scale_transfer=None,
        workers=1,
        progress=False,
    )
    report = run_bench(config)
    md = report.read_text()
    assert re.search(r"\| `dac_oracle` \| oracle \|", md)
    assert "the oracle bound `dac_oracle`" in md
    assert "best classical controller `dac_oracle`" not in md
    assert (tmp_path / "bench" / "bench.json").is_file()
    json.loads((tmp_path / "bench" / "bench.json").read_text())
