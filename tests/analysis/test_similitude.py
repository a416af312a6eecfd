"""Pi groups, normalized poles and the dimensionless model against hand results."""

import control
import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.similitude import (
    PI_GROUPS,
    dimensionless_matrices,
    dimensionless_state_space,
    friction_group,
    normalized_poles,
    pi_group_values,
    pi_groups,
    time_scale,
)
from irs_gym.dynamics import BicycleModel
from irs_gym.validation import ParameterError
from irs_gym.vehicles import chassis_of
from tests.analysis.helpers import irs2_chassis, rescaled, similar_car


def test_pi_groups_match_hand_computed_irs2_values():
    g = pi_groups(irs_gym.get_vehicle("irs2"), 3.0)
    L = 0.27
    assert g["front_length"] == pytest.approx(0.115 / L)
    assert g["rear_length"] == pytest.approx(0.155 / L)
    assert g["front_stiffness"] == pytest.approx(45.0 * L / (4.0 * 9.0))
    assert g["rear_stiffness"] == pytest.approx(60.0 * L / (4.0 * 9.0))
    assert g["yaw_inertia"] == pytest.approx(0.073 / (4.0 * L * L))
    assert tuple(g) == PI_GROUPS


def test_pi_groups_are_dimensionless_grams_centimetres_milliseconds():
    c = irs2_chassis()
    # kg -> g (x1000), m -> cm (x100), s -> ms (x1000); speed m/s -> cm/ms (x0.1).
    g_si = pi_groups(c, 3.0)
    g_cgs = pi_groups(rescaled(c, 1e3, 1e2, 1e3), 3.0 * 1e2 / 1e3)
    for k in PI_GROUPS:
        assert g_cgs[k] == pytest.approx(g_si[k], rel=1e-12)
    # The friction group too, with g in cm/ms^2.
    assert friction_group(rescaled(c, 1e3, 1e2, 1e3), 0.3, gravity=9.81e2 / 1e6) == (
        pytest.approx(friction_group(c, 3.0), rel=1e-12)
    )


def test_pi_groups_change_when_only_the_speed_changes():
    c = irs2_chassis()
    g3, g35 = pi_groups(c, 3.0), pi_groups(c, 3.5)
    assert g35["front_stiffness"] == pytest.approx(g3["front_stiffness"] * (3.0 / 3.5) ** 2)
    assert g35["yaw_inertia"] == g3["yaw_inertia"]


def test_equal_pi_groups_give_equal_normalized_poles_but_different_dimensional_poles():
    c = irs2_chassis()
    big = similar_car(c, mass=300.0, length=10.0, speed=8.0)
    for k in PI_GROUPS:
        assert pi_groups(big, 24.0)[k] == pytest.approx(pi_groups(c, 3.0)[k], rel=1e-12)
    np.testing.assert_allclose(normalized_poles(big, 24.0), normalized_poles(c, 3.0), rtol=1e-10)
    # The dimensional poles differ by the time scale ratio (L/U: 10/8).
    p_small = BicycleModel(c, 3.0).poles()
    p_big = BicycleModel(big, 24.0).poles()
    np.testing.assert_allclose(np.sort_complex(p_big * 10 / 8), np.sort_complex(p_small))


def test_normalized_poles_are_the_eigenvalues_of_the_dimensionless_model():
    for name in irs_gym.list_vehicles():
        v = irs_gym.get_vehicle(name)
        A, _ = dimensionless_matrices(pi_groups(v, v.design_speed))
        eig = np.sort_complex(np.linalg.eigvals(A[:2, :2]))
        np.testing.assert_allclose(eig, normalized_poles(v, v.design_speed), rtol=1e-9)


def test_dimensionless_step_response_equals_the_dimensional_one_in_normalized_time():
    v = irs_gym.get_vehicle("irs2")
    U, T = 3.0, time_scale(v, 3.0)
    tau = np.linspace(0.0, 20.0, 401)
    dim = BicycleModel(v, U).state_space()
    nd = dimensionless_state_space(v, U)
    u = np.vstack([np.full(tau.size, 0.02), np.full(tau.size, -0.01)])
    y_dim = control.forced_response(dim, tau * T, u).outputs
    y_nd = control.forced_response(nd, tau, u).outputs
    L = v.chassis.wheelbase
    np.testing.assert_allclose(y_nd[0], y_dim[0] / U, atol=1e-12)  # beta = v / U
    np.testing.assert_allclose(y_nd[1], y_dim[1] * T, atol=1e-12)  # rho = r L / U
    np.testing.assert_allclose(y_nd[2], y_dim[2], atol=1e-12)  # psi
    np.testing.assert_allclose(y_nd[3], y_dim[3] / L, atol=1e-12)  # eta = y / L


def test_dimensionless_matrices_reject_missing_groups():
    with pytest.raises(ParameterError, match="yaw_inertia"):
        dimensionless_matrices({k: 0.5 for k in PI_GROUPS[:-1]})


def test_chassis_of_takes_a_vehicle_or_a_chassis_and_nothing_else():
    v = irs_gym.get_vehicle("irs2")
    assert chassis_of(v) is v.chassis
    assert chassis_of(v.chassis) is v.chassis
    with pytest.raises(ParameterError, match="vehicle must be a Vehicle or Chassis"):
        chassis_of("irs2")


def test_pi_group_values_are_in_the_papers_order_and_checked():
    g = pi_groups(irs2_chassis(), 3.0)
    np.testing.assert_array_equal(pi_group_values(g), [g[k] for k in PI_GROUPS])
    with pytest.raises(ParameterError, match="unknown"):
        pi_group_values({**g, "speed": 1.0})
    with pytest.raises(ParameterError, match="yaw_inertia"):
        pi_group_values({**g, "yaw_inertia": 0.0})
    with pytest.raises(ParameterError, match="mapping"):
        pi_group_values([0.4, 0.6, 0.3, 0.4, 0.25])
