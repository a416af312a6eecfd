"""The bicycle model against formulas derived here, independently of the package.

Equations of motion (slip angles, linear tires, per-axle stiffness)::

    alpha_f = delta_f - (v + a r) / U,   alpha_r = delta_r - (v - b r) / U
    m (v' + U r) = Cf alpha_f + Cr alpha_r,   Iz r' = a Cf alpha_f - b Cr alpha_r

Laplace transform and Cramer's rule for r give, multiplied through by m Iz U::

    r/delta_f = (a Cf m U s + Cf Cr L) / P(s)
    r/delta_r = -(b Cr m U s + Cf Cr L) / P(s)
    P(s) = m Iz U s^2 + (Iz (Cf + Cr) + m (a^2 Cf + b^2 Cr)) s
           + Cf Cr L^2 / U + m U (b Cr - a Cf)

so the DC gain is U / (L + K_us U^2) with K_us = (m / L)(b / Cf - a / Cr).
"""

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.signal

import irs_gym
from irs_gym.dynamics import BicycleModel, bicycle_matrices, yaw_rate_polynomials
from irs_gym.validation import ParameterError

from .helpers import OVERSTEER

# (vehicle, speeds [m/s]) covering the IRS cars and full-size cars.
CASES = [
    ("irs1", (1.0, 3.0, 5.0)),
    ("irs2", (1.0, 2.0, 3.0, 3.5, 6.0)),
    ("irs3", (1.5, 3.0, 4.5)),
    ("f1tenth", (2.0, 5.0, 10.0)),
    ("rajamani_sedan", (10.0, 25.0, 40.0)),
    ("commonroad_bmw_320i", (10.0, 25.0)),
]
POINTS = [(name, speed) for name, speeds in CASES for speed in speeds]


def params(name):
    c = irs_gym.get_vehicle(name).chassis if isinstance(name, str) else name
    return (
        c.mass,
        c.yaw_inertia,
        c.cg_to_front,
        c.cg_to_rear,
        c.cornering_stiffness_front,
        c.cornering_stiffness_rear,
    )


def hand_polynomials(name, U, axle):
    m, iz, a, b, cf, cr = params(name)
    L = a + b
    den = [m * iz * U, iz * (cf + cr) + m * (a * a * cf + b * b * cr), cf * cr * L * L / U]
    den[2] += m * U * (b * cr - a * cf)
    front = [a * cf * m * U, cf * cr * L]
    rear = [-b * cr * m * U, -cf * cr * L]
    num = front if axle == "front" else rear
    return np.array(num) / den[0], np.array(den) / den[0]


def derivatives(name, U, x, u):
    """Right-hand side of the equations of motion, states [v, r, psi, y]."""
    m, iz, a, b, cf, cr = params(name)
    v, r, psi, _ = x
    alpha_f = u[0] - (v + a * r) / U
    alpha_r = u[1] - (v - b * r) / U
    fy_f, fy_r = cf * alpha_f, cr * alpha_r
    return np.array([(fy_f + fy_r) / m - U * r, (a * fy_f - b * fy_r) / iz, r, v + U * psi])


def hand_matrices(name, U):
    # The model is linear: its Jacobian columns are its responses to unit vectors.
    A = np.column_stack([derivatives(name, U, e, np.zeros(2)) for e in np.eye(4)])
    B = np.column_stack([derivatives(name, U, np.zeros(4), e) for e in np.eye(2)])
    return A, B


def understeer_gradient(name):
    m, _, a, b, cf, cr = params(name)
    return m / (a + b) * (b / cf - a / cr)


def lateral_system(name, U, output):
    """The (v, r) subsystem from the hand-built matrices, one output, both inputs."""
    A, B = hand_matrices(name, U)
    C = np.zeros((1, 2))
    C[0, {"v": 0, "r": 1}[output]] = 1.0
    return control.ss(A[:2, :2], B[:2], C, np.zeros((1, 2)))


# ------------------------------------------------------------ model structure


@pytest.mark.parametrize(("name", "speed"), POINTS)
def test_matrices_equal_the_slip_angle_equations_of_motion(name, speed):
    A, B = bicycle_matrices(irs_gym.get_vehicle(name), speed)
    A_hand, B_hand = hand_matrices(name, speed)
    np.testing.assert_allclose(A, A_hand, rtol=1e-12, atol=1e-12 * np.abs(A_hand).max())
    np.testing.assert_allclose(B, B_hand, rtol=1e-12, atol=0)


