import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate

import irs_gym
from irs_gym.dynamics import ChainConfig, Plant
from irs_gym.dynamics.bicycle import bicycle_matrices
from irs_gym.dynamics.tires import (
    TIRE_MODELS,
    brush_force,
    chassis_derivative,
    chassis_parameter_row,
    lateral_force,
    pacejka_force,
    saturation_slip,
    slip_angles,
)
from irs_gym.validation import ParameterError

C, F_MAX = 45.0, 22.5  # irs2 front axle: Cf [N/rad], mu * static load [N]


# ----------------------------------------------------------------- tire laws
@pytest.mark.parametrize("model", TIRE_MODELS)
def test_every_tire_law_has_the_linear_slope_at_zero_slip(model):
    for alpha in (1e-6, -1e-6):
        f = lateral_force(alpha, C, F_MAX, model)
        assert f == pytest.approx(C * alpha, rel=1e-5)


@pytest.mark.parametrize("model", ["brush", "pacejka"])
def test_small_slip_force_equals_the_linear_one_to_second_order(model):
    alpha = np.linspace(-1e-3, 1e-3, 11)
    # brush: relative error C |alpha| / (3 F_max); pacejka: O(alpha^2).
    np.testing.assert_allclose(lateral_force(alpha, C, F_MAX, model), C * alpha, rtol=1e-3)


def test_brush_tire_saturates_at_mu_times_the_normal_load():
    chassis = irs_gym.get_vehicle("irs2").chassis
    peak = chassis.friction_coefficient * chassis.normal_load_front
    alpha_sl = saturation_slip(chassis.cornering_stiffness_front, peak, "brush")
    assert alpha_sl == pytest.approx(math.atan(3 * peak / chassis.cornering_stiffness_front))
    big = np.radians([60.0, 70.0, 85.0])
    big = big[big > alpha_sl]
    assert big.size > 0
    np.testing.assert_allclose(brush_force(big, chassis.cornering_stiffness_front, peak), peak)
    np.testing.assert_allclose(brush_force(-big, chassis.cornering_stiffness_front, peak), -peak)
    # Continuous at the sliding limit, monotone up to it.
    just_below = brush_force(alpha_sl * (1 - 1e-9), chassis.cornering_stiffness_front, peak)
    assert just_below == pytest.approx(peak, rel=1e-6)
    a = np.linspace(0, alpha_sl, 200)
    assert np.all(np.diff(brush_force(a, chassis.cornering_stiffness_front, peak)) > 0)


@pytest.mark.parametrize("model", ["brush", "pacejka"])
def test_force_keeps_the_sign_of_the_slip_beyond_ninety_degrees(model):
    # A spinning car feeds slip angles past pi/2 (alpha = delta - atan(...) reaches
    # pi/2 + delta); the tire must still push against the slip, not with it.
    alpha = np.array([1.56, 1.6, 1.9, 2.5])
    f = lateral_force(alpha, C, F_MAX, model)
    assert np.all(f > 0.0)
    np.testing.assert_allclose(lateral_force(-alpha, C, F_MAX, model), -f)
    if model == "brush":
        np.testing.assert_allclose(f, F_MAX)  # full sliding


def test_pacejka_tire_peaks_at_mu_times_the_normal_load():
    alpha = np.linspace(0.0, 1.5, 30001)
    f = pacejka_force(alpha, 60000.0, 5000.0, shape=1.3)
    assert f.max() == pytest.approx(5000.0, rel=1e-7)
    assert np.all(np.abs(f) <= 5000.0 * (1 + 1e-12))
    assert alpha[np.argmax(f)] == pytest.approx(
        saturation_slip(60000.0, 5000.0, "pacejka"), abs=1e-4
    )
    # Beyond the peak it falls towards D sin(S pi / 2).
    far = pacejka_force(1e3, 60000.0, 5000.0, shape=1.3)
    assert far == pytest.approx(5000.0 * math.sin(1.3 * math.pi / 2), rel=1e-3)


def test_tire_laws_are_odd():
    alpha = np.radians(np.linspace(0.1, 40, 50))
    for model in TIRE_MODELS:
        np.testing.assert_allclose(
            lateral_force(-alpha, C, F_MAX, model), -lateral_force(alpha, C, F_MAX, model)
        )


def test_unknown_tire_model_is_rejected():
    with pytest.raises(ParameterError, match="model"):
        lateral_force(0.1, C, F_MAX, "magic")
    with pytest.raises(ParameterError, match="tire_model"):
        ChainConfig(tire_model="fiala")
    with pytest.raises(ParameterError, match="tire_shape"):
        ChainConfig(tire_model="pacejka", tire_shape=2.5)


