import math

import control
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import irs_gym
from irs_gym.dynamics.treadmill import belt as tm
from irs_gym.dynamics.treadmill import footprint as fp

BELT = tm.BeltParams()
SERVO = tm.PositionServoParams()
BODY = irs_gym.get_vehicle("irs2").body
DT = BELT.plant_step


def _ramp_profile(u0, u1, rate, t_start, duration):
    """Car speed per plant step: hold u0, ramp at `rate` [m/s^2] to u1, hold."""
    t = np.arange(round(duration / DT)) * DT
    sign = np.sign(u1 - u0)
    u = u0 + sign * rate * np.clip(t - t_start, 0.0, None)
    return np.minimum(u, u1) if sign > 0 else np.maximum(u, u1)


def _simulate(profile, servo=SERVO, belt=BELT, heading=0.0):
    """Run one env through a per-plant-step speed profile; return x, belt speed, states."""
    state = tm.initial_state(belt, servo, profile[0])
    xs, vs, states = [], [], []
    for u in profile:
        state = tm.step(belt, servo, state, u, heading)
        xs.append(state.position[0])
        vs.append(state.belt_speed[0])
        states.append(state)
    return np.array(xs), np.array(vs), states


# ------------------------------------------------------------ position servo


def test_servo_holds_car_within_1cm_while_car_speeds_up_from_2_to_4_mps():
    # The car's drive accelerates it at 2 m/s^2 (0.2 g): 2 -> 4 m/s in 1 s.
    profile = _ramp_profile(2.0, 4.0, rate=2.0, t_start=0.5, duration=5.0)
    x, v, _ = _simulate(profile)
    assert np.abs(x - SERVO.setpoint).max() < 0.01
    assert abs(x[-1] - SERVO.setpoint) < 1e-4  # settled again
    assert v[-1] == pytest.approx(4.0, abs=1e-4)


def test_servo_holds_car_within_1cm_while_car_slows_at_what_friction_can_follow():
    # Coasting friction decelerates the belt by c + v/tau_f >= 0.97 m/s^2 at 2..4 m/s,
    # so a 4 -> 2 m/s slow-down at 0.9 m/s^2 stays within the drive's range.
    profile = _ramp_profile(4.0, 2.0, rate=0.9, t_start=0.5, duration=6.0)
    x, v, _ = _simulate(profile)
    assert np.abs(x - SERVO.setpoint).max() < 0.01
    assert v[-1] == pytest.approx(2.0, abs=1e-4)


def test_car_slowing_faster_than_friction_drifts_back_then_returns():
    # At 2 m/s^2 the car slows faster than friction can slow the belt: the drive is
    # off, the belt coasts, and the car drifts towards the back of the belt (the
    # module docstring's half a metre), the integrator frozen meanwhile (anti-windup).
    profile = _ramp_profile(4.0, 2.0, rate=2.0, t_start=0.5, duration=8.0)
    x, v, states = _simulate(profile)
    drift = SERVO.setpoint - x.min()
    assert 0.40 < drift < 0.55
    coasting = [s for s in states if s.drive_acceleration[0] == 0.0]
    assert len(coasting) > 500  # the drive was off for over half a second
    integrals = {float(s.integral[0]) for s in coasting}
    assert len(integrals) == 1  # no integration while coasting with e < 0
    # Coasting follows friction alone: dv/dt = -(c + v / tau_f).
    k = next(i for i, s in enumerate(states) if s.drive_acceleration[0] == 0.0) + 100
    dv = (v[k + 1] - v[k]) / DT
    assert dv == pytest.approx(
        -(BELT.coulomb_deceleration + v[k] / BELT.friction_time_constant), rel=1e-3
    )
    assert abs(x[-1] - SERVO.setpoint) < 1e-3  # back at the set point
    assert x.max() - SERVO.setpoint < 0.03  # the frozen integrator gave little overshoot


def test_ramp_error_without_feedforward_settles_at_ramp_rate_over_integral_gain():
    # Type-2 loop: a speed ramp A leaves e_ss = A / k_i (final-value theorem).
    servo = tm.PositionServoParams(feedforward=False)
    rate = 0.5
    profile = _ramp_profile(1.0, 5.0, rate=rate, t_start=0.0, duration=7.0)
    x, _, _ = _simulate(profile, servo=servo)
    assert x[int(6.0 / DT)] - servo.setpoint == pytest.approx(rate / servo.integral_gain, rel=1e-3)