def test_state_space_has_the_documented_signals():
    sys = BicycleModel(irs_gym.get_vehicle("irs2"), 3.0).state_space()
    assert sys.state_labels == ["v", "r", "psi", "y"]
    assert sys.input_labels == ["delta_f", "delta_r"]
    assert sys.output_labels == ["v", "r", "psi", "y"]
    # psi' = r and y' = v + U psi (small angles).
    np.testing.assert_array_equal(sys.A[2], [0.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(sys.A[3], [1.0, 0.0, 3.0, 0.0])


# ----------------------------------------------------------- transfer functions


@pytest.mark.parametrize("axle", ["front", "rear"])
@pytest.mark.parametrize(("name", "speed"), POINTS)
def test_yaw_rate_polynomials_equal_the_hand_derived_formulas(name, speed, axle):
    num, den = yaw_rate_polynomials(irs_gym.get_vehicle(name), speed, axle)
    num_hand, den_hand = hand_polynomials(name, speed, axle)
    np.testing.assert_allclose(num, num_hand, rtol=1e-12)
    np.testing.assert_allclose(den, den_hand, rtol=1e-12)


@pytest.mark.parametrize("axle", ["front", "rear"])
@pytest.mark.parametrize(("name", "speed"), POINTS)
def test_transfer_function_equals_ss2tf_of_the_equations_of_motion(name, speed, axle):
    tf = BicycleModel(irs_gym.get_vehicle(name), speed).transfer_function(axle)
    col = 0 if axle == "front" else 1
    # scipy's ss2tf (no minimal realization: python-control's slycot path
    # would cancel near-coincident roots of the full-size cars).
    sys = lateral_system(name, speed, "r")
    num, den = scipy.signal.ss2tf(sys.A, sys.B, sys.C, sys.D, input=col)
    num, den = np.ravel(num), np.ravel(den)
    num, den = num / den[0], den / den[0]
    # Strictly proper: any leading numerator coefficient beyond s^1 is zero.
    assert np.all(np.abs(num[:-2]) <= 1e-9 * np.abs(num).max())
    num = num[-2:]
    np.testing.assert_allclose(np.ravel(tf.num[0][0]), num, rtol=1e-9)
    np.testing.assert_allclose(np.ravel(tf.den[0][0]), den, rtol=1e-9)


@pytest.mark.parametrize("name", ["irs2", "rajamani_sedan"])
def test_state_space_frequency_response_equals_the_transfer_functions(name):
    v = irs_gym.get_vehicle(name)
    model = BicycleModel(v, v.design_speed)
    sys = model.state_space()
    omega = np.logspace(-1, 2.5, 25)
    for col, axle in enumerate(("front", "rear")):
        expected = model.transfer_function(axle)(1j * omega)
        actual = sys[1, col](1j * omega)
        np.testing.assert_allclose(actual, expected, rtol=1e-9)


@pytest.mark.parametrize(("name", "speed"), POINTS)
def test_poles_are_the_eigenvalues_of_the_lateral_dynamics(name, speed):
    model = BicycleModel(irs_gym.get_vehicle(name), speed)
    A, _ = hand_matrices(name, speed)
    eig = np.linalg.eigvals(A[:2, :2])
    poles = model.poles()
    key = lambda p: (round(p.real, 6), p.imag)  # noqa: E731
    np.testing.assert_allclose(sorted(poles, key=key), sorted(eig, key=key), rtol=1e-9)
    # Natural frequency and damping from the poles (python-control's damp).
    wn, zeta, _ = control.damp(control.tf([1.0], np.real(np.poly(eig))), doprint=False)
    if np.all(np.abs(eig.imag) > 0):
        assert model.natural_frequency == pytest.approx(wn[0], rel=1e-9)
        assert model.damping_ratio == pytest.approx(zeta[0], rel=1e-9)
    assert model.natural_frequency == pytest.approx(math.sqrt(np.prod(eig).real), rel=1e-9)
    assert model.damping_ratio == pytest.approx(
        -np.sum(eig).real / (2 * model.natural_frequency), rel=1e-9
    )
    assert model.is_stable


@pytest.mark.parametrize("axle", ["front", "rear"])
@pytest.mark.parametrize(("name", "speed"), POINTS)
def test_both_steer_paths_are_minimum_phase(name, speed, axle):
    model = BicycleModel(irs_gym.get_vehicle(name), speed)
    zeros = control.zeros(model.transfer_function(axle))
    assert zeros.shape == (1,)
    assert zeros.real.max() < 0
    m, _, a, b, cf, cr = params(name)
    L = a + b
    hand_zero = -cr * L / (m * a * speed) if axle == "front" else -cf * L / (m * b * speed)
    assert model.zero(axle) == pytest.approx(hand_zero, rel=1e-12)
    assert zeros[0].real == pytest.approx(hand_zero, rel=1e-9)


@pytest.mark.parametrize(("name", "speed"), POINTS)
def test_dc_gain_is_speed_over_wheelbase_plus_understeer_term(name, speed):
    model = BicycleModel(irs_gym.get_vehicle(name), speed)
    _, _, a, b, _, _ = params(name)
    expected = speed / (a + b + understeer_gradient(name) * speed**2)
    assert control.dcgain(model.transfer_function("front")) == pytest.approx(expected, rel=1e-9)
    assert control.dcgain(model.transfer_function("rear")) == pytest.approx(-expected, rel=1e-9)
    assert model.steady_state_yaw_gain("front") == pytest.approx(expected, rel=1e-12)
    assert model.steady_state_yaw_gain("rear") == pytest.approx(-expected, rel=1e-12)
    # And from the state space: the steady state of the (v, r) dynamics.
    dc = control.dcgain(lateral_system(name, speed, "r"))
    np.testing.assert_allclose(np.ravel(dc), [expected, -expected], rtol=1e-9)


def test_positive_front_steer_yaws_left_and_positive_rear_steer_yaws_right():
    model = BicycleModel(irs_gym.get_vehicle("irs2"), 3.0)
    t = np.linspace(0, 2, 401)
    sys = model.state_space()
    r_front = control.forced_response(sys[1, 0], t, np.full_like(t, 0.05)).outputs
    r_rear = control.forced_response(sys[1, 1], t, np.full_like(t, 0.05)).outputs
    assert r_front[-1] > 0
    assert r_rear[-1] < 0


# --------------------------------------------------------------- handling figures


@pytest.mark.parametrize("name", [name for name, _ in CASES])
def test_understeer_gradient_equals_the_hand_formula(name):
    model = BicycleModel(irs_gym.get_vehicle(name), 3.0)
    assert model.understeer_gradient == pytest.approx(understeer_gradient(name), abs=1e-15)


@pytest.mark.parametrize("name", ["irs2", "irs1", "f1tenth", "rajamani_sedan"])
def test_characteristic_speed_maximizes_the_yaw_gain_of_an_understeering_car(name):
    v = irs_gym.get_vehicle(name)
    K = understeer_gradient(name)
    L = v.chassis.wheelbase
    assert K > 0
    u_ch = BicycleModel(v, 1.0).characteristic_speed
    assert u_ch == pytest.approx(math.sqrt(L / K), rel=1e-12)
    speeds = np.linspace(0.2, 3.0, 2801) * u_ch
    gains = [BicycleModel(v, s).steady_state_yaw_gain() for s in speeds]
    assert speeds[int(np.argmax(gains))] == pytest.approx(u_ch, rel=2e-3)
    # At the characteristic speed the yaw gain is half the neutral-steer gain U / L.
    assert BicycleModel(v, u_ch).steady_state_yaw_gain() == pytest.approx(u_ch / (2 * L))
    assert math.isnan(BicycleModel(v, 1.0).critical_speed)


def test_oversteering_car_loses_stability_at_its_critical_speed():
    K = understeer_gradient(OVERSTEER)
    assert K < 0
    u_cr = BicycleModel(OVERSTEER, 1.0).critical_speed
    assert u_cr == pytest.approx(math.sqrt(-OVERSTEER.wheelbase / K), rel=1e-12)
    assert math.isnan(BicycleModel(OVERSTEER, 1.0).characteristic_speed)
    assert BicycleModel(OVERSTEER, 0.99 * u_cr).is_stable
    assert not BicycleModel(OVERSTEER, 1.01 * u_cr).is_stable
    assert math.isnan(BicycleModel(OVERSTEER, 1.01 * u_cr).natural_frequency)
    # The steady yaw gain grows without bound as U approaches the critical speed.
    gains = [BicycleModel(OVERSTEER, f * u_cr).steady_state_yaw_gain() for f in (0.9, 0.99, 0.999)]
    assert gains[0] < gains[1] < gains[2]
    assert gains[2] > 50 * gains[0]
    # One pole crosses the origin there: the constant term of P(s) vanishes.
    _, den = hand_polynomials(OVERSTEER, u_cr, "front")
    assert abs(den[2]) < 1e-9 * abs(den[1]) ** 2


def test_neutral_steer_car_has_no_characteristic_or_critical_speed():
    neutral = dataclasses.replace(OVERSTEER, cg_to_front=0.135, cg_to_rear=0.135)
    model = BicycleModel(neutral, 3.0)
    assert model.understeer_gradient == 0.0
    assert math.isnan(model.characteristic_speed)
    assert math.isnan(model.critical_speed)
    assert model.steady_state_yaw_gain() == pytest.approx(3.0 / 0.27)


@pytest.mark.parametrize("name", ["irs2", "irs3"])
@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0, 3.0, 3.5, 6.0])
def test_steady_sideslip_rear_ratio_zeroes_the_steady_lateral_velocity(name, speed):
    model = BicycleModel(irs_gym.get_vehicle(name), speed)
    k = model.steady_state_sideslip_rear_ratio()
    v_gain = np.ravel(control.dcgain(lateral_system(name, speed, "v")))
    r_gain = np.ravel(control.dcgain(lateral_system(name, speed, "r")))
    assert abs(v_gain[0] + k * v_gain[1]) < 1e-12 * abs(v_gain[0])
    # The yaw rate is still there (the rear steer does not cancel the turn).
    assert r_gain[0] + k * r_gain[1] > 0.1 * r_gain[0]
    # Counter-phase at low speed, in-phase above sqrt(Cr b L / (m a)).
    m, _, a, b, _, cr = params(name)
    u_zero = math.sqrt(cr * b * (a + b) / (m * a))
    assert np.sign(k) == np.sign(speed - u_zero)


