"""Replica protocols: exact branching, perturbation forces, Π/Σ, χ, Δt_a, resolution, bad input."""

import math
import warnings
from dataclasses import replace

import numpy as np
import polars as pl
import pytest
from conftest import TINY_FAULT

import granfault as gf
from granfault.errors import InvalidParameterError
from granfault.fault.scene import TOP
from granfault.replicas import protocol as R
from granfault.replicas.response import omega_af_eq41, omega_max, time_advance

#: The tiny fault, loaded near its threshold and driven fast: one complete slip, t_s ≈ 15.8 to
#: 25.8 (the seed is picked for that; the trajectory, and so the slip, depends on every bit).
SLIPPY = dict(TINY_FAULT, seed=7, prestretch=1.05, v_drive=0.05)


@pytest.fixture(scope="module")
def loaded():
    """The slippy tiny fault at t = 8, some time units before its first slip."""
    f = gf.Fault(**SLIPPY)
    f.run(until=8.0)
    return f


def _same_state(a, b):
    assert a.time == b.time and a.step == b.step
    assert np.array_equal(a.positions(grains_only=False), b.positions(grains_only=False))
    assert np.array_equal(a.velocities(grains_only=False), b.velocities(grains_only=False))
    assert np.array_equal(a.omegas(grains_only=False), b.omegas(grains_only=False))
    assert a.body(TOP).pos == b.body(TOP).pos


def test_unperturbed_replica_reproduces_its_original_bitwise(loaded):
    # branching itself is exact: a replica from the saved bytes, drive kept, follows the original
    original = loaded.clone()
    replica = R.branch_from_bytes(loaded.to_bytes(), loaded.params, loaded.preparation, stop_drive=False)
    original.run(until=loaded.time + 3.0)
    replica.run(until=loaded.time + 3.0)
    _same_state(original, replica)
    assert replica.law(TOP, "x").spring.velocity == loaded.params.v_drive
    # with the drive stopped, the protocol's reference replica is the original with V = 0
    direct = loaded.clone()
    direct.set_drive_velocity(0.0)
    direct.run(until=loaded.time + 2.0)
    ref = R.branch(loaded)
    gf.run_many([ref], until=loaded.time + 2.0, threads=2)
    _same_state(direct, ref)
    r = R.response(loaded, R.periodic("P-", alpha=0.01, omega=2 * math.pi, tau=2.0), threads=2)
    assert r["x_ref"] == direct.body(TOP).pos[0]
    assert abs(loaded.time - 8.0) < loaded.dt  # the source did not move


@pytest.mark.parametrize("kind", R.PERIODIC_KINDS)
def test_zero_amplitude_gives_exactly_zero_displacement(loaded, kind):
    r = R.response(loaded, R.periodic(kind, alpha=0.0, omega=3 * math.pi, tau=2.0))
    assert r["dx"] == 0.0 and r["x_pert"] == r["x_ref"]
    assert math.isnan(r["response"])
    # and a non-zero amplitude does move the plate, so the check above can fail
    r1 = R.response(loaded, R.periodic(kind, alpha=0.02, omega=3 * math.pi, tau=2.0))
    assert r1["dx"] != 0.0


def test_pulse_forces_are_the_reviews_perturbations(loaded):
    p0, area = loaded.params.pressure, loaded.params.area
    sigma = loaded.shear_stress()
    w, alpha = 2.0 * math.pi, 0.1
    for kind, axis, amp in [("P+", 2, -alpha * p0 * area), ("P-", 2, alpha * p0 * area),
                            ("sigma+", 0, alpha * sigma * area), ("sigma-", 0, -alpha * sigma * area)]:
        rep = R.branch(loaded)
        base = rep.body(TOP).external_force[axis] if axis == 2 else None
        R.periodic(kind, alpha=alpha, omega=w, tau=2.0).apply(rep)
        t0 = rep.time
        rep.steps(37)
        s = rep.time - t0
        ext = rep.body(TOP).external_force[axis]
        want = 0.5 * amp * (1 - math.cos(w * s))
        if axis == 2:
            assert ext - base == pytest.approx(want, rel=1e-9, abs=1e-9)
        else:  # spring force k(anchor − x) plus the pulse
            spring = rep.law(TOP, "x").spring
            assert ext - spring.k * (spring.anchor - rep.body(TOP).pos[0]) == pytest.approx(want, rel=1e-9)
    # the pressure drop is square: +α P0 A for δt = 0.1, then nothing
    rep = R.branch(loaded)
    base = rep.body(TOP).external_force[2]
    R.pressure_drop(0.03).apply(rep)
    rep.steps(5)
    assert rep.body(TOP).external_force[2] - base == pytest.approx(0.03 * p0 * area)
    rep.steps(20)
    assert rep.body(TOP).external_force[2] == base


