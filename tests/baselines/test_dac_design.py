import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.signal

import irs_gym
from baselines.dac_design import (
    DesignModel,
    SampledModel,
    design_dac,
    design_from_model,
    vehicle_model,
)
from baselines.errors import (
    CausalityError,
    CommonFactorError,
    ModelFollowingError,
    UnstableCancellationError,
    UnstableClosedLoopError,
)
from baselines.polynomial import degree
from irs_gym.dynamics import plant_transfer_function
from irs_gym.dynamics.reference import reference_transfer_function
from irs_gym.validation import ParameterError

IRS2 = irs_gym.get_vehicle("irs2")
W = np.array([0.0, 0.3, 3.14, 12.0, 40.0, 120.0])  # [rad/s]


@pytest.fixture(scope="module")
def design():
    return design_dac(IRS2, 3.0, 0.01)


def _fr(polys, w=W):
    num, den = polys
    return np.polyval(num, 1j * w) / np.polyval(den, 1j * w)


def _tf_fr(tf, w=W):
    return np.array([complex(tf(1j * x)) for x in w])


def test_design_models_are_the_chain_and_reference_transfer_functions(design):
    np.testing.assert_allclose(
        _fr(design.plant_rear), _tf_fr(plant_transfer_function(IRS2, 3.0, "rear"))
    )
    np.testing.assert_allclose(
        _fr(design.plant_front), _tf_fr(plant_transfer_function(IRS2, 3.0, "front"))
    )
    np.testing.assert_allclose(
        _fr(design.reference), _tf_fr(reference_transfer_function(IRS2, 3.0))
    )


def test_zero_split_cancels_the_bicycle_zero_and_keeps_the_pade_zero(design):
    bicycle_zero = irs_gym.BicycleModel(IRS2, 3.0).zero("rear")
    np.testing.assert_allclose(np.roots(design.b_plus), [bicycle_zero])
    np.testing.assert_allclose(np.roots(design.b_minus), [2.0 / IRS2.delay])


def test_degrees_satisfy_the_causality_conditions(design):
    # Plant: deg A = 5 (servo 2, bicycle 2, Pade 1), deg B = 2; minimal deg A0 = 2*5 - 5 - 1 - 1.
    assert degree(design.plant_rear[1]) == 5
    assert degree(design.a0) == 3
    assert degree(design.s) == 4
    assert degree(design.r) == 4
    assert degree(design.t) <= degree(design.r)
    assert degree(design.compensator[0]) <= degree(design.compensator[1])


def test_closed_loop_follows_the_reference_model_exactly(design):
    # u = (T/R) f - (S/R) y + C f with y = G_r u + G_f f  =>  y / f = G_m.
    gr, gf, gm = _fr(design.plant_rear), _fr(design.plant_front), _fr(design.reference)
    t_r = _fr((design.t, design.r))
    s_r = _fr((design.s, design.r))
    c = _fr(design.compensator)
    closed = (gr * (t_r + c) + gf) / (1.0 + gr * s_r)
    np.testing.assert_allclose(closed, gm, rtol=1e-8)


def test_feedforward_forms_agree(design):
    # F = T/R + C = (G_m - G_f)/G_r + G_m S/R, and F1 = (G_m - G_f)/G_r.
    gr, gf, gm = _fr(design.plant_rear), _fr(design.plant_front), _fr(design.reference)
    s_r = _fr((design.s, design.r))
    np.testing.assert_allclose(_fr(design.feedforward), (gm - gf) / gr + gm * s_r, rtol=1e-8)
    np.testing.assert_allclose(_fr(design.model_feedforward), (gm - gf) / gr, rtol=1e-8)
    np.testing.assert_allclose(_fr(design.compensator), -gf / gr, rtol=1e-8)


def test_compensator_is_stable_and_its_poles_are_the_rear_zero_and_front_servo(design):
    poles = np.sort_complex(np.roots(design.compensator[1]))
    front = IRS2.front_steer
    wn, zeta = front.natural_frequency, front.damping
    expected = np.sort_complex(
        np.array(
            [
                irs_gym.BicycleModel(IRS2, 3.0).zero("rear"),
                wn * (-zeta + 1j * math.sqrt(1 - zeta**2)),
                wn * (-zeta - 1j * math.sqrt(1 - zeta**2)),
            ]
        )
    )
    np.testing.assert_allclose(poles, expected, rtol=1e-8)


def test_closed_loop_poles_are_b_plus_a0_and_the_model_poles(design):
    # A R + B S = B+ A0 A_m, checked as a polynomial identity at points on the roots' scale.
    b, a = design.plant_rear
    closed = np.polyadd(np.convolve(a, design.r), np.convolve(b, design.s))
    for s in (0.5j, 10.0 + 5.0j, 60.0j, -30.0 + 80.0j):
        product = np.prod(s - design.closed_loop_poles)
        assert np.polyval(closed, s) == pytest.approx(product, rel=1e-8)
    expected = np.concatenate([np.roots(design.b_plus), np.roots(design.a0), np.roots(design.am)])
    np.testing.assert_allclose(
        np.sort_complex(design.closed_loop_poles), np.sort_complex(expected), rtol=1e-9
    )
    assert np.all(design.closed_loop_poles.real < 0)
    assert np.all(np.abs(design.discrete_closed_loop_poles) < 1.0)


