"""Theory of §3b–c (review Eqs. 3.9–3.11) and the soft-contact lift-off threshold."""

import math

import numpy as np
import pytest

import granfault as gf
from granfault.vibration import theory


def test_f1_is_where_the_peak_acceleration_reaches_g():
    for a, g in ((0.05, 1.0), (0.3, 9.81)):
        f1 = theory.f1_detachment(a, g)
        assert 2 * math.pi * f1 == pytest.approx(math.sqrt(g / a), rel=1e-14)  # Eq. 3.11
        assert theory.gamma(a, f1, g) == pytest.approx(1.0, rel=1e-14)


def test_capozza_f1_solves_the_detachment_balance():
    # Eq. 3.9 is the positive root of  M A ω² = F_N + M_p η A ω  (inertia = load + damping)
    fn, m, mp, a, eta = 25.0, 107.0, 82.0, 0.1, 0.7
    w = 2 * math.pi * theory.capozza_f1(normal_force=fn, mass_total=m, mass_layer=mp, amplitude=a, damping=eta)
    assert m * a * w**2 == pytest.approx(fn + mp * eta * a * w, rel=1e-12)
    # no damping: F_N = M g gives back Eq. 3.11
    f1 = theory.capozza_f1(normal_force=m * 2.0, mass_total=m, mass_layer=mp, amplitude=a)
    assert f1 == pytest.approx(theory.f1_detachment(a, 2.0), rel=1e-14)
    # damping raises f1
    assert w / (2 * math.pi) > theory.capozza_f1(normal_force=fn, mass_total=m, mass_layer=mp, amplitude=a)


def test_capozza_f2_over_f1_is_sqrt_2pi_without_damping():
    kw = dict(normal_force=25.0, mass_total=107.0, amplitude=0.1)
    f1 = theory.capozza_f1(mass_layer=82.0, **kw)
    assert theory.capozza_f2(**kw) / f1 == pytest.approx(math.sqrt(2 * math.pi), rel=1e-14)
    assert theory.capozza_f2(angular=False, **kw) == pytest.approx(math.sqrt(2 * math.pi * 25 / 10.7))


def test_liftoff_threshold_soft_contact():
    # rigid limit: Γ_c → 1 as k_n → ∞
    assert theory.liftoff_gamma(1.0, kn=1e12) == pytest.approx(1.0, abs=1e-5)
    # k_n = 2000, e = 0.8, f = 1: |1 − ω²/ω₀² + iγω/ω₀²| by hand
    w, w0sq = 2 * math.pi, 2000.0
    le = math.log(0.8)
    gam = -2 * le * math.sqrt(w0sq) / math.sqrt(math.pi**2 + le**2)
    assert gam == pytest.approx(6.337043498524384, rel=1e-12)  # the engine's grain–body γ_n for m_eff = 1
    expect = math.hypot(1 - w * w / w0sq, gam * w / w0sq)
    assert theory.liftoff_gamma(1.0) == pytest.approx(expect, rel=1e-14)
    assert 0.97 < expect < 0.99


def test_fit_f2_dissipation_recovers_a_line():
    e = np.array([0.5, 0.7, 0.8, 0.9])
    y = 1.5 + 2.5 / (1 - e**2)
    fit = theory.fit_f2_dissipation(e, y)
    assert fit["slope"] == pytest.approx(2.5, rel=1e-10) and fit["intercept"] == pytest.approx(1.5, rel=1e-10)
    assert fit["r2"] == pytest.approx(1.0)
    assert np.allclose(theory.f2_over_f1_dissipation(e, 2.5, 1.5), y)


@pytest.mark.parametrize("call, name", [
    (lambda: theory.f1_detachment(-0.1, 1.0), "amplitude"),
    (lambda: theory.f1_detachment(0.1, -1.0), "gravity"),
    (lambda: theory.gamma(0.1, 0.0, 1.0), "frequency"),
    (lambda: theory.dissipation_factor([0.5, 1.0]), "restitution"),
    (lambda: theory.capozza_f1(normal_force=1, mass_total=1, mass_layer=2, amplitude=0.1), "mass_layer"),
])
def test_theory_refuses_bad_input(call, name):
    with pytest.raises(gf.InvalidParameterError, match=name):
        call()