def test_branch_laws_are_the_law_objects_and_bad_laws_raise(loaded):
    """The branch's native law edits give what editing the law objects gives, bit for bit."""
    rep, by_dict = loaded.clone(), loaded.clone()
    rep.set_drive_velocity(0.0)
    R.periodic("P-", alpha=0.01, omega=2 * math.pi, tau=2.0).apply(rep)
    law = by_dict.law(TOP, "x")
    s, t = law.spring, by_dict.time
    s = replace(s, anchor=s.anchor + s.velocity * (t - s.t_ref), t_ref=t, velocity=0.0)
    by_dict.set_law(TOP, "x", replace(law, spring=s))
    z = by_dict.law(TOP, "z")
    z = replace(z, pulses=(gf.Pulse(amplitude=0.01 * loaded.params.pressure * loaded.params.area, omega=2 * math.pi,
                                    t_start=t, duration=2.0),))
    by_dict.set_law(TOP, "z", z)
    assert rep.law(TOP, "x") == by_dict.law(TOP, "x") and rep.law(TOP, "z") == by_dict.law(TOP, "z")
    rep.steps(50)
    by_dict.steps(50)
    _same_state(rep, by_dict)
    # a fixed plate takes no pulse, a spring-less axis no drive velocity, a pulse must be finite
    with pytest.raises(InvalidParameterError, match="not free"):
        rep.add_pulse(0, "z", 1.0, t_start=rep.time, duration=1.0)
    with pytest.raises(InvalidParameterError, match="no drive spring"):
        rep.set_spring_velocity(TOP, "z", 0.1)
    for bad in [dict(duration=0.0), dict(duration=math.inf), dict(omega=math.nan)]:
        kw = dict(t_start=rep.time, duration=1.0) | bad
        with pytest.raises(InvalidParameterError, match="pulse"):
            rep.add_pulse(TOP, "z", 1.0, **kw)
    with pytest.raises(InvalidParameterError, match="pulse"):
        rep.add_pulse(TOP, "z", math.nan, t_start=rep.time, duration=1.0)
    with pytest.raises(InvalidParameterError, match="spring"):
        rep.set_spring_velocity(TOP, "x", math.inf)
    assert rep.law(TOP, "z") == by_dict.law(TOP, "z")  # refused edits leave the law as it was


@pytest.mark.parametrize("kind", R.PERIODIC_KINDS)
def test_linear_regime_response_independent_of_alpha(loaded, kind):
    """α → 0: Π (Σ) for α = 1e-3 and 2e-3 agree within 5 % (the stated tolerance); α = 0.5 is
    far outside the linear regime. (Where in between linearity ends depends on the state: at
    α = 2e-2 the response of this packing is within 1 % of linear for σ+ and 14 % off for P+,
    so no ordering is tested.)"""
    perts = [R.periodic(kind, alpha=a, omega=2 * math.pi, tau=2.0) for a in (1e-3, 2e-3)]
    rs = R.responses(loaded, perts, threads=2)
    pis = np.array([r["response"] for r in rs])
    assert np.all(np.abs([r["dx"] for r in rs]) > 1e-6)
    assert abs(pis[1] / pis[0] - 1) < 0.05, pis
    # far outside the linear regime (α = 0.5) the response is not proportional any more
    big = R.response(loaded, R.periodic(kind, alpha=0.5, omega=2 * math.pi, tau=2.0), threads=2)
    assert abs(big["response"] / pis[0] - 1) > 0.10


def test_under_resolved_frequencies_are_refused_with_the_number_of_steps(loaded):
    dt = loaded.dt
    bad = R.periodic("P+", alpha=0.01, omega=2 * math.pi / (4 * dt), tau=1.0)  # 4 steps per period
    with pytest.raises(InvalidParameterError, match=r"omega.*4 time steps"):
        R.response(loaded, bad)
    with pytest.warns(R.UnderResolvedWarning, match="15 time steps"):
        R.periodic("P+", alpha=0.01, omega=2 * math.pi / (15 * dt), tau=1.0).check_resolution(dt)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        R.periodic("P+", alpha=0.01, omega=2 * math.pi / (25 * dt), tau=1.0).check_resolution(dt)
    with pytest.raises(InvalidParameterError, match="tau"):
        R.periodic("P+", alpha=0.01, omega=1.0, tau=dt / 2).check_resolution(dt)