def test_discrete_filters_keep_the_continuous_dc_gains(design):
    ff = design.feedforward_filter.frequency_response([0.0])[0, 0, 0]
    fb = design.feedback_filter.frequency_response([0.0])[0, 0, 0]
    assert ff.real == pytest.approx(_fr(design.model_feedforward, np.zeros(1))[0].real, rel=1e-9)
    assert fb.real == pytest.approx(design.feedback_dc_gain, rel=1e-9)
    rst = design.rst_controller.frequency_response([0.0])[0, 0]
    assert rst[1].real == pytest.approx(-design.feedback_dc_gain, rel=1e-9)


def test_sampled_reference_model_matches_the_env_reference_model(design):
    from irs_gym.dynamics.reference import ReferenceModel

    ref = ReferenceModel(IRS2, 3.0)
    model = design.reference_model
    x, hist = np.zeros(model.phi.shape[0]), np.zeros(model.history)
    f = 0.3 * np.sin(np.arange(300) * 0.05)
    for fk in f:
        ours = model.output @ x
        assert ours == pytest.approx(float(ref.yaw_rate[0]), abs=1e-12)
        stacked = np.concatenate([[fk], hist])
        x = model.phi @ x + model.gamma @ stacked
        hist = stacked[: model.history]
        ref.step(np.array([fk]))


def test_feedback_dc_gain_is_negative_feedback_at_the_default_observer(design):
    assert design.rear_dc_gain < 0
    assert design.feedback_dc_gain == pytest.approx(-0.0920, abs=5e-4)


def test_no_actuator_design_uses_dc_gains_in_plant_and_reference():
    d = design_dac(IRS2, 3.0, 0.01, actuator=False)
    assert degree(d.plant_rear[1]) == 3  # bicycle 2 + Pade 1
    assert degree(d.reference[1]) == 3
    rear = IRS2.rear_steer
    dc = irs_gym.BicycleModel(IRS2, 3.0).steady_state_yaw_gain("rear") * rear.gain
    assert d.rear_dc_gain == pytest.approx(dc)


# ------------------------------------------------------------------ infeasible


def test_rear_servo_pole_on_the_bicycle_zero_is_a_common_factor():
    zero = -irs_gym.BicycleModel(IRS2, 3.0).zero("rear")
    rear = dataclasses.replace(IRS2.rear_steer, natural_frequency=zero, damping=1.0)
    with pytest.raises(CommonFactorError, match="share"):
        design_dac(IRS2.replace(rear_steer=rear), 3.0, 0.01)


def test_too_few_observer_poles_is_non_causal():
    with pytest.raises(CausalityError, match="deg A0"):
        design_dac(IRS2, 3.0, 0.01, observer_poles=[-20.0, -20.0])


@pytest.mark.parametrize(
    ("option", "value", "match"),
    [
        ("min_damping", math.nan, r"min_damping must be in \[0, 1\]"),
        ("min_damping", "0.5", "min_damping must be a real number"),
        ("common_factor_rtol", -1.0, r"common_factor_rtol must be in \[0, 1\]"),
        ("common_factor_rtol", None, "common_factor_rtol must be a real number"),
        ("observer_poles", "abc", "observer_poles must be a 1-D array of finite roots"),
    ],
)
def test_bad_design_options_are_named(option, value, match):
    with pytest.raises(ParameterError, match=match):
        design_dac(IRS2, 3.0, 0.01, **{option: value})


def test_unstable_observer_is_refused():
    with pytest.raises(UnstableClosedLoopError, match="observer"):
        design_dac(IRS2, 3.0, 0.01, observer_poles=[-20.0, -20.0, 5.0])


def test_too_long_a_control_period_gives_an_unstable_sampled_loop():
    with pytest.raises(UnstableClosedLoopError, match="sampled"):
        design_dac(IRS2, 3.0, 0.08, observer_bandwidth=160.0)


def test_reference_without_the_rear_path_zero_is_infeasible():
    model = vehicle_model(IRS2, 3.0)
    num, den = model.rear
    # A non-minimum-phase rear zero at 5 rad/s that the reference does not have.
    bad = DesignModel(np.convolve(num, [-0.2, 1.0]), model.front, model.reference, model.delay)
    bad = dataclasses.replace(bad, rear=(np.convolve(num, [-0.2, 1.0]), den))
    with pytest.raises(ModelFollowingError):
        design_from_model(bad, 0.01)


def test_compensator_cancelling_an_unstable_zero_is_refused():
    model = vehicle_model(IRS2, 3.0)
    nmp = [-0.2, 1.0]  # zero at +5 rad/s in the rear path and the reference, not the front path
    bad = DesignModel(
        rear=(np.convolve(model.rear[0], nmp), model.rear[1]),
        front=model.front,
        reference=(np.convolve(model.reference[0], nmp), model.reference[1]),
        delay=model.delay,
    )
    with pytest.raises(UnstableCancellationError, match="compensator"):
        design_from_model(bad, 0.01)