def test_ramp_error_with_feedforward_settles_to_zero():
    profile = _ramp_profile(1.0, 5.0, rate=0.5, t_start=0.0, duration=7.0)
    x, _, _ = _simulate(profile)
    assert abs(x[int(6.0 / DT)] - SERVO.setpoint) < 1e-6


def test_loop_matches_python_control_zoh_of_belt_friction_ode():
    # Within the drive's range the loop is linear: belt speed v and travel p obey
    # v' = -v / tau_f + (a_m - c), p' = v, with a_m held over each plant step.
    tau, c = BELT.friction_time_constant, BELT.coulomb_deceleration
    plant = control.ss([[-1.0 / tau, 0.0], [1.0, 0.0]], [[1.0], [0.0]], np.eye(2), 0)
    disc = control.c2d(plant, DT, method="zoh")
    phi, gamma = np.asarray(disc.A), np.asarray(disc.B)[:, 0]
    profile = _ramp_profile(2.0, 2.6, rate=0.5, t_start=0.2, duration=2.0)
    kp, ki, ks = SERVO.proportional_gain, SERVO.integral_gain, BELT.speed_loop_bandwidth
    v, x, integral = 2.0, 0.0, 0.0
    ref = []
    for u in profile:
        e = x - SERVO.setpoint
        v_ref = u + kp * e + ki * integral
        drive = ks * (v_ref - v) + c + v / tau
        assert 0.0 < drive < BELT.drive_acceleration_limit  # linear range
        integral += e * DT
        v_next, travel = phi @ np.array([v, 0.0]) + gamma * (drive - c)
        x += u * DT - travel
        v = v_next
        ref.append(x)
    x_sim, _, _ = _simulate(profile)
    np.testing.assert_allclose(x_sim, ref, rtol=0, atol=1e-12)


def test_coasting_belt_follows_analytic_friction_decay_and_stops():
    # Car at rest on the belt: it is carried back, e < 0 asks for 0 m/s, the drive is off.
    v0 = 2.0
    tau, c = BELT.friction_time_constant, BELT.coulomb_deceleration
    state = tm.TreadmillState(
        position=np.zeros(1),
        belt_speed=np.full(1, v0),
        integral=np.zeros(1),
        speed_command=np.zeros(1),
        drive_acceleration=np.zeros(1),
    )
    t_stop = tau * math.log((v0 + c * tau) / (c * tau))
    n = int(t_stop / DT) + 50
    speeds, positions = [], []
    for _ in range(n):
        state = tm.step(BELT, SERVO, state, 0.0)
        speeds.append(state.belt_speed[0])
        positions.append(state.position[0])
    t = DT * np.arange(1, n + 1)
    moving = t < t_stop
    v_exact = (v0 + c * tau) * np.exp(-t[moving] / tau) - c * tau
    np.testing.assert_allclose(np.array(speeds)[moving], v_exact, rtol=0, atol=1e-12)
    assert np.all(np.array(speeds)[~moving] == 0.0)
    travel = tau * (v0 + c * tau) * (1 - math.exp(-t_stop / tau)) - c * tau * t_stop
    assert positions[-1] == pytest.approx(-travel, abs=1e-12)


def test_car_moves_at_u_cos_psi_minus_v_sin_psi_over_a_belt_at_rest():
    # No feedforward, car behind the set point: the command is 0 and the belt stays at rest.
    servo = tm.PositionServoParams(feedforward=False)
    state = tm.initial_state(BELT, servo, 0.0, position=-1.0)
    u, psi, v = 0.5, 0.3, 0.1
    after = tm.step(BELT, servo, state, u, psi, v, n_steps=10)
    assert after.belt_speed[0] == 0.0
    expected = (u * math.cos(psi) - v * math.sin(psi)) * 10 * DT
    assert after.position[0] - state.position[0] == pytest.approx(expected, rel=1e-12)


def test_servo_on_a_biased_position_measurement_holds_the_true_car_off_by_the_bias():
    bias = 0.01
    state = tm.initial_state(BELT, SERVO, 3.0)
    for _ in range(500):
        state = tm.step(
            BELT, SERVO, state, 3.0, n_steps=10, position_measurement=state.position + bias
        )
    assert state.position[0] == pytest.approx(SERVO.setpoint - bias, abs=1e-6)