# -------------------------------------------------------- nonlinear chassis
def test_nonlinear_chassis_linearizes_to_the_bicycle_model():
    v = irs_gym.get_vehicle("irs2")
    params = chassis_parameter_row(v, 3.0)[None, :]
    A, B = bicycle_matrices(v, 3.0)
    eps = 1e-7
    x0, u0 = np.zeros((1, 4)), np.zeros((1, 2))
    for model in TIRE_MODELS:
        for j in range(4):
            dx = np.zeros((1, 4))
            dx[0, j] = eps
            col = (
                chassis_derivative(x0 + dx, u0, params, model)
                - chassis_derivative(x0 - dx, u0, params, model)
            ) / (2 * eps)
            np.testing.assert_allclose(col[0], A[:, j], rtol=1e-6, atol=1e-6)
        for j in range(2):
            du = np.zeros((1, 2))
            du[0, j] = eps
            col = (
                chassis_derivative(x0, du, params, model)
                - chassis_derivative(x0, -du, params, model)
            ) / (2 * eps)
            np.testing.assert_allclose(col[0], B[:, j], rtol=1e-6, atol=1e-6)


def test_chassis_parameter_row_uses_friction_times_the_static_axle_loads():
    c = irs_gym.get_vehicle("commonroad_bmw_320i").chassis
    row = chassis_parameter_row(c, 25.0)
    assert row[6] == pytest.approx(c.friction_coefficient * c.normal_load_front)
    assert row[7] == pytest.approx(c.friction_coefficient * c.normal_load_rear)


def test_slip_angles_use_the_exact_kinematics():
    v = irs_gym.get_vehicle("irs2")
    params = chassis_parameter_row(v, 3.0)[None, :]
    state = np.array([[0.5, 2.0, 0.0, 0.0]])
    alpha = slip_angles(state, np.array([[0.1, -0.05]]), params)
    assert alpha[0, 0] == pytest.approx(0.1 - math.atan((0.5 + 0.115 * 2.0) / 3.0))
    assert alpha[0, 1] == pytest.approx(-0.05 - math.atan((0.5 - 0.155 * 2.0) / 3.0))


def test_the_nonlinear_plant_integrates_with_fourth_order_rk4():
    # Error against a fine plant step falls 16x per halving of the step:
    # classical RK4 (the plant runs no delay here, so every step is a whole
    # number of plant steps).
    v = irs_gym.get_vehicle("irs2")
    horizon = 0.05

    def run(plant_step):
        config = ChainConfig(plant_step=plant_step, delay=False, rate_limit=False,
                             tire_model="brush")  # fmt: skip
        n = round(horizon / plant_step)
        plant = Plant(v, 3.0, config, substeps=n)
        plant.state = np.array([[0.1, 0.5, 0.0, 0.0, 0.02, 0.0, -0.01, 0.0]])
        plant.step([[0.8, -0.3]])
        return plant.state[0]

    ref = run(horizon / 512)
    e1 = np.abs(run(horizon / 16) - ref).max()
    e2 = np.abs(run(horizon / 32) - ref).max()
    assert e1 / e2 == pytest.approx(16.0, rel=0.15)


# ------------------------------------------------------ plant, nonlinear path
def _run(plant, commands):
    out = []
    for cmd in commands:
        plant.step(cmd)
        out.append(plant.state.copy())
    return np.array(out)


def _random_commands(n_steps, n_envs, scale, seed=0):
    rng = np.random.default_rng(seed)
    return scale * rng.uniform(-1.0, 1.0, (n_steps, n_envs, 2))


@pytest.mark.parametrize(("model", "rtol"), [("brush", 1e-4), ("pacejka", 1e-6)])
def test_nonlinear_plant_equals_the_linear_plant_for_small_steer(model, rtol):
    v = irs_gym.get_vehicle("irs2")
    cmds = _random_commands(150, 1, scale=1e-4)
    lin = _run(Plant(v, 3.0), cmds)
    nl = _run(Plant(v, 3.0, ChainConfig(tire_model=model)), cmds)
    scale = np.abs(lin).max(axis=(0, 1))
    assert np.max(np.abs(nl - lin).max(axis=(0, 1)) / scale) < rtol


def test_rk4_path_with_the_linear_tire_law_is_the_exact_zoh_plant_to_small_angles():
    # Brush tires with a friction so high that they are linear at these slips
    # (force error C |alpha| / (3 F_max) ~ 1e-7), through the nonlinear path
    # (RK4, exact kinematics), against the exact ZOH plant: they differ by atan
    # and cos delta, at O(angle^2), and by RK4's O(dt^4) error.
    v = irs_gym.get_vehicle("irs2")
    exact = Plant(v, 3.0)
    rk4_plant = Plant(v, 3.0, ChainConfig(tire_model="linear"))
    brush = Plant(_slippery(v, 1e4), 3.0, ChainConfig(tire_model="brush"))
    a, b = [], []
    for cmd in _random_commands(100, 1, scale=0.01, seed=2):
        exact.step(cmd)
        rk4_plant.step(cmd)
        brush.step(cmd)
        a.append(exact.state[0])
        b.append(brush.state[0])
    a, b = np.array(a), np.array(b)
    np.testing.assert_array_equal(rk4_plant.state, exact.state)  # "linear": the ZOH path
    assert np.max(np.abs(b - a).max(axis=0) / np.abs(a).max(axis=0)) < 1e-5