def test_control_period_must_be_whole_plant_steps():
    with pytest.raises(ValueError, match="plant steps"):
        design_dac(IRS2, 3.0, 0.0105)


@pytest.mark.parametrize("speed", [1.5, 2.5, 3.5, 5.0])
def test_default_design_is_a_stable_controller_across_the_bank_speeds(speed):
    # The scheduled DAC runs every member open loop on (f, y): R must be stable.
    d = design_dac(IRS2, speed, 0.01)
    assert np.all(np.roots(d.r).real < 0)
    for lti in (d.feedforward_filter, d.feedback_filter, d.rst_controller):
        assert np.all(np.abs(np.linalg.eigvals(lti.a)) < 1.0)


# ------------------------------------------------- a DAC solved by hand


def _hand_model():
    # Rear  G_r = 2 (s + 4) / ((s + 1)(s + 2)),  front G_f = 3 (s + 5) / ((s + 1)(s + 2)),
    # model G_m = 4 / (s + 2)^2, no delay.
    a = np.array([1.0, 3.0, 2.0])
    return DesignModel(
        rear=(np.array([2.0, 8.0]), a),
        front=(np.array([3.0, 15.0]), a),
        reference=(np.array([4.0]), np.array([1.0, 4.0, 4.0])),
        delay=0.0,
    )


def test_rst_polynomials_are_the_hand_solved_diophantine_solution():
    # B+ = s + 4 (cancelled), B- = 2, B_m' = 2. Causality: deg A0 >= 2*2 - 2 - 1 - 1 = 0, so
    # A0 = 1 and the Diophantine equation A R' + B- S = A0 A_m reads
    #   (s^2 + 3 s + 2) r0 + 2 (s1 s + s0) = s^2 + 4 s + 4
    # => r0 = 1 (s^2), 3 + 2 s1 = 4 (s^1), 2 + 2 s0 = 4 (s^0): R' = 1, S = s/2 + 1,
    # R = B+ R' = s + 4, T = A0 B_m' = 2; the compensator C = -G_f / G_r = -1.5 (s + 5) / (s + 4).
    d = design_from_model(_hand_model(), 0.01)
    np.testing.assert_allclose(d.a0, [1.0])
    np.testing.assert_allclose(d.b_plus, [1.0, 4.0])
    np.testing.assert_allclose(d.b_minus, [2.0])
    np.testing.assert_allclose(d.mrc.r_prime, [1.0], atol=1e-12)
    np.testing.assert_allclose(d.s, [0.5, 1.0], rtol=1e-12)
    np.testing.assert_allclose(d.r, [1.0, 4.0], rtol=1e-12)
    np.testing.assert_allclose(d.t, [2.0], rtol=1e-12)
    num, den = d.compensator
    np.testing.assert_allclose(num / den[0], [-1.5, -7.5], rtol=1e-12)
    np.testing.assert_allclose(den / den[0], [1.0, 4.0], rtol=1e-12)
    assert d.feedback_dc_gain == pytest.approx(1.0 / 4.0)


def test_rst_controller_is_the_tustin_equivalent_of_the_hand_solved_law():
    # u = (T/R + C) f - (S/R) y; Tustin by scipy's bilinear transform at h = 10 ms.
    h = 0.01
    d = design_from_model(_hand_model(), h)
    tr = scipy.signal.bilinear([2.0], [1.0, 4.0], fs=1 / h)
    sr = scipy.signal.bilinear([0.5, 1.0], [1.0, 4.0], fs=1 / h)
    cc = scipy.signal.bilinear([-1.5, -7.5], [1.0, 4.0], fs=1 / h)
    w = np.array([0.1, 1.0, 10.0, 100.0])
    fr = d.rst_controller.frequency_response(w)[:, 0, :]
    _, f_tr = scipy.signal.freqz(*tr, worN=w * h)
    _, f_sr = scipy.signal.freqz(*sr, worN=w * h)
    _, f_cc = scipy.signal.freqz(*cc, worN=w * h)
    np.testing.assert_allclose(fr[:, 0], f_tr + f_cc, rtol=1e-10)
    np.testing.assert_allclose(fr[:, 1], -f_sr, rtol=1e-10)


def test_sampled_model_frequency_response_matches_python_control_zoh():
    # A delay of one control period: H(z) = z^-1 c2d(G, zoh)(z).
    g = control.tf([2.0, 8.0], [1.0, 3.0, 2.0])
    model = SampledModel.from_transfer_function([2.0, 8.0], [1.0, 3.0, 2.0], 0.01, 0.001, 10)
    gd = control.c2d(control.ss(g), 0.01, "zoh")
    w = np.array([0.1, 1.0, 10.0, 200.0])
    z = np.exp(1j * w * 0.01)
    expected = np.array([complex(gd(x)) for x in z]) / z
    np.testing.assert_allclose(model.frequency_response(w, 0.01), expected, rtol=1e-9)