def test_integrator_removes_a_feedforward_speed_error():
    state = tm.initial_state(BELT, SERVO, 3.0)
    for _ in range(500):
        state = tm.step(BELT, SERVO, state, 3.0, n_steps=10, feedforward_speed=3.1)
    assert state.position[0] == pytest.approx(SERVO.setpoint, abs=1e-6)
    assert state.belt_speed[0] == pytest.approx(3.0, abs=1e-6)


# ---------------------------------------------------------------- belt limits


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    speeds=st.lists(st.floats(0.0, 9.0), min_size=2, max_size=12),
    headings=st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=12),
    kp=st.floats(0.1, 50.0),
    ki=st.one_of(st.just(0.0), st.floats(0.01, 200.0)),
    ks=st.floats(1.0, 1000.0),
    feedforward=st.booleans(),
)
def test_belt_never_runs_backwards_nor_above_top_speed(speeds, headings, kp, ki, ks, feedforward):
    # Random car speed profiles (held for 20 control periods each, jumps allowed, some
    # above the top speed), random headings, random gains up to k_s dt = 1.
    belt = tm.BeltParams(speed_loop_bandwidth=ks)
    servo = tm.PositionServoParams(proportional_gain=kp, integral_gain=ki, feedforward=feedforward)
    state = tm.initial_state(belt, servo, min(speeds[0], belt.top_speed))
    for i, u in enumerate(speeds):
        for _ in range(20):
            state = tm.step(belt, servo, state, u, headings[i % len(headings)], n_steps=10)
            assert 0.0 <= state.belt_speed[0] <= belt.top_speed
            assert 0.0 <= state.speed_command[0] <= belt.top_speed
            assert 0.0 <= state.drive_acceleration[0] <= belt.drive_acceleration_limit


FIELDS = ("position", "belt_speed", "integral", "speed_command", "drive_acceleration")


@pytest.mark.parametrize(
    "car_speed",
    [
        [3.0, 1.0],  # small changes: the linear one-period map
        [6.5, 0.0],  # drive saturates / drive off: plant step by plant step
    ],
)
def test_n_steps_equals_repeated_single_steps(car_speed):
    state = tm.initial_state(BELT, SERVO, [2.0, 3.0])
    for _ in range(30):
        a = tm.step(BELT, SERVO, state, car_speed, [0.1, -0.2], [0.05, 0.0], n_steps=10)
        b = state
        for _ in range(10):
            b = tm.step(BELT, SERVO, b, car_speed, [0.1, -0.2], [0.05, 0.0])
        for name in FIELDS:
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12)
        state = a


def test_batch_equals_single_envs_to_the_bit():
    # Four envs: speed up, slow down past friction (coasting), stop (belt to rest), turn.
    t = np.arange(3000) * DT
    profiles = np.stack(
        [
            np.clip(2.0 + 2.0 * (t - 0.5), 2.0, 4.0),
            np.clip(4.0 - 3.0 * (t - 0.2), 2.0, 4.0),
            np.where(t < 0.3, 1.0, 0.0),
            3.0 + 0.5 * np.sin(5.0 * t),
        ]
    )
    headings = np.stack([0.0 * t, 0.1 * np.sin(3 * t), 0.0 * t, 0.3 * np.cos(2 * t)])
    lateral = np.stack([0.0 * t, 0.02 * np.cos(3 * t), 0.0 * t, -0.05 + 0.0 * t])
    starts = profiles[:, 0]
    batch = tm.initial_state(BELT, SERVO, starts)
    singles = [tm.initial_state(BELT, SERVO, starts[i]) for i in range(4)]
    for k in range(0, t.size, 10):
        batch = tm.step(
            BELT, SERVO, batch, profiles[:, k], headings[:, k], lateral[:, k], n_steps=10
        )
        for i in range(4):
            singles[i] = tm.step(
                BELT, SERVO, singles[i], profiles[i, k], headings[i, k], lateral[i, k], n_steps=10
            )
    assert batch.belt_speed[2] == 0.0  # the stop path was exercised
    for name in FIELDS:
        stacked = np.concatenate([getattr(s, name) for s in singles])
        assert np.array_equal(getattr(batch, name), stacked), name