def test_steady_sideslip_rear_ratio_is_zero_at_its_sign_change_speed():
    m, _, a, b, _, cr = params("irs2")
    u_zero = math.sqrt(cr * b * (a + b) / (m * a))
    k = BicycleModel(irs_gym.get_vehicle("irs2"), u_zero).steady_state_sideslip_rear_ratio()
    assert k == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("name", "speed"), [("irs2", 3.0), ("rajamani_sedan", 25.0)])
def test_lateral_acceleration_in_steady_state_is_speed_times_yaw_rate(name, speed):
    model = BicycleModel(irs_gym.get_vehicle(name), speed)
    C, D = model.lateral_acceleration_output()
    steer = np.array([0.02, 0.0])
    # Steady state of (v, r): x = -A^-1 B u (psi, y keep growing and do not enter a_y).
    A, B = hand_matrices(name, speed)
    x_lat = -np.linalg.solve(A[:2, :2], B[:2] @ steer)
    assert C[2] == C[3] == 0.0
    a_y = C[:2] @ x_lat + D @ steer
    assert a_y == pytest.approx(speed * x_lat[1], rel=1e-9)
    # The textbook steady-state gain a_y / delta_f = U^2 / (L + K_us U^2).
    _, _, a, b, _, _ = params(name)
    gain = speed**2 / (a + b + understeer_gradient(name) * speed**2)
    assert a_y == pytest.approx(gain * steer[0], rel=1e-9)


