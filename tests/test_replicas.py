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


# -- issue 24: the review's protocol, linearity, statistics, backbone χ ----------------------
from granfault.replicas import response as A  # noqa: E402
from granfault.replicas import scan as S  # noqa: E402


def test_alpha_zero_gives_exactly_zero_dx_for_every_kind_and_tau_reading(loaded):
    perts = [R.periodic(k, alpha=0.0, omega=2 * math.pi, tau=tau) for k in R.PERIODIC_KINDS
             for tau in (S.resolve_tau("10/omega_af", 4.0), S.resolve_tau("1/omega_af", 4.0))]
    for r in R.responses(loaded, perts, threads=2):
        assert r["dx"] == 0.0 and r["x_pert"] == r["x_ref"] and math.isnan(r["response"])


def test_default_t_obs_zero_reads_dx_at_t_plus_tau(loaded):
    p = R.periodic("P-", alpha=0.05, omega=2 * math.pi, tau=1.5)
    r = R.response(loaded, p, threads=2)  # the default: the review's x_α(t + τ) − x_0(t + τ)
    assert r["t_obs"] == 0.0
    ref, pert = R.branch(loaded), R.branch(loaded)
    p.apply(pert, sigma=ref.shear_stress())
    gf.run_many([ref, pert], until=loaded.time + 1.5, threads=1)
    assert abs(ref.time - (loaded.time + 1.5)) < loaded.dt
    assert r["x_ref"] == R.plate_x(ref) and r["x_pert"] == R.plate_x(pert)
    assert r["dx"] == R.plate_x(pert) - R.plate_x(ref) != 0.0
    later = R.response(loaded, p, t_obs=2.0, threads=2)  # a later reading is a different number
    assert later["x_ref"] != r["x_ref"]
    assert S.ResponseGrid(omegas=(1.0,)).t_obs == 0.0


def _lin_table(pi_at_alpha):
    rows = []
    for kind in ("P+", "P-"):
        for w in (1.0, 2.0):
            for lead in (1.0, 2.0, 4.0):
                for a, pi in pi_at_alpha.items():
                    val = pi * (1 + 0.01 * lead) if not (kind == "P-" and w == 2.0) or a < 0.05 else 3 * pi
                    rows.append({"seed": 1, "slip": 0, "kind": kind, "omega": w, "tau": 10.0, "t_obs": 0.0,
                                 "lead": lead, "alpha": a, "response": val})
    return pl.DataFrame(rows)


def test_linearity_check_flags_a_nonlinear_alpha():
    # P− at ω = 2 triples Π at α = 0.05: that α must be flagged, and the selection stop at 0.02
    df = _lin_table({0.005: 1.0, 0.01: 1.05, 0.02: 0.9, 0.05: 1.1})
    lin = A.linearity_table(df, tol=0.2)
    bad = lin.filter(~pl.col("linear"))
    assert bad.select(["kind", "omega", "alpha"]).rows() == [("P-", 2.0, 0.05)]
    assert bad["median_dev"][0] == pytest.approx(3.3 / 1.02 - 1)  # median over leads 1, 2, 4
    sel = {r["kind"]: r for r in A.linear_alphas(lin).iter_rows(named=True)}
    assert sel["P+"]["alpha_linear"] == 0.05 and sel["P+"]["nonlinear_at"] is None
    assert sel["P-"]["alpha_linear"] == 0.02 and sel["P-"]["nonlinear_at"] == [round(2.0 / math.pi, 4)]
    kept = A.select_linear(df.with_columns(pl.lit(0.0).alias("dx")), A.linear_alphas(lin))
    assert set(kept.filter(pl.col("kind") == "P-")["alpha"]) == {0.02}
    # a 25 % deviation is flagged at tol = 0.2 and passes at tol = 0.3: the threshold acts
    df2 = _lin_table({0.005: 1.0, 0.01: 1.25})
    assert not A.linearity_table(df2, tol=0.2).filter(pl.col("alpha") == 0.01)["linear"].any()
    assert A.linearity_table(df2, tol=0.3).filter(pl.col("alpha") == 0.01)["linear"].all()


def test_linearity_of_the_real_response_at_small_alpha(loaded):
    # far from a slip, α = 0.005 and 0.01 give the same Π within 20 % on the tiny fault; α = 0.5 does not
    perts = [R.periodic("P+", alpha=a, omega=2 * math.pi, tau=1.0) for a in (0.005, 0.01, 0.5)]
    rs = R.responses(loaded, perts, threads=2)
    df = pl.DataFrame([{**{k: r[k] for k in ("kind", "omega", "tau", "t_obs", "alpha", "response")}, "seed": 7,
                        "slip": 0, "lead": 1.0} for r in rs])
    lin = {r["alpha"]: r["linear"] for r in A.linearity_table(df).iter_rows(named=True)}
    assert lin[0.01] and not lin[0.5]


def _adv_rows(means, sems_from):
    rows = []
    for s, shift in enumerate(sems_from):
        for w, m in means.items():
            rows.append({"seed": 1 + s % 2, "slip": s, "kind": "P+", "alpha": 0.01, "omega": w, "tau": 10.0,
                         "t_obs": 0.0, "dt_a": m + shift, "censored": False})
    return pl.DataFrame(rows)