def test_where_takes_rows_from_other_state():
    a = tm.initial_state(BELT, SERVO, [1.0, 2.0, 3.0])
    b = tm.initial_state(BELT, SERVO, [4.0, 5.0, 6.0], position=0.3)
    merged = a.where([False, True, False], b)
    assert merged.belt_speed.tolist() == [1.0, 5.0, 3.0]
    assert merged.position.tolist() == [0.0, 0.3, 0.0]


def test_initial_state_without_feedforward_commands_the_car_speed():
    servo = tm.PositionServoParams(feedforward=False)
    state = tm.initial_state(BELT, servo, 3.0)
    after = tm.step(BELT, servo, state, 3.0, n_steps=100)
    assert after.belt_speed[0] == pytest.approx(3.0, abs=1e-12)
    assert after.position[0] == pytest.approx(0.0, abs=1e-12)


# --------------------------------------------------------------- pose, corners


def test_body_corners_of_unrotated_car_are_its_footprint():
    corners = fp.body_corners(BODY, [[0.2, -0.1, 0.0]])
    hl, hw = BODY.length / 2, BODY.width / 2
    expected = [
        [0.2 + hl, -0.1 + hw],
        [0.2 + hl, -0.1 - hw],
        [0.2 - hl, -0.1 - hw],
        [0.2 - hl, -0.1 + hw],
    ]
    np.testing.assert_allclose(corners[0], expected, atol=1e-15)


def test_body_corners_rotate_with_heading_about_the_cg():
    pose = np.array([[0.1, 0.2, 0.7]])
    corners = fp.body_corners(BODY, pose)[0]
    centred = corners - pose[0, :2]
    # Distances from the CG are the half-diagonal; the front edge points along psi.
    np.testing.assert_allclose(np.hypot(*centred.T), math.hypot(BODY.length, BODY.width) / 2)
    front_mid = (corners[0] + corners[1]) / 2 - pose[0, :2]
    np.testing.assert_allclose(
        front_mid, BODY.length / 2 * np.array([math.cos(0.7), math.sin(0.7)])
    )


def test_car_pose_stacks_treadmill_x_with_bicycle_y_and_heading():
    state = tm.initial_state(BELT, SERVO, [2.0, 3.0], position=[0.1, -0.2])
    pose = tm.car_pose(state, [0.05, -0.3], [0.01, 0.2])
    np.testing.assert_array_equal(pose, [[0.1, 0.05, 0.01], [-0.2, -0.3, 0.2]])


@pytest.mark.parametrize("heading", [0.0, 0.3, -0.5, 1.2, math.pi / 2])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_off_belt_fires_exactly_when_a_corner_crosses_the_side_edge(heading, side):
    # Largest corner |y| of a rotated rectangle: |y| + (l/2)|sin psi| + (w/2)|cos psi|.
    reach = BODY.length / 2 * abs(math.sin(heading)) + BODY.width / 2 * abs(math.cos(heading))
    y_edge = side * (BELT.half_width - reach)
    eps = 1e-9
    poses = np.array([[0.0, y_edge - side * eps, heading], [0.0, y_edge + side * eps, heading]])
    corners = fp.body_corners(BODY, poses)
    assert fp.off_belt(BELT, corners).tolist() == [False, True]
    margin = fp.edge_margin(BELT, corners)
    assert margin[0] == pytest.approx(eps, abs=1e-12)
    assert margin[1] == pytest.approx(-eps, abs=1e-12)


@pytest.mark.parametrize("heading", [0.0, 0.4])
@pytest.mark.parametrize("end", [1.0, -1.0])
def test_off_belt_fires_exactly_when_a_corner_crosses_an_end(heading, end):
    reach = BODY.length / 2 * abs(math.cos(heading)) + BODY.width / 2 * abs(math.sin(heading))
    x_edge = end * (BELT.half_length - reach)
    eps = 1e-9
    poses = np.array([[x_edge - end * eps, 0.0, heading], [x_edge + end * eps, 0.0, heading]])
    assert fp.off_belt(BELT, fp.body_corners(BODY, poses)).tolist() == [False, True]


def test_corner_on_the_edge_is_on_the_belt():
    corners = np.array([[[BELT.half_length, BELT.half_width], [0.0, 0.0]]])
    assert not fp.off_belt(BELT, corners)[0]
    assert fp.edge_margin(BELT, corners)[0] == 0.0


