"""The Pi-matched full-size twin and the scale map: same normalized dynamics."""

import math

import control
import numpy as np
import pytest

import irs_gym
from irs_gym.analysis.frequency_response import model_frequency_response
from irs_gym.analysis.pi_twin import (
    ScaleMap,
    chassis_from_pi_groups,
    friction_matched_speed,
)
from irs_gym.analysis.similitude import (
    PI_GROUPS,
    friction_group,
    pi_groups,
    time_scale,
)
from irs_gym.vehicles import Chassis
from tests.analysis.helpers import irs2_chassis, irs2_sedan_twin


def test_chassis_from_pi_groups_round_trips():
    g = pi_groups(irs2_chassis(), 3.0)
    c = chassis_from_pi_groups(g, mass=1500.0, wheelbase=2.7, speed=25.0)
    for k in PI_GROUPS:
        assert pi_groups(c, 25.0)[k] == pytest.approx(g[k], rel=1e-12)
    assert c.mass == 1500.0
    assert c.wheelbase == pytest.approx(2.7)


def test_friction_matched_speed_is_froude_scaling():
    u = friction_matched_speed(irs2_chassis(), 3.0, wheelbase=2.7, friction_coefficient=1.0)
    assert u == pytest.approx(3.0 * math.sqrt(2.7 / 0.27))
    twin = Chassis(1500.0, 2800.0, 1.2, 1.5, 1e5, 1e5, friction_coefficient=1.0)
    assert friction_group(twin, u) == pytest.approx(friction_group(irs2_chassis(), 3.0))


def test_pi_matched_vehicle_has_the_scale_cars_groups_and_scaled_actuators():
    irs2, twin = irs_gym.get_vehicle("irs2"), irs2_sedan_twin()
    for k in PI_GROUPS:
        assert pi_groups(twin, 25.0)[k] == pytest.approx(pi_groups(irs2, 3.0)[k], rel=1e-12)
    lam = (2.68 / 25.0) / (0.27 / 3.0)
    assert twin.chassis.mass == 1573.0
    assert twin.front_steer.natural_frequency == pytest.approx(2 * math.pi * 8 / lam)
    assert twin.rear_steer.rate_limit == pytest.approx(6.0 / lam)
    assert twin.front_steer.gain == irs2.front_steer.gain
    assert twin.delay == pytest.approx(0.015 * lam)
    assert twin.chassis.friction_coefficient == 1.0  # the sedan's
    assert friction_group(irs2_sedan_twin(True), 25.0) == pytest.approx(friction_group(irs2, 3.0))


@pytest.mark.parametrize("axle", ["front", "rear"])
def test_pi_matched_chain_has_the_same_normalized_frequency_response(axle):
    irs2, twin = irs_gym.get_vehicle("irs2"), irs2_sedan_twin()
    t_s, t_f = time_scale(irs2, 3.0), time_scale(twin, 25.0)
    w_norm = np.array([0.05, 0.2, 0.5, 1.0, 2.0, 4.0])  # omega L / U
    # Normalized yaw rate per volt: G(j w_norm / T) * T, exact delay included.
    h_s = model_frequency_response(irs2, 3.0, w_norm / t_s, axle).response * t_s
    h_f = model_frequency_response(twin, 25.0, w_norm / t_f, axle).response * t_f
    np.testing.assert_allclose(h_f, h_s, rtol=1e-10)


def test_scale_map_signals_and_controllers():
    irs2, twin = irs_gym.get_vehicle("irs2"), irs2_sedan_twin()
    smap = ScaleMap.between(irs2, 3.0, twin, 25.0)
    lam = smap.time_ratio
    assert lam == pytest.approx((2.68 / 25.0) / (0.27 / 3.0))
    assert smap.yaw_rate(1.0) * smap.time(1.0) == pytest.approx(1.0)  # angle per time
    assert smap.lateral_position(0.27) == pytest.approx(2.68)
    assert smap.lateral_acceleration(9.0 / 0.27) == pytest.approx(625.0 / 2.68)
    # Yaw-rate feedback: u = K_f(s) r_f = lambda K_s(lambda s) r_f.
    k_s = control.tf([0.05, 0.4], [1.0, 12.0, 30.0])
    k_f = smap.controller(k_s)
    for w in (0.3, 2.0, 9.0):
        assert k_f(1j * w) == pytest.approx(lam * k_s(1j * lam * w), rel=1e-12)
    # A feedforward on the (dimensionless) command: no gain factor.
    assert smap.controller(k_s, input_is_yaw_rate=False)(2j) == pytest.approx(k_s(2j * lam))
    # Discrete: same coefficients, period scaled.
    k_d = control.tf([0.1, -0.05], [1.0, -0.9], 0.01)
    k_fd = smap.controller(k_d)
    assert k_fd.dt == pytest.approx(0.01 * lam)
    np.testing.assert_allclose(k_fd.num[0][0], lam * np.array([0.1, -0.05]))
