"""Sweep specs: the shipped paper spec, quick edits, fingerprints, bad specs rejected up front."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import baselines
from train.evaluation.grid import EvalSettings
from train.evaluation.protocol import CONDITIONS, DEFAULT_SPEEDS, MANEUVERS, TRAINING_SEED_LIMIT
from train.sweep.cells import expand_cells
from train.sweep.load import load_spec
from train.sweep.spec import PAPER_SPEC, parse_spec
from train.training.algos import ALGOS

BASELINES = baselines.list_policies()  # the paper sweep evaluates every scripted controller


def small_spec(**changes: object) -> dict:
    spec = {
        "name": "small",
        "seeds": [0, 1],
        "timesteps": 1000,
        "algorithms": {"ppo": {"algo": "ppo"}, "a2c": {}},
        "training_conditions": {"fixed": {"speed": 3.0}},
        "baselines": ["dac"],
        "evaluation": {"speeds": [3.0], "maneuvers": ["step"], "conditions": ["nominal"]},
    }
    spec.update(changes)
    return spec


def test_paper_spec_expands_to_algorithms_x_conditions_x_seeds() -> None:
    spec = load_spec(PAPER_SPEC)
    algos = ["ppo", "sac", "td3", "a2c", "recurrentppo", "ppo_residual"]
    if "recurrentppo" not in ALGOS:  # the optional entry is dropped without sb3-contrib
        algos.remove("recurrentppo")
        assert any("recurrentppo" in note for note in spec.notes)
    assert [a.name for a in spec.algorithms] == algos
    assert spec.seeds == (0, 1, 2)
    conditions = spec.training_conditions
    assert conditions["fixed_speed"] == {"speed": 3.0}
    assert conditions["speed_randomization"] == {"speed": (2.0, 4.5)}
    # Parameter randomization is the evaluation protocol's as-built car, drawn per episode.
    assert conditions["parameter_randomization"] == {
        "speed": (2.0, 4.5),
        **CONDITIONS["as_built"].env_kwargs(),
    }
    assert sorted(spec.baselines) == sorted(BASELINES)
    assert spec.evaluation.speeds == DEFAULT_SPEEDS
    assert spec.evaluation.maneuvers == tuple(MANEUVERS)
    assert spec.evaluation.conditions == ("nominal", "as_built", "as_built_ood")
    assert spec.evaluation.seed >= TRAINING_SEED_LIMIT > max(spec.seeds)
    cells = expand_cells(spec)
    n_runs = len(algos) * 3 * 3
    assert sum(c.kind == "train" for c in cells) == n_runs
    assert sum(c.kind == "eval" for c in cells) == n_runs + len(BASELINES)
    ids = {c.id for c in cells}
    assert len(ids) == len(cells)
    for cell in cells:
        assert set(cell.depends) <= ids
        if cell.kind == "eval" and cell.run is not None:
            assert cell.depends == (f"train-{cell.run}",)
    residual = next(c for c in cells if c.id == "train-ppo_residual-fixed_speed-s2")
    assert residual.payload["residual"] == "dac"
    assert residual.payload["seed"] == 2
    assert residual.label == "ppo_residual/fixed_speed/s2"
    assert residual.group == "ppo_residual/fixed_speed"


def test_quick_edits_replace_algorithms_seeds_budget_and_speeds() -> None:
    spec = load_spec(
        PAPER_SPEC,
        algos=["ppo", "a2c"],
        seeds=[4, 5],
        timesteps=1234,
        conditions=["fixed_speed"],
        speeds=[3.0, 3.5],
        eval_seeds=2,
        baselines=["dac"],
    )
    cells = expand_cells(spec)
    train = [c for c in cells if c.kind == "train"]
    assert [c.id for c in train] == [
        "train-ppo-fixed_speed-s4", "train-ppo-fixed_speed-s5",
        "train-a2c-fixed_speed-s4", "train-a2c-fixed_speed-s5",
    ]  # fmt: skip
    assert {c.payload["timesteps"] for c in train} == {1234}
    assert spec.evaluation.speeds == (3.0, 3.5)
    assert spec.evaluation.trace_speeds == (3.0, 3.5)
    assert spec.evaluation.seeds == 2
    assert len(cells) == 4 + 4 + 1


def test_algos_flag_adds_a_plain_entry_for_an_algorithm_the_spec_lacks() -> None:
    spec = load_spec(small_spec(), algos=["td3"])
    assert [(a.name, a.algo) for a in spec.algorithms] == [("td3", "td3")]


def test_entry_without_algo_uses_its_name_and_spec_round_trips() -> None:
    spec = load_spec(small_spec())
    assert [a.algo for a in spec.algorithms] == ["ppo", "a2c"]
    again = load_spec(parse_spec(spec.to_dict()))
    assert dataclasses.replace(again, source=None) == dataclasses.replace(spec, source=None)


def test_fingerprints_change_only_for_the_cells_a_change_affects() -> None:
    base = {c.id: c.fingerprint for c in expand_cells(load_spec(small_spec()))}
    assert base == {c.id: c.fingerprint for c in expand_cells(load_spec(small_spec()))}
    grid = small_spec(evaluation={"speeds": [3.5], "maneuvers": ["step"]})
    changed = {c.id: c.fingerprint for c in expand_cells(load_spec(grid))}
    assert all((changed[c] == base[c]) == c.startswith("train-") for c in base)
    budget = {c.id: c.fingerprint for c in expand_cells(load_spec(small_spec(timesteps=999)))}
    assert all((budget[c] == base[c]) == (c == "eval-baseline-dac") for c in base)
    more = {c.id: c.fingerprint for c in expand_cells(load_spec(small_spec(seeds=[0, 1, 2])))}
    assert all(more[c] == base[c] for c in base)  # a new seed adds cells, keeps the rest


def test_eval_settings_of_the_spec_are_eval_settings() -> None:
    spec = load_spec(small_spec())
    assert spec.evaluation == EvalSettings(
        speeds=(3.0,), maneuvers=("step",), conditions=("nominal",)
    )


def test_a_hyperparams_file_by_name_is_the_shipped_one_when_not_next_to_the_spec(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from train.training.hyperparams import HYPERPARAMS_DIR, load_hyperparams

    monkeypatch.chdir(tmp_path)
    data = small_spec(algorithms={"ppo": {"algo": "ppo", "hyperparams_file": "ppo_teacher.yml"}})
    (entry,) = parse_spec(data, source=tmp_path / "spec.yml").algorithms
    shipped = load_hyperparams("ppo", "IRS/YawTracking-v1", HYPERPARAMS_DIR / "ppo_teacher.yml")
    assert load_hyperparams("ppo", "IRS/YawTracking-v1", entry.hyperparams_file) == shipped
    (tmp_path / "ppo_teacher.yml").write_text("IRS/YawTracking-v1:\n  n_envs: 3\n")
    (local,) = parse_spec(data, source=tmp_path / "spec.yml").algorithms
    assert local.hyperparams_file == str((tmp_path / "ppo_teacher.yml").resolve())