def test_car_that_drives_faster_than_the_belt_can_run_leaves_over_the_front():
    belt = tm.BeltParams(top_speed=3.0)
    state = tm.initial_state(belt, SERVO, 3.0)
    for _ in range(300):
        state = tm.step(belt, SERVO, state, 3.5, n_steps=10)
    pose = tm.car_pose(state, 0.0, 0.0)
    assert state.belt_speed[0] == 3.0
    assert state.position[0] > belt.half_length
    assert fp.off_belt(belt, fp.body_corners(BODY, pose))[0]


# --------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"length": 0.0}, "BeltParams.length"),
        ({"width": -1.0}, "BeltParams.width"),
        ({"top_speed": math.nan}, "BeltParams.top_speed"),
        ({"drive_acceleration_limit": 0.0}, "BeltParams.drive_acceleration_limit"),
        ({"friction_time_constant": math.inf}, "BeltParams.friction_time_constant"),
        ({"coulomb_deceleration": -0.1}, "BeltParams.coulomb_deceleration"),
        ({"plant_step": 0.0}, "BeltParams.plant_step"),
        ({"speed_loop_bandwidth": 1500.0}, "BeltParams.speed_loop_bandwidth"),
        ({"speed_loop_bandwidth": 0.2}, "BeltParams.speed_loop_bandwidth"),
    ],
)
def test_bad_belt_params_raise_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        tm.BeltParams(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"setpoint": math.inf}, "PositionServoParams.setpoint"),
        ({"proportional_gain": 0.0}, "PositionServoParams.proportional_gain"),
        ({"integral_gain": -1.0}, "PositionServoParams.integral_gain"),
        ({"feedforward": 1}, "PositionServoParams.feedforward"),
    ],
)
def test_bad_servo_params_raise_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        tm.PositionServoParams(**kwargs)


def test_bad_state_and_inputs_raise_value_error_naming_them():
    with pytest.raises(ValueError, match="car_speed"):
        tm.initial_state(BELT, SERVO, 7.0)
    with pytest.raises(ValueError, match=r"TreadmillState\.belt_speed"):
        tm.TreadmillState(np.zeros(2), np.zeros(3), np.zeros(2), np.zeros(2), np.zeros(2))
    state = tm.initial_state(BELT, SERVO, [1.0, 2.0])
    with pytest.raises(ValueError, match="n_steps"):
        tm.step(BELT, SERVO, state, 1.0, n_steps=0)
    with pytest.raises(ValueError, match="heading"):
        tm.step(BELT, SERVO, state, 1.0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="car_speed"):
        tm.step(BELT, SERVO, state, math.nan)
    with pytest.raises(ValueError, match="pose"):
        fp.body_corners(BODY, [0.0, 0.0, 0.0])


# ------------------------------------------- the compiled footprint margin
@pytest.mark.parametrize("n", [1, 3, 64, 1000])
@pytest.mark.parametrize("scale", [0.01, 1.0, 100.0])
def test_footprint_margin_of_one_pose_equals_edge_margin_of_its_corners_to_the_bit(n, scale):
    belt = tm.BeltParams()
    body = irs_gym.get_vehicle("irs2").body
    rng = np.random.default_rng(n)
    pose = rng.normal(size=(n, 3)) * scale
    pose[::5, 2] = rng.choice([0.0, np.pi, np.pi / 2, -np.pi / 2], size=pose[::5].shape[0])
    if n >= 3:  # a corner exactly on each edge
        pose[0] = [belt.half_length - 0.5 * body.length, 0.0, 0.0]
        pose[1] = [0.0, belt.half_width - 0.5 * body.width, 0.0]
    corners = fp.body_corners(body, pose)
    expected = fp.edge_margin(belt, corners)
    margins = [
        fp.footprint_margin(
            x, y, psi, 0.5 * body.length, 0.5 * body.width, belt.half_length, belt.half_width
        )
        for x, y, psi in pose.tolist()
    ]
    assert np.array(margins).tobytes() == expected.tobytes()
    np.testing.assert_array_equal(np.array(margins) < 0, fp.off_belt(belt, corners))
    # The corners themselves: the rotation of the footprint about the CG.
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    hl, hw = 0.5 * body.length, 0.5 * body.width
    np.testing.assert_allclose(
        corners[:, 0], np.stack([pose[:, 0] + c * hl - s * hw, pose[:, 1] + s * hl + c * hw], 1)
    )
