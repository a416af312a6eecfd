"""Scale transfer: IRS policies on the Pi-matched full-size twins, in normalized time."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.pi_twin import ScaleMap
from irs_gym.analysis.similitude import friction_group, pi_groups
from irs_gym.dynamics.actuator import delay_steps
from irs_gym.envs.drivers import RandomDriver, SineDriver, StepDriver
from irs_gym.observation import ObservationLayout
from train.envs import make_native_vector_env
from train.evaluate import resolve_policies
from train.rollout import rollout
from train.scale_transfer import (
    ScaledObservationPolicy,
    ScaleTransferSettings,
    TimeScaledDriver,
    evaluate_scale_transfer,
    main,
    similitude_tables,
    summary_table,
    twin_env_config,
    twin_table,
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


# ------------------------------------------------------------------ driver
@pytest.mark.parametrize(
    "driver",
    [StepDriver(amplitude=0.3, start=0.5), SineDriver(amplitude=0.3, frequency=0.5)],
)
def test_time_scaled_driver_gives_step_k_the_scale_cars_command_of_step_k(driver):
    lam, period = 1.1463, 0.01
    scaled = TimeScaledDriver(driver, lam, period)
    k = np.arange(0, 200)
    full_period = lam * period
    np.testing.assert_array_equal(scaled.command(k * full_period), driver.command(k * period))


def test_time_scaled_random_driver_draws_what_the_wrapped_driver_draws():
    scaled = TimeScaledDriver(RandomDriver(), 3.0, 0.01)
    episode = scaled.episode(np.random.default_rng(5))
    direct = RandomDriver().episode(np.random.default_rng(5))
    t = np.arange(300) * 0.01
    np.testing.assert_array_equal(episode.command(t * 3.0), direct.command(t))
    with pytest.raises(ValueError, match="episode"):
        scaled.command(t)


def test_time_scaled_driver_rejects_the_lateral_driver():
    from irs_gym.envs.drivers import LateralPositionDriver

    with pytest.raises(ValueError, match="lateral"):
        TimeScaledDriver(LateralPositionDriver(), 2.0, 0.01)


# -------------------------------------------------------------- twin env
def test_twin_env_keeps_every_count_of_steps_and_scales_every_time(twins):
    config = gym.make(
        "IRS/YawTracking-v0", yaw_rate_noise=0.02, sensor_arm=True, yaw_rate_filter=0.02
    ).unwrapped.config
    twin = twins["friction_twin"]
    twin_config, smap = twin_env_config(config, twin)
    lam = smap.time_ratio
    assert lam == pytest.approx((2.5789128 / twin.design_speed) / (0.27 / 3.0))
    assert twin_config.substeps == config.substeps == 10
    assert twin_config.max_episode_steps == config.max_episode_steps
    assert twin_config.control_period == pytest.approx(lam * 0.01)
    assert delay_steps(twin.delay, twin_config.chain.plant_step) == 15
    assert twin_config.sensor.yaw_rate_noise == pytest.approx(0.02 / lam)
    assert twin_config.sensor.yaw_rate_filter == pytest.approx(0.02 * lam)
    assert twin_config.speed == twin.design_speed
    assert twin_config.chain.tire_model == config.chain.tire_model


def test_twin_env_config_rejects_what_has_no_twin(twins):
    twin = twins["pi_twin"]
    for options, match in (
        ({"speed": (2.0, 3.0)}, "one speed"),
        ({"plant_vehicle": "irs3"}, "plant_vehicle"),
    ):
        config = gym.make("IRS/YawTracking-v0", **options).unwrapped.config
        with pytest.raises(ValueError, match=match):
            twin_env_config(config, twin)
    treadmill = gym.make("IRS/Treadmill-v0").unwrapped.config
    with pytest.raises(ValueError, match="treadmill"):
        twin_env_config(treadmill, twin)


def test_observation_map_scales_yaw_rates_and_speed_only():
    layout = ObservationLayout(delay_history=2, history=3)
    smap = ScaleMap(scale_time=0.09, full_time=0.27, length_ratio=9.0, speed_ratio=3.0)
    seen = []

    class Probe:
        def predict(self, obs, state, start, deterministic):
            seen.append(obs)
            return np.zeros((obs.shape[0], 1), np.float32), None

    obs = np.arange(1, 2 * layout.size + 1, dtype=np.float32).reshape(2, layout.size)
    ScaledObservationPolicy(Probe(), layout, smap).predict(obs)
    mapped = seen[0]
    assert mapped.dtype == np.float32
    for name in layout.names:
        sl = layout.slices[name]
        factor = {"yaw_rate": 3.0, "yaw_rate_ref": 3.0, "yaw_rate_history": 3.0, "speed": 1 / 3}
        np.testing.assert_allclose(mapped[:, sl], obs[:, sl] * factor.get(name, 1.0), rtol=1e-7)
    with pytest.raises(ValueError, match="treadmill"):
        ScaledObservationPolicy(Probe(), ObservationLayout(2, treadmill=True), smap)


@pytest.mark.parametrize("twin_name", ["pi_twin", "friction_twin"])
def test_with_linear_tires_the_twin_is_the_irs_car_in_normalized_variables(twins, twin_name):
    # The whole closed loop, DAC, rate limit and saturation included, is the
    # same in normalized time (a full front step: the front servo rate-limits).
    kwargs = {"driver": "step", "driver_options": {"amplitude": 1.0, "start": 0.2},
              "episode_length": 1.0}  # fmt: skip
    irs_env = make_native_vector_env("IRS/YawTracking-v0", 2, kwargs)
    config = irs_env.unwrapped.config
    twin_config, smap = twin_env_config(config, twins[twin_name])
    twin_env = make_native_vector_env("IRS/YawTracking-v0", 2, {"config": twin_config})
    (dac,) = resolve_policies(["dac"])
    policy = dac.make(irs_env)
    a = rollout(policy, irs_env, [0, 1])
    b = rollout(ScaledObservationPolicy(policy, irs_env.unwrapped.observation_layout, smap),
                twin_env, [0, 1])  # fmt: skip
    lam = smap.time_ratio
    np.testing.assert_allclose(b.signals["time"], lam * a.signals["time"], rtol=1e-12)
    scale = np.abs(a.signals["yaw_rate"]).max()
    np.testing.assert_allclose(lam * b.signals["yaw_rate"], a.signals["yaw_rate"],
                               rtol=0, atol=1e-5 * scale)  # fmt: skip
    np.testing.assert_allclose(lam * b.signals["yaw_rate_ref"], a.signals["yaw_rate_ref"],
                               rtol=0, atol=1e-12 * scale)  # fmt: skip
    np.testing.assert_allclose(b.signals["rear_cmd"], a.signals["rear_cmd"], atol=1e-5)
    np.testing.assert_array_equal(b.signals["front_cmd"], a.signals["front_cmd"])
    assert a.signals["rate_limited_front"].max() > 0
    np.testing.assert_array_equal(b.signals["rate_limited_front"], a.signals["rate_limited_front"])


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


# ------------------------------------------------------------ tables, CLI
def test_tables_and_files_hold_every_number(tmp_path: Path):
    settings = ScaleTransferSettings(tire_model="linear", **TINY)
    result = evaluate_scale_transfer(resolve_policies(["open_loop"]), settings)
    header, rows = summary_table(result.summary)
    assert len(header) == len(rows[0]) == 8
    assert rows[0][:3] == ["open_loop", "sine", "nominal"]
    header, rows = twin_table(result.twins)
    assert [r[0] for r in rows] == ["irs", "pi_twin", "friction_twin"]
    tables = similitude_tables(result.studies)
    assert len(tables) == 2
    assert all(len(t[2]) == 2 for t in tables)  # two amplitudes
    path = write_scale_transfer(result, tmp_path)
    data = json.loads(path.read_text())
    assert data["summary"][0]["nrmse_irs"] == pytest.approx(result.summary[0]["nrmse_irs"])
    assert data["settings"]["tire_model"] == "linear"
    lines = (tmp_path / "scale_transfer.csv").read_text().splitlines()
    assert len(lines) == 1 + 3


def test_cli_writes_the_folder_and_prints_the_tables(tmp_path: Path, capsys):
    out = tmp_path / "st"
    argv = ["--policies", "open_loop", "--episode-length", "0.5", "--amplitudes", "0.2",
            "--tire-model", "linear", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| open_loop | sine | nominal |" in printed
    assert (out / "scale_transfer.json").is_file()
    assert main(["--policies", "open_loop", "--tire-model", "fiala"]) == 2
    assert "tire_model" in capsys.readouterr().err
    assert math.isfinite(json.loads((out / "scale_transfer.json").read_text())["wall_s"])


def test_report_gains_the_scale_transfer_section(tmp_path: Path):
    from train.evaluate import EvalSettings, evaluate_grid, write_results
    from train.report import build_report

    grid = EvalSettings(
        speeds=(3.0,), maneuvers=("sine",), conditions=("nominal",), seeds=1, frequency=False
    )
    sources = resolve_policies(["open_loop", "dac"])
    write_results(evaluate_grid(sources, grid, progress=False), tmp_path)
    md = build_report(tmp_path).read_text()
    assert "Scale transfer" not in md  # no scale_transfer.json yet
    settings = ScaleTransferSettings(tire_model="brush", **TINY)
    result = evaluate_scale_transfer(sources, settings)
    write_scale_transfer(result, tmp_path)
    md = build_report(tmp_path).read_text()
    assert "## Scale transfer" in md
    dac = next(r for r in result.summary if r["policy"] == "dac")
    row = summary_table([dac])[1][0]
    assert "| " + " | ".join(row) + " |" in md
    assert "friction_twin: irs2 at 3 m/s" in md
    assert "Nonlinear-range similitude" in (tmp_path / "report.html").read_text()