@pytest.mark.parametrize("kwargs, name", [
    (dict(kind="P+", alpha=-0.01, omega=1.0), "alpha"),
    (dict(kind="P+", alpha=0.01, omega=0.0), "omega"),
    (dict(kind="P+", alpha=0.01, omega=-2.0), "omega"),
    (dict(kind="P+", alpha=0.01, omega=float("nan")), "omega"),
    (dict(kind="P+", alpha=0.01, omega=1.0, tau=0.0), "tau"),
    (dict(kind="P+", alpha=0.01, omega=1.0, tau=-1.0), "tau"),
    (dict(kind="Q", alpha=0.01, omega=1.0), "kind"),
])
def test_bad_perturbations_raise_naming_the_parameter(kwargs, name):
    with pytest.raises(InvalidParameterError, match=f"`{name}`"):
        R.periodic(**kwargs)


def test_bad_drop_and_rest_inputs():
    with pytest.raises(InvalidParameterError, match="`alpha`"):
        R.pressure_drop(-0.1)
    with pytest.raises(InvalidParameterError, match="`tau`"):
        R.pressure_drop(0.1, duration=0.0)
    with pytest.raises(InvalidParameterError, match="`v_rest`"):
        R.RestCriterion(v_rest=0.0)


def test_susceptibility_is_zero_free_exact_and_positive(loaded):
    rs = R.susceptibilities(loaded, [0.0, 0.01], threads=2)
    zero, one = rs
    assert zero["rms_dr"] == 0.0 and math.isnan(zero["chi"]) and zero["plate_dx"] == 0.0
    assert one["at_rest"] and one["rms_dr"] > 0 and one["chi"] == pytest.approx(one["rms_dr"] / 0.01)
    assert 0 < one["t_rest"] < R.RestCriterion().max_time
    # Eq. 2.1 on a hand-made displacement: every grain moved by (3, 4, 0) α P0 → χ = 5
    r0 = np.zeros((10, 3))
    ra = r0 + np.array([3.0, 4.0, 0.0]) * 0.02 * 2.0
    assert R.chi_from_positions(ra, r0, alpha=0.02, pressure=2.0) == pytest.approx(5.0)


def test_time_advance_definition_on_a_synthetic_table():
    leads = [1.0, 2.0, 4.0, 8.0, 16.0]
    rows = []
    for w, dx in [(1.0, [3, 3, 1, 0, 0]), (2.0, [3, 3, 3, 3, 0.5]), (3.0, [0, 0, 0, 0, 0]), (4.0, [3] * 5)]:
        rows += [dict(kind="P+", alpha=0.01, omega=w, tau=10.0, t_obs=0.0, lead=L, dx=float(d), slip_size=10.0)
                 for L, d in zip(leads, dx)]
    adv = time_advance(pl.DataFrame(rows))  # threshold 0.2 × 10 = 2
    got = dict(zip(adv["omega"], adv["dt_a"]))
    assert got[1.0] == pytest.approx(2.0 + (3 - 2) / (3 - 1) * 2.0)  # interpolated between leads 2 and 4
    assert got[2.0] == pytest.approx(8.0 + (3 - 2) / (3 - 0.5) * 8.0)
    assert got[3.0] == 0.0
    assert got[4.0] == 16.0 and adv.filter(pl.col("omega") == 4.0)["censored"][0]
    assert omega_max(adv.filter(pl.col("omega") < 4))["omega_max"][0] == 2.0
    with pytest.raises(InvalidParameterError, match="fraction"):
        time_advance(pl.DataFrame(rows), fraction=0.0)


def test_eq41_values_and_scaling():
    w = omega_af_eq41(width=10, kn=2000)
    assert w / math.pi == pytest.approx(math.sqrt(2000 / (6 * 6 / math.pi)) / 10, rel=1e-12)
    assert 1.25 < w / math.pi < 1.5  # the review quotes 1.4π–1.5π (ρ is a choice)
    assert omega_af_eq41(width=5, kn=8000) == pytest.approx(4 * w)
    with pytest.raises(InvalidParameterError, match="width"):
        omega_af_eq41(width=0, kn=2000)