def test_nonlinear_plant_matches_an_independent_ode_solution():
    v = _slippery(irs_gym.get_vehicle("irs2"), 0.3)
    U, dt = 3.0, 0.001
    m, iz, a, b = 4.0, 0.073, 0.115, 0.155
    cf, cr, mu, g = 45.0, 60.0, 0.3, 9.81
    ff_max, fr_max = mu * m * g * b / 0.27, mu * m * g * a / 0.27
    wf, zf, kf = 2 * math.pi * 8, 0.7, 0.35
    wr, zr, kr = 2 * math.pi * 6, 0.8, 0.30

    def fiala(alpha, c, fmax):
        z = math.tan(alpha)
        if abs(z) >= 3 * fmax / c:
            return math.copysign(fmax, alpha)
        return c * z - c * c / (3 * fmax) * z * abs(z) + c**3 / (27 * fmax**2) * z**3

    def rhs(_t, x, uf, ur):
        vy, r, psi, _y, df, dfd, dr, drd = x
        f_f = fiala(df - math.atan((vy + a * r) / U), cf, ff_max) * math.cos(df)
        f_r = fiala(dr - math.atan((vy - b * r) / U), cr, fr_max) * math.cos(dr)
        return [
            (f_f + f_r) / m - U * r,
            (a * f_f - b * f_r) / iz,
            r,
            U * math.sin(psi) + vy * math.cos(psi),
            dfd,
            wf * wf * (kf * uf - df) - 2 * zf * wf * dfd,
            drd,
            wr * wr * (kr * ur - dr) - 2 * zr * wr * drd,
        ]

    steps = 400  # plant steps (substeps=1), delay 15 steps
    u = np.zeros((steps, 2))
    u[:, 0] = 0.9 * np.sin(2 * math.pi * 1.5 * dt * np.arange(steps))
    u[:, 1] = -0.4
    plant = Plant(v, U, ChainConfig(rate_limit=False, tire_model="brush"), substeps=1)
    x = np.zeros(8)
    worst = 0.0
    for k in range(steps):
        plant.step(u[k][None])
        ud = u[k - 15] if k >= 15 else np.zeros(2)
        x = scipy.integrate.solve_ivp(
            rhs, (0, dt), x, args=tuple(ud), rtol=1e-11, atol=1e-13, method="DOP853"
        ).y[:, -1]
        worst = max(worst, abs(plant.state[0, 1] - x[1]))
    r_scale = np.abs(plant.state[0, 1])
    assert r_scale > 0.3  # a real manoeuvre
    assert worst < 1e-7


def _slippery(vehicle, mu):
    return vehicle.replace(chassis=dataclasses.replace(vehicle.chassis, friction_coefficient=mu))


def test_nonlinear_plant_lateral_acceleration_saturates_at_mu_g():
    mu = 0.2
    v = _slippery(irs_gym.get_vehicle("irs2"), mu)
    plant = Plant(v, 3.0, ChainConfig(tire_model="brush"))
    acc = []
    for _ in range(200):
        plant.step([[1.0, 0.0]])
        acc.append(plant.lateral_acceleration[0])
    acc = np.abs(acc)
    assert acc.max() <= mu * 9.81 * (1 + 1e-9)
    assert acc.max() > 0.9 * mu * 9.81
    # The linear plant goes far past it.
    lin = Plant(v, 3.0)
    for _ in range(200):
        lin.step([[1.0, 0.0]])
    assert abs(lin.lateral_acceleration[0]) > 2 * mu * 9.81


def test_nonlinear_plant_is_batched_like_single_envs():
    v = irs_gym.get_vehicle("irs2")
    speeds = [2.5, 3.0, 3.5]
    config = ChainConfig(tire_model="pacejka")
    cmds = _random_commands(60, 3, scale=0.8, seed=4)
    batch = _run(Plant([v] * 3, speeds, config), cmds)
    for i, s in enumerate(speeds):
        single = _run(Plant(v, s, config), cmds[:, i : i + 1])
        np.testing.assert_allclose(batch[:, i], single[:, 0], rtol=0, atol=1e-14)


def test_nonlinear_plant_rate_limit_and_ideal_steer():
    v = irs_gym.get_vehicle("irs2")
    plant = Plant(v, 3.0, ChainConfig(tire_model="brush"))
    lin = Plant(v, 3.0)
    # A full front step wants ~13 rad/s from the front servo: the 6 rad/s limit engages.
    for _ in range(4):
        flags = plant.step([[1.0, -1.0]])
        lin_flags = lin.step([[1.0, -1.0]])
        # The servos do not feel the tires: same angles and rate-limit activity.
        np.testing.assert_allclose(plant.steer_angles, lin.steer_angles, rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(flags.rate_limited, lin_flags.rate_limited)
    assert flags.rate_limited[0, 0] > 0
    assert np.all(np.abs(plant.steer_rates) <= 6.0 + 1e-12)
    config = ChainConfig(actuator_dynamics=False, delay=False, rate_limit=False, tire_model="brush")
    ideal = Plant(v, 3.0, config)
    ideal.step([[0.5, 0.0]])
    np.testing.assert_allclose(ideal.steer_angles, [[0.175, 0.0]])
    assert ideal.state.shape == (1, 4)
    assert ideal.yaw_rate[0] > 0
