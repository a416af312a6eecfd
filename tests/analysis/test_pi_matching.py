"""Ballast (parallel-axis theorem) and the speed/ballast matcher on known answers."""

import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.pi_matching import add_point_masses, match_pi_groups
from irs_gym.analysis.similitude import (
    PI_GROUPS,
    pi_groups,
)
from irs_gym.validation import ParameterError
from tests.analysis.helpers import irs2_chassis, similar_car


def test_point_masses_follow_the_parallel_axis_theorem():
    c = irs2_chassis()
    m, x = np.array([0.5, 0.8]), np.array([0.10, -0.07])
    out = add_point_masses(c, m, x)
    M = c.mass + m.sum()
    x_c = (m @ x) / M
    # Second moment about the old CG, moved to the new one: J_old - M x_c^2.
    j_old = c.yaw_inertia + m @ x**2
    assert out.mass == pytest.approx(M)
    assert out.yaw_inertia == pytest.approx(j_old - M * x_c**2)
    assert out.cg_to_front == pytest.approx(c.cg_to_front - x_c)
    assert out.wheelbase == pytest.approx(c.wheelbase)
    assert out.cornering_stiffness_front == c.cornering_stiffness_front


def test_load_proportional_stiffness_follows_the_axle_load():
    c = irs2_chassis()
    out = add_point_masses(c, [1.0], [0.05], cornering_load_exponent=1.0)
    assert out.cornering_stiffness_front / out.normal_load_front == pytest.approx(
        c.cornering_stiffness_front / c.normal_load_front
    )
    assert out.cornering_stiffness_rear / out.normal_load_rear == pytest.approx(
        c.cornering_stiffness_rear / c.normal_load_rear
    )


def test_ballast_outside_the_wheelbase_is_rejected():
    with pytest.raises(ParameterError, match="outside the wheelbase"):
        add_point_masses(irs2_chassis(), [50.0], [0.5])


def test_matcher_recovers_a_known_ballast_and_speed_on_a_synthetic_car():
    base = irs2_chassis()
    positions = np.array([0.10, -0.12])
    true_masses, true_speed = np.array([0.6, 0.9]), 2.2
    ballasted = add_point_masses(base, true_masses, positions)
    # The target is a full-size car with the ballasted car's Pi groups.
    target = similar_car(ballasted, mass=350.0, length=9.0, speed=11.0)
    match = match_pi_groups(base, target, true_speed * 11.0, positions=positions, max_mass=2.0)
    assert match.success
    np.testing.assert_allclose(match.masses, true_masses, rtol=1e-6)
    assert match.speed == pytest.approx(true_speed, rel=1e-8)
    assert match.max_relative_error < 1e-8
    assert match.pole_error < 1e-8


def test_matcher_with_fixed_speed_and_groups_target_reports_the_residual():
    base = irs2_chassis()
    target = irs_gym.get_vehicle("rajamani_sedan")
    match = match_pi_groups(
        base, pi_groups(target, 25.0), positions=[0.12, -0.12], max_mass=1.5, speed=3.0
    )
    assert match.speed == 3.0
    assert np.all((match.masses >= 0) & (match.masses <= 1.5))
    # The residual is reported group by group and is what the chassis gives.
    achieved = pi_groups(match.chassis, 3.0)
    target_groups = pi_groups(target, 25.0)
    for k in PI_GROUPS:
        assert match.relative_error[k] == pytest.approx(achieved[k] / target_groups[k] - 1)
    # Ballast cannot change the stiffness groups at a fixed speed, so some remains.
    assert match.max_relative_error > 0.01


def test_matcher_is_no_worse_than_no_ballast_at_the_best_speed():
    base = irs2_chassis()
    target = irs_gym.get_vehicle("commonroad_bmw_320i")
    match = match_pi_groups(base, target, 25.0, positions=[0.12, -0.12], max_mass=2.0)
    g_t = pi_groups(target, 25.0)

    def cost(c, u):
        g = pi_groups(c, u)
        return sum(np.log(g[k] / g_t[k]) ** 2 for k in PI_GROUPS)

    speeds = np.linspace(0.5, 6.7, 400)
    assert cost(match.chassis, match.speed) <= min(cost(base, u) for u in speeds) + 1e-12


def test_matcher_needs_a_target_speed_for_a_car():
    with pytest.raises(ParameterError, match="target_speed"):
        match_pi_groups(irs2_chassis(), irs2_chassis(), positions=[0.1], max_mass=1.0)
