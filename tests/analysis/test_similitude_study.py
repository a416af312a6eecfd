"""Similitude past linearity: saturating tires need the friction group matched too."""

import pytest

import irs_gym
from irs_gym.analysis.pi_twin import (
    friction_matched_speed,
    pi_matched_vehicle,
)
from irs_gym.analysis.similitude_study import nonlinear_similitude_study
from tests.analysis.helpers import irs2_sedan_twin

AMPS = (0.01, 0.3, 1.0)


def test_linear_tires_keep_similitude_at_every_amplitude():
    study = nonlinear_similitude_study(
        irs_gym.get_vehicle("irs2"),
        irs2_sedan_twin(),
        amplitudes=AMPS,
        tire_model="linear",
        duration=15,
    )
    assert study.pi_mismatch < 1e-12
    assert study.full_friction_group < 0.2 * study.scale_friction_group
    for row in study.rows:
        assert row.difference < 1e-9


def test_saturating_tires_break_similitude_unless_the_friction_group_matches():
    irs2 = irs_gym.get_vehicle("irs2")
    highway = nonlinear_similitude_study(irs2, irs2_sedan_twin(), amplitudes=AMPS, duration=15)
    matched = nonlinear_similitude_study(irs2, irs2_sedan_twin(True), amplitudes=AMPS, duration=15)
    # Same Pi groups, mismatched friction group: close at small steer, apart at large.
    assert highway.rows[0].difference < 0.02
    assert highway.rows[-1].difference > 0.3
    assert highway.rows[-1].full_slip > 1.0  # the full-size front axle slides
    assert [r.difference for r in highway.rows] == sorted(r.difference for r in highway.rows)
    # Friction group matched too: the same normalized response at every amplitude.
    for row in matched.rows:
        assert row.difference < 1e-9
        assert row.full_slip == pytest.approx(row.scale_slip, rel=1e-9)


def test_study_at_the_froude_speed_matches_with_a_physical_friction():
    irs2 = irs_gym.get_vehicle("irs2")
    sedan = irs_gym.get_vehicle("rajamani_sedan")
    u = friction_matched_speed(irs2, 3.0, sedan.chassis.wheelbase, 1.0)
    twin = pi_matched_vehicle(irs2, 3.0, sedan, u)
    study = nonlinear_similitude_study(
        irs2, twin, amplitudes=(1.0,), tire_model="pacejka", duration=15
    )
    assert study.full_friction_group == pytest.approx(study.scale_friction_group)
    assert study.rows[0].difference < 1e-9
    # And the large step is far from linear: the tires matter.
    assert study.rows[0].scale_final < 0.95 * study.rows[0].linear_final
    assert "| 1.000 |" in study.markdown()
