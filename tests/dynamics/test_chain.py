import math

import control
import numpy as np
import pytest

import irs_gym
from irs_gym.dynamics import ChainConfig, chain_matrices, plant_transfer_function
from irs_gym.dynamics.bicycle import BicycleModel
from irs_gym.dynamics.chain import chain_state_names

OMEGA = np.logspace(-1, 2.7, 40)  # [rad/s]


def hand_servo(actuator):
    wn, zeta = actuator.natural_frequency, actuator.damping
    return control.tf([actuator.gain * wn**2], [1.0, 2 * zeta * wn, wn**2])


def chain_response(vehicle, speed, config, column, row=1):
    A, B = chain_matrices(vehicle, speed, config)
    n = A.shape[0]
    C = np.zeros((1, n))
    C[0, row] = 1.0
    return control.ss(A, B[:, [column]], C, [[0.0]])


@pytest.mark.parametrize(("name", "speed"), [("irs2", 3.0), ("irs2", 3.5), ("irs3", 2.0)])
@pytest.mark.parametrize(("column", "axle"), [(0, "front"), (1, "rear")])
def test_chain_matrices_equal_servo_in_series_with_bicycle(name, speed, column, axle):
    v = irs_gym.get_vehicle(name)
    servo = v.front_steer if axle == "front" else v.rear_steer
    expected = hand_servo(servo) * BicycleModel(v, speed).transfer_function(axle)
    actual = chain_response(v, speed, ChainConfig(), column)
    np.testing.assert_allclose(actual(1j * OMEGA), expected(1j * OMEGA), rtol=1e-9)


@pytest.mark.parametrize(("column", "axle"), [(0, "front"), (1, "rear")])
def test_ideal_chain_is_the_bicycle_model_times_the_servo_gain(column, axle):
    v = irs_gym.get_vehicle("irs2")
    servo = v.front_steer if axle == "front" else v.rear_steer
    A, _ = chain_matrices(v, 3.0, ChainConfig.ideal())
    assert A.shape == (4, 4)
    expected = servo.gain * BicycleModel(v, 3.0).transfer_function(axle)
    actual = chain_response(v, 3.0, ChainConfig.ideal(), column)
    np.testing.assert_allclose(actual(1j * OMEGA), expected(1j * OMEGA), rtol=1e-9)


def test_front_steer_only_car_has_no_rear_authority():
    v = irs_gym.get_vehicle("irs1")
    for config in (ChainConfig(), ChainConfig.ideal()):
        _, B = chain_matrices(v, 3.0, config)
        np.testing.assert_array_equal(B[:, 1], 0.0)
        assert np.any(B[:, 0] != 0.0)


def test_chain_state_names_follow_the_config():
    assert chain_state_names(ChainConfig()) == (
        "v",
        "r",
        "psi",
        "y",
        "delta_f",
        "delta_f_rate",
        "delta_r",
        "delta_r_rate",
    )
    assert chain_state_names(ChainConfig.ideal()) == ("v", "r", "psi", "y")


@pytest.mark.parametrize("speed", [2.0, 3.0, 3.5])
@pytest.mark.parametrize("axle", ["front", "rear"])
@pytest.mark.parametrize("pade_order", [1, 2])
def test_plant_transfer_function_is_servo_bicycle_and_pade(speed, axle, pade_order):
    v = irs_gym.get_vehicle("irs2")
    servo = v.front_steer if axle == "front" else v.rear_steer
    num, den = control.pade(v.delay, pade_order)
    expected = (
        hand_servo(servo) * BicycleModel(v, speed).transfer_function(axle) * control.tf(num, den)
    )
    actual = plant_transfer_function(v, speed, axle, pade_order=pade_order)
    np.testing.assert_allclose(actual(1j * OMEGA), expected(1j * OMEGA), rtol=1e-9)
    # DC gain: servo gain times U / (L + K_us U^2), negative for the rear.
    c = v.chassis
    dc = servo.gain * speed / (c.wheelbase + c.understeer_gradient * speed**2)
    sign = 1 if axle == "front" else -1
    assert control.dcgain(actual) == pytest.approx(sign * dc, rel=1e-9)
    # The Pade factor adds right-half-plane zeros; the rest stays minimum phase.
    zeros = control.zeros(actual)
    assert np.sum(zeros.real > 0) == pade_order