def test_lateral_acceleration_output_equals_a_finite_difference_of_v_plus_u_r():
    U = 3.0
    model = BicycleModel(irs_gym.get_vehicle("irs2"), U)
    C, D = model.lateral_acceleration_output()
    t = np.linspace(0.0, 2.0, 20001)
    u = np.vstack([0.05 * np.sin(2 * np.pi * 1.3 * t), 0.03 * np.cos(2 * np.pi * 0.7 * t)])
    x = control.forced_response(model.state_space(), t, u).states
    v_dot = np.gradient(x[0], t)
    a_fd = v_dot + U * x[1]
    a_y = C @ x + D @ u
    inner = slice(10, -10)
    np.testing.assert_allclose(a_y[inner], a_fd[inner], atol=1e-5 * np.abs(a_y).max())


# --------------------------------------------------------------------- errors


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf, True])
def test_bad_speed_raises_naming_it(speed):
    with pytest.raises(ValueError, match="speed"):
        BicycleModel(irs_gym.get_vehicle("irs2"), speed)
    with pytest.raises(ValueError, match="speed"):
        yaw_rate_polynomials(irs_gym.get_vehicle("irs2"), speed, "front")


def test_bad_axle_and_vehicle_raise_naming_them():
    model = BicycleModel(irs_gym.get_vehicle("irs2"), 3.0)
    with pytest.raises(ValueError, match=r"axle must be one of \['front', 'rear'\]"):
        model.transfer_function("middle")
    with pytest.raises(ValueError, match="axle"):
        model.steady_state_yaw_gain("left")
    with pytest.raises(ParameterError, match="vehicle must be a Vehicle or Chassis"):
        BicycleModel("irs2", 3.0)
