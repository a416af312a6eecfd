"""Scale transfer: the twins, every policy on them, what carries over, the files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import irs_gym
from irs_gym.analysis.similitude import friction_group, pi_groups
from train.evaluation.policies import resolve_policies
from train.evaluation.scale_transfer import (
    ScaleTransferSettings,
    evaluate_scale_transfer,
    twin_vehicles,
    write_scale_transfer,
)

IRS2 = irs_gym.get_vehicle("irs2")
BMW = irs_gym.get_vehicle("commonroad_bmw_320i")
TINY = {"episode_length": 1.0, "seeds": 1, "amplitudes": (0.1, 1.0), "study_duration": 5.0}


@pytest.fixture(scope="module")
def twins():
    return twin_vehicles(IRS2, 3.0, BMW)


# ------------------------------------------------------------------ twins


def test_twins_match_the_pi_groups_and_only_one_matches_the_friction_group(twins):
    g_s = pi_groups(IRS2, 3.0)
    for twin in twins.values():
        g_f = pi_groups(twin, twin.design_speed)
        assert g_f == pytest.approx(g_s, rel=1e-12)
        assert twin.chassis.mass == BMW.chassis.mass
        assert twin.chassis.wheelbase == pytest.approx(BMW.chassis.wheelbase)
    assert twins["pi_twin"].design_speed == BMW.design_speed == 25.0
    assert friction_group(twins["friction_twin"], twins["friction_twin"].design_speed) == (
        pytest.approx(friction_group(IRS2, 3.0), rel=1e-12)
    )
    # At highway speed the full-size car's tire limit is far lower in normalized units.
    assert friction_group(twins["pi_twin"], 25.0) < 0.2 * friction_group(IRS2, 3.0)


# ------------------------------------------------------------- evaluation
def test_linear_tires_carry_every_policy_over_to_both_twins():
    settings = ScaleTransferSettings(tire_model="linear", **TINY)
    result = evaluate_scale_transfer(resolve_policies(["open_loop", "p", "dac"]), settings)
    assert len(result.rows) == 3 * 3
    assert {r["car"] for r in result.rows} == {"irs", "pi_twin", "friction_twin"}
    for row in result.summary:
        assert row["nrmse_irs"] > 0
        assert row["carried_pi_twin"] == pytest.approx(1.0, abs=1e-3)
        assert row["carried_friction_twin"] == pytest.approx(1.0, abs=1e-3)
    # The study of each twin, with linear tires: the same normalized response.
    assert [s["car"] for s in result.studies] == ["pi_twin", "friction_twin"]
    for study in result.studies:
        assert max(r["difference"] for r in study["rows"]) < 1e-9


def test_brush_tires_friction_twin_reproduces_the_irs_score():
    settings = ScaleTransferSettings(tire_model="brush", **TINY)
    result = evaluate_scale_transfer(resolve_policies(["open_loop", "dac"]), settings)
    for row in result.summary:
        assert row["carried_friction_twin"] == pytest.approx(1.0, abs=1e-3)
    friction = next(s for s in result.studies if s["car"] == "friction_twin")
    assert max(r["difference"] for r in friction["rows"]) < 1e-9


def test_brush_tires_pi_only_twin_loses_tracking_on_a_large_maneuver():
    settings = ScaleTransferSettings(tire_model="brush", maneuvers=("sine_large",), **TINY)
    result = evaluate_scale_transfer(resolve_policies(["dac"]), settings)
    (row,) = result.summary
    assert row["carried_friction_twin"] == pytest.approx(1.0, abs=1e-3)
    assert row["carried_pi_twin"] < 0.5
    assert row["nrmse_pi_twin"] > 2 * row["nrmse_irs"]


def test_a_learned_run_transfers_with_its_observation_mapped(tiny_run: Path):
    settings = ScaleTransferSettings(tire_model="linear", **TINY)
    result = evaluate_scale_transfer(resolve_policies([f"ppo={tiny_run}", "p"]), settings)
    (ppo,) = [r for r in result.summary if r["policy"] == "ppo"]
    assert ppo["kind"] == "learned"
    assert ppo["carried_pi_twin"] == pytest.approx(1.0, abs=1e-3)
    assert ppo["carried_friction_twin"] == pytest.approx(1.0, abs=1e-3)


def test_settings_reject_the_treadmill_and_unknown_names():
    with pytest.raises(ValueError, match="treadmill"):
        ScaleTransferSettings(maneuvers=("lane_change",))
    with pytest.raises(ValueError, match="tire_model"):
        ScaleTransferSettings(tire_model="fiala")
    with pytest.raises(ValueError, match="maneuver"):
        ScaleTransferSettings(maneuvers=("slalom",))
    with pytest.raises(ValueError):
        ScaleTransferSettings(target="no_such_car")


def test_files_hold_every_number(tmp_path: Path):
    settings = ScaleTransferSettings(tire_model="linear", **TINY)
    result = evaluate_scale_transfer(resolve_policies(["open_loop"]), settings)
    path = write_scale_transfer(result, tmp_path)
    data = json.loads(path.read_text())
    assert data["summary"][0]["nrmse_irs"] == pytest.approx(result.summary[0]["nrmse_irs"])
    assert data["settings"]["tire_model"] == "linear"
    lines = (tmp_path / "scale_transfer.csv").read_text().splitlines()
    assert len(lines) == 1 + 3