def test_plant_transfer_function_without_actuator_or_delay():
    v = irs_gym.get_vehicle("irs2")
    bicycle = BicycleModel(v, 3.0).transfer_function("front")
    no_delay = plant_transfer_function(v, 3.0, "front", pade_order=None)
    expected = hand_servo(v.front_steer) * bicycle
    np.testing.assert_allclose(no_delay(1j * OMEGA), expected(1j * OMEGA), rtol=1e-9)
    static = plant_transfer_function(v, 3.0, "front", actuator=False, pade_order=None)
    np.testing.assert_allclose(
        static(1j * OMEGA), v.front_steer.gain * bicycle(1j * OMEGA), rtol=1e-9
    )


def test_plant_transfer_function_with_delay_has_the_delay_phase_at_low_frequency():
    v = irs_gym.get_vehicle("irs2")
    with_delay = plant_transfer_function(v, 3.0, "front", pade_order=3)
    without = plant_transfer_function(v, 3.0, "front", pade_order=None)
    w = np.array([0.5, 2.0, 10.0])
    lag = np.angle(with_delay(1j * w) / without(1j * w))
    np.testing.assert_allclose(lag, -w * v.delay, rtol=1e-6)


def test_plant_transfer_function_refuses_missing_actuators():
    with pytest.raises(ValueError, match="front-steer only"):
        plant_transfer_function(irs_gym.get_vehicle("irs1"), 3.0, "rear")
    with pytest.raises(ValueError, match="chassis-only"):
        plant_transfer_function(irs_gym.get_vehicle("f1tenth"), 5.0, "front")
    with pytest.raises(ValueError, match="axle"):
        plant_transfer_function(irs_gym.get_vehicle("irs2"), 3.0, "both")
    with pytest.raises(ValueError, match="chassis-only"):
        chain_matrices(irs_gym.get_vehicle("rajamani_sedan"), 25.0, ChainConfig())


def test_front_steer_only_car_has_a_front_plant_transfer_function():
    v = irs_gym.get_vehicle("irs1")
    tf = plant_transfer_function(v, 3.0, "front")
    c = v.chassis
    dc = v.front_steer.gain * 3.0 / (c.wheelbase + c.understeer_gradient * 9.0)
    assert control.dcgain(tf) == pytest.approx(dc)


def test_chain_config_presets():
    ideal = ChainConfig.ideal()
    assert (ideal.actuator_dynamics, ideal.delay, ideal.rate_limit, ideal.saturation) == (
        False,
        False,
        False,
        True,
    )
    linear = ChainConfig.linear()
    assert (linear.actuator_dynamics, linear.delay, linear.rate_limit, linear.saturation) == (
        True,
        True,
        False,
        False,
    )
    assert ChainConfig().plant_step == 0.001


@pytest.mark.parametrize("bad", [0.0, -0.001, math.nan, math.inf, True, 5.0])
def test_bad_plant_step_raises_naming_it(bad):
    with pytest.raises(ValueError, match=r"ChainConfig\.plant_step"):
        ChainConfig(plant_step=bad)


@pytest.mark.parametrize("field", ["actuator_dynamics", "delay", "rate_limit", "saturation"])
@pytest.mark.parametrize("bad", [1, 0, "yes", None])
def test_non_bool_switch_raises_naming_it(field, bad):
    with pytest.raises(ValueError, match=rf"ChainConfig\.{field} must be a bool"):
        ChainConfig(**{field: bad})
