"""Torsional pendulum: the paper's 0.0730 kg m^2 and fits of clean and noisy records."""

import numpy as np
import pytest

from irs_gym.analysis.pendulum import fit_damped_oscillation, identify_pendulum, pendulum_inertia
from irs_gym.validation import ParameterError

# The paper's pendulum test: decay 0.051 1/s, frequency 0.965 rad/s -> 0.0730 kg m^2.
PAPER_DECAY, PAPER_FREQUENCY, PAPER_INERTIA = 0.051, 0.965, 0.0730
PAPER_SPRING = PAPER_INERTIA * (PAPER_DECAY**2 + PAPER_FREQUENCY**2)


# ----------------------------------------------------------------- pendulum
def test_pendulum_reproduces_the_papers_0_0730_kg_m2():
    assert pytest.approx(0.068169298, rel=1e-8) == PAPER_SPRING
    assert pendulum_inertia(PAPER_SPRING, PAPER_DECAY, PAPER_FREQUENCY) == pytest.approx(
        PAPER_INERTIA, rel=1e-12
    )
    assert round(pendulum_inertia(PAPER_SPRING, PAPER_DECAY, PAPER_FREQUENCY), 4) == 0.0730


def test_pendulum_inertia_roots_are_those_of_the_characteristic_equation():
    iz = pendulum_inertia(PAPER_SPRING, PAPER_DECAY, PAPER_FREQUENCY)
    c = 2 * PAPER_DECAY * iz
    roots = np.sort_complex(np.roots([iz, c, PAPER_SPRING]))
    np.testing.assert_allclose(
        roots, [-PAPER_DECAY - 1j * PAPER_FREQUENCY, -PAPER_DECAY + 1j * PAPER_FREQUENCY]
    )


def test_pendulum_inertia_rejects_a_nonpositive_spring():
    with pytest.raises(ParameterError, match="spring_constant"):
        pendulum_inertia(0.0, 0.05, 1.0)


def _pendulum_record(noise: float, seed: int = 0):
    t = np.arange(0.0, 60.0, 0.01)
    x = 0.3 * np.exp(-PAPER_DECAY * t) * np.cos(PAPER_FREQUENCY * t + 0.4) + 0.01
    return t, x + np.random.default_rng(seed).normal(0.0, noise, t.size)


def test_damped_oscillation_fit_is_exact_on_a_clean_record():
    t, x = _pendulum_record(noise=0.0)
    fit = fit_damped_oscillation(t, x)
    assert fit.decay_rate == pytest.approx(PAPER_DECAY, rel=1e-8)
    assert fit.frequency == pytest.approx(PAPER_FREQUENCY, rel=1e-10)
    assert fit.amplitude == pytest.approx(0.3, rel=1e-8)
    assert fit.phase == pytest.approx(0.4, abs=1e-8)
    assert fit.offset == pytest.approx(0.01, abs=1e-10)
    np.testing.assert_allclose(fit.evaluate(t), x, atol=1e-9)


def test_pendulum_identification_from_a_noisy_record_recovers_0_0730():
    t, x = _pendulum_record(noise=0.005)  # 1.7 % of the initial amplitude
    ident = identify_pendulum(t, x, PAPER_SPRING)
    fit = ident.oscillation
    assert fit.decay_rate == pytest.approx(PAPER_DECAY, rel=0.02)
    assert fit.frequency == pytest.approx(PAPER_FREQUENCY, rel=1e-3)
    assert ident.inertia == pytest.approx(PAPER_INERTIA, rel=2e-3)
    assert abs(ident.inertia - PAPER_INERTIA) < 5 * ident.inertia_std
    assert ident.damping == pytest.approx(2 * PAPER_DECAY * PAPER_INERTIA, rel=0.03)


def test_pendulum_fixture_inertia_is_subtracted():
    t, x = _pendulum_record(noise=0.0)
    assert identify_pendulum(t, x, PAPER_SPRING, fixture_inertia=0.003).inertia == (
        pytest.approx(PAPER_INERTIA - 0.003, rel=1e-7)
    )