def test_peak_needs_twice_the_combined_error_above_both_neighbours():
    shifts = [-1.0, 0.0, 1.0, 0.5, -0.5]  # the same scatter at every ω: sem = std(shifts)/sqrt(5)
    sem = float(np.std(shifts, ddof=1) / math.sqrt(5))
    err = math.sqrt(2) * sem
    means = {1.0: 10.0, 2.0: 10.0 + 2.5 * err, 3.0: 10.0, 4.0: 10.0 + 1.5 * err, 5.0: 10.0, 6.0: 20.0}
    st = A.advance_stats(_adv_rows(means, shifts))
    assert st["n"].to_list() == [5] * 6 and np.allclose(st["sem"], sem)
    pk = A.peaks(st)
    assert pk.filter(pl.col("is_peak"))["omega"].to_list() == [2.0]  # 2.5σ counts, 1.5σ does not, edges never
    assert pk.filter(pl.col("omega") == 2.0)["margin"][0] == pytest.approx(2.5)
    # one slip: no error, no peak
    assert not A.peaks(A.advance_stats(_adv_rows(means, [0.0])))["is_peak"].any()


def test_advance_by_slip_uses_each_slips_size():
    rows = []
    for slip, size in ((0, 10.0), (1, 5.0)):
        for lead, dx in ((1.0, 3.0), (2.0, 1.5), (4.0, 0.5)):
            rows.append({"seed": 1, "slip": slip, "t_s": 100.0 * (slip + 1), "slip_size": size, "kind": "P-",
                         "alpha": 0.01, "omega": 1.0, "tau": 10.0, "t_obs": 0.0, "lead": lead, "dx": dx})
    adv = A.advance_by_slip(pl.DataFrame(rows))
    # threshold 2.0 (slip 0): between leads 1 (3.0) and 2 (1.5) → 1 + 1/1.5; threshold 1.0 (slip 1): 2 + 2 · 0.5/1
    assert adv["dt_a"].to_list() == pytest.approx([1 + 1 / 1.5, 3.0])
    st = A.advance_stats(adv)
    assert st["mean"][0] == pytest.approx((1 + 1 / 1.5 + 3.0) / 2)


def test_omega_grid_and_tau_readings():
    waf = 1.4 * math.pi
    g = S.omega_grid(waf)
    assert len(g) >= 15 and sum(0.5 * waf <= w <= 2 * waf for w in g) >= 6
    assert g[0] == pytest.approx(0.2 * math.pi) and g[-1] == pytest.approx(20 * math.pi)
    assert list(g) == sorted(g) and len(set(g)) == len(g)
    assert S.resolve_tau("10") == 10.0 and S.resolve_tau(10) == 10.0
    assert S.resolve_tau("10/omega_af", waf) == pytest.approx(10 / waf)
    assert S.resolve_tau("1/omega_af", waf) == pytest.approx(1 / waf)
    with pytest.raises(InvalidParameterError, match="`tau`"):
        S.resolve_tau("1/omega_af")
    with pytest.raises(InvalidParameterError, match="`omega_af`"):
        S.omega_grid(20 * math.pi)


def test_rattlers_are_grains_without_enough_backbone_contacts(loaded):
    f = loaded.clone()
    ratt = R.rattlers(f)
    n = len(f.positions())
    assert ratt.shape == (n,) and ratt.dtype == bool
    c = f.contacts()
    cnt = np.bincount(np.concatenate([c["i"].to_numpy(), c["j"].to_numpy()]), minlength=f.n_spheres)[:n]
    assert ratt[cnt < R.MIN_CONTACTS].all()  # too few contacts at all: always a rattler
    assert not R.rattlers(f, min_contacts=0).any() and R.rattlers(f, min_contacts=1000).all()
    # iterative: a grain whose contacts are all with rattlers is a rattler too
    assert R.rattlers(f, min_contacts=R.MIN_CONTACTS).sum() >= (cnt < R.MIN_CONTACTS).sum()


def test_backbone_susceptibility_and_its_rest_convergence(loaded):
    rest = R.RestCriterion(max_time=60.0)
    one = R.susceptibilities(loaded, [0.02], rest=rest, threads=2)[0]
    assert 0 < one["n_backbone"] <= one["n_grains"]
    assert one["chi"] == pytest.approx(one["rms_dr"] / 0.02)
    assert one["chi_all"] == pytest.approx(one["rms_dr_all"] / 0.02)
    assert one["t_rest_tight"] >= one["t_rest"]
    if one["at_rest_tight"]:
        assert math.isfinite(one["chi_change"])
    loose = R.RestCriterion(statistic="median", max_time=60.0, tighten=1.0)
    lo = R.susceptibilities(loaded, [0.02], rest=loose, threads=2)[0]
    assert lo["t_rest"] <= one["t_rest"]  # the median is the looser criterion
    with pytest.raises(InvalidParameterError, match="`statistic`"):
        R.RestCriterion(statistic="rms")


def test_chi_alpha_slope_one_for_linear_zero_for_a_floor():
    rows = []
    for lead, law in ((1.0, lambda a: 0.03), (8.0, lambda a: 2.0 * a)):
        for a in (0.0025, 0.005, 0.01, 0.02):
            rows.append({"seed": 1, "slip": 0, "lead": lead, "alpha": a, "rms_dr": law(a), "slip_size": 0.5,
                         "slip_kind": "micro"})
    sl = A.chi_alpha_slope(pl.DataFrame(rows))
    assert sl["slope"].to_list() == pytest.approx([0.0, 1.0], abs=1e-9)
