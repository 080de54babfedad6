"""Goodness of fit, likelihood-ratio tests, the lognormal and exponential MLEs, the large-slip bump and
the catalogue summary (granfault.fault.statistics) on synthetic samples of known law."""

import math
from dataclasses import replace

import numpy as np
import polars as pl
import pytest
from test_gutenberg import power_law

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.fault import (
    fit_exponential,
    fit_lognormal,
    fit_power_law,
    inter_event_times,
    large_slip_bump,
    large_slip_stats,
    likelihood_ratio,
    power_law_p_value,
    slip_statistics,
    summary_table,
    tail_statistics,
)
from granfault.fault.slips import SLIP_SCHEMA
from granfault.fault.statistics import _log_norm_gauss
from granfault.tables import to_markdown


def catalogue(sizes, t_start, stress_drop=None, complete=None):
    sizes = np.asarray(sizes, dtype=float)
    n = len(sizes)
    return pl.DataFrame({
        "event": np.arange(n), "t_start": t_start, "t_end": np.asarray(t_start) + 1.0,
        "duration": np.ones(n), "size": sizes,
        "stress_drop": sizes / 100.0 if stress_drop is None else stress_drop,
        "peak_velocity": np.ones(n), "friction_before": np.zeros(n), "friction_after": np.zeros(n),
        "kind": np.where(sizes >= 0.5, "large", "micro"),
        "complete": np.ones(n, bool) if complete is None else complete,
    }, schema=SLIP_SCHEMA)


# --- the exponent and its error ---------------------------------------------------------------

def test_ppf_inverts_the_fitted_cdf():
    from granfault.fault.gutenberg import _cdf

    q = np.linspace(0.0, 0.999, 50)
    for tau, s_max in [(2.0, np.inf), (1.5, 100.0), (1.0 + 1e-10, 100.0), (0.6, 100.0)]:
        sample = power_law(np.random.default_rng(0), 2.0, 500, s_max=s_max)
        fit = replace(fit_power_law(sample, s_min=1.0, s_max=s_max), tau=tau)  # the law to invert
        s = fit.ppf(q)
        assert s[0] == 1.0 and np.all(np.diff(s) > 0) and s[-1] <= s_max
        assert _cdf(s, tau - 1.0, 1.0, s_max) == pytest.approx(q, abs=1e-12)


def test_ks_fit_covers_the_exponent_within_three_errors_in_every_seed():
    """A log-uniform body, then tau = 1.5 truncated at 0.5 (as the microslips): 20 seeds, KS s_min."""
    misses, within_one = 0, 0
    for seed in range(20):
        rng = np.random.default_rng(100 + seed)
        sizes = np.concatenate([10 ** rng.uniform(-3, -2, 300), power_law(rng, 1.5, 700, 0.01, 0.5)])
        fit = fit_power_law(sizes, s_max=0.5)
        misses += abs(fit.tau - 1.5) >= 3 * fit.tau_err
        within_one += abs(fit.tau - 1.5) < fit.tau_err
    assert misses == 0
    assert 9 <= within_one <= 19  # 68 % of 20 is 13.6 (binomial sd 2.1)


# --- goodness of fit --------------------------------------------------------------------------

def test_bootstrap_p_is_uniform_for_a_true_power_law():
    ps = []
    for seed in range(12):
        sizes = power_law(np.random.default_rng(seed), 2.0, 500)
        fit = fit_power_law(sizes, s_min=1.0)
        gof = power_law_p_value(sizes, fit, n_bootstrap=100, seed=seed)
        assert gof.n_bootstrap == 100 and gof.n_failed == 0 and gof.s_min_method == "given"
        ps.append(gof.p_value)
    ps = np.array(ps)
    assert np.sum(ps <= 0.1) <= 3  # expected 1.2 of 12
    assert 0.3 < ps.mean() < 0.7


def test_bootstrap_p_with_ks_s_min_is_not_small_for_a_power_law_tail():
    rng = np.random.default_rng(3)
    sizes = np.concatenate([10 ** rng.uniform(-3, -2, 150), power_law(rng, 1.6, 350, s_min=0.01)])
    fit = fit_power_law(sizes)
    gof = power_law_p_value(sizes, fit, n_bootstrap=40, seed=1)
    assert gof.s_min_method == "ks" and gof.p_value > 0.1


def test_bootstrap_p_is_small_for_an_exponential_sample():
    rng = np.random.default_rng(11)
    values = 1.0 + rng.exponential(2.0, 800)
    gof = power_law_p_value(values, fit_power_law(values, s_min=1.0), n_bootstrap=100, seed=2)
    assert gof.p_value < 0.1
    # with the KS rule s_min may move into the far tail; a long enough tail is still refused
    fit = fit_power_law(values, min_tail=300)
    assert power_law_p_value(values, fit, n_bootstrap=30, seed=2, min_tail=300).p_value < 0.1


def test_bootstrap_is_deterministic_for_a_seed():
    sizes = power_law(np.random.default_rng(5), 2.0, 300)
    fit = fit_power_law(sizes, s_min=1.0)
    a, b, c = (power_law_p_value(sizes, fit, n_bootstrap=50, seed=s) for s in (7, 7, 8))
    assert a == b and a.p_value != c.p_value


# --- the rivals -------------------------------------------------------------------------------

def test_likelihood_ratio_favours_the_law_that_made_the_sample():
    for seed in range(4):
        rng = np.random.default_rng(20 + seed)
        pl_sample = power_law(rng, 2.5, 1000)
        lr = likelihood_ratio(pl_sample, fit_power_law(pl_sample, s_min=1.0), "exponential")
        assert lr.R > 0 and lr.p < 0.01 and lr.log_ratio > 0 and lr.n == 1000
        ex_sample = 1.0 + rng.exponential(2.0, 1000)
        lr = likelihood_ratio(ex_sample, fit_power_law(ex_sample, s_min=1.0), "exponential")
        assert lr.R < 0 and lr.p < 0.01
        assert lr.fit.rate == pytest.approx(0.5, rel=0.15)
        ln_sample = np.exp(rng.normal(1.0, 0.4, 3000))
        ln_sample = ln_sample[ln_sample >= 1.0]
        lr = likelihood_ratio(ln_sample, fit_power_law(ln_sample, s_min=1.0), "lognormal")
        assert lr.R < 0 and lr.p < 0.01 and lr.p_nested < 0.01


def test_lognormal_cannot_be_told_from_a_power_law_it_contains():
    """The power law is the sigma -> inf edge of the lognormal family: R <= 0 and not significant."""
    limits = 0
    for seed in range(6):
        sizes = power_law(np.random.default_rng(40 + seed), 2.0, 1000)
        lr = likelihood_ratio(sizes, fit_power_law(sizes, s_min=1.0), "lognormal")
        assert lr.log_ratio <= 1e-9 and lr.R <= 0
        assert lr.p > 0.05 and lr.p_nested > 0.05
        limits += lr.fit.at_power_law_limit
        if lr.fit.at_power_law_limit:
            assert (lr.R, lr.p, lr.p_nested) == (0.0, 1.0, 1.0) and math.isinf(lr.fit.sigma)
    assert 1 <= limits <= 5  # the maximum sits on the edge about half the time


def test_lognormal_mle_recovers_parameters_and_is_a_maximum():
    rng = np.random.default_rng(1)
    v = np.exp(rng.normal(0.0, 1.0, 30000))
    v = v[(v >= 0.5) & (v <= 20.0)]
    fit = fit_lognormal(v, s_min=0.5, s_max=20.0)
    assert not fit.at_power_law_limit and fit.n_tail == len(v)
    assert fit.mu == pytest.approx(0.0, abs=0.04) and fit.sigma == pytest.approx(1.0, abs=0.04)
    s = np.geomspace(0.5, 20.0, 200001)
    assert np.trapezoid(fit.pdf(s), s) == pytest.approx(1.0, abs=1e-6)
    assert fit.pdf(np.array([0.4, 21.0])).tolist() == [0.0, 0.0]

    def loglik(mu, sigma):  # direct formula: Gaussian in ln s, normalised by Phi(b) - Phi(a)
        x = np.log(v)
        a, b = (np.log(0.5) - mu) / sigma, (np.log(20.0) - mu) / sigma
        norm = 0.5 * (math.erf(b / math.sqrt(2)) - math.erf(a / math.sqrt(2)))
        log_norm = math.log(sigma * math.sqrt(2 * math.pi) * norm)
        return float(np.sum(-0.5 * ((x - mu) / sigma) ** 2 - x) - len(x) * log_norm)

    assert fit.log_likelihood == pytest.approx(loglik(fit.mu, fit.sigma), rel=1e-10)
    best = max(loglik(fit.mu + dm, fit.sigma + ds) for dm in np.linspace(-0.02, 0.02, 9)
               for ds in np.linspace(-0.02, 0.02, 9))
    assert fit.log_likelihood >= best - 1e-7


def simpson_gauss(b1, b2, a, b, n=200000):
    """Composite Simpson rule of exp(b1 w - b2 w^2) on [a, b] with n (even) intervals."""
    x = np.linspace(a, b, n + 1)
    y = np.exp(b1 * x - b2 * x**2)
    return (b - a) / (3 * n) * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


def test_log_normaliser_matches_quadrature_in_every_regime():
    """Peak left of, inside and right of the range, near the power-law edge, and infinite ranges."""
    for b1, b2, width in [(0.3, 0.5, 3.0), (-2.0, 0.01, 5.0), (10.0, 0.5, 4.0), (-50.0, 3.0, 1.0),
                          (-1.0, 1e-6, 10.0), (2.0, 0.3, np.inf), (-1.0, 1e-9, np.inf), (-1.0, 0.0, 2.0),
                          (0.0, 1e-10, 2.0), (3.0, 2.6e-9, 2.0)]:
        ref = math.log(simpson_gauss(b1, b2, 0.0, width if np.isfinite(width) else 80.0))
        assert _log_norm_gauss(b1, b2, width) == pytest.approx(ref, abs=1e-11)
    assert _log_norm_gauss(1.0, 0.0, np.inf) == math.inf


def test_exponential_mle_on_a_truncated_range():
    rng = np.random.default_rng(4)
    v = 1.0 + rng.exponential(2.0, 5000)
    fit = fit_exponential(v, s_min=1.0)
    assert fit.rate == pytest.approx(0.5, rel=3 / math.sqrt(5000))
    grow = 3.0 + 2.0 * np.log1p(rng.random(4000) * math.expm1(1.5))  # rate -0.5 on [3, 6]
    fit = fit_exponential(grow, s_min=3.0, s_max=6.0)
    assert fit.rate == pytest.approx(-0.5, abs=0.1)
    s = np.linspace(3.0, 6.0, 10001)
    assert np.trapezoid(fit.pdf(s), s) == pytest.approx(1.0, abs=1e-6)


# --- the bump, the catalogue, the table -------------------------------------------------------

def test_bump_position_and_weight_of_a_synthetic_bump():
    """500 microslips and 100 large slips, ln size ~ N(ln 8, 0.3), over 10 seeds.

    The sample median of 100 such sizes has sd 8 · 0.3 · sqrt(2 pi) / (2 sqrt(100)) = 0.30: the
    bootstrap error must find it (on average over the seeds) and cover the true 8.
    """
    errs, within_one = [], 0
    for seed in range(10):
        rng = np.random.default_rng(60 + seed)
        micro = power_law(rng, 1.5, 500, s_min=0.01, s_max=0.5)
        large = np.exp(rng.normal(np.log(8.0), 0.3, 100))
        bump = large_slip_bump(np.concatenate([micro, large]), n_bootstrap=200, seed=seed)
        assert bump.n_large == 100 and bump.n_events == 600 and bump.position_method == "median"
        assert bump.position == np.median(large)
        assert bump.event_fraction == pytest.approx(1 / 6)
        assert bump.slip_fraction == pytest.approx(large.sum() / (large.sum() + micro.sum()))
        assert bump.event_fraction_err == pytest.approx(math.sqrt(1 / 6 * 5 / 6 / 600), rel=0.25)
        assert abs(bump.position - 8.0) < 4 * bump.position_err
        within_one += abs(bump.position - 8.0) < bump.position_err
        errs.append(bump.position_err)
    assert np.mean(errs) == pytest.approx(8 * 0.3 * math.sqrt(2 * math.pi) / 20, rel=0.2)
    assert within_one >= 4  # 68 % of 10 expected
    assert large_slip_bump(np.array([0.1, 0.2]), n_bootstrap=10).n_large == 0
    assert large_slip_bump(np.array([0.1, 2.0]), large_size=3.0, n_bootstrap=0).slip_fraction == 0.0


def test_inter_event_times_skip_incomplete_slips():
    cat = catalogue([0.3, 0.1, 5.0, 6.0, 0.2], [0.0, 100.0, 300.0, 700.0, 900.0],
                    complete=np.array([False, True, True, True, False]))
    assert inter_event_times(cat).tolist() == [200.0, 400.0]
    assert inter_event_times(cat, large_size=0.5).tolist() == [400.0]
    assert large_slip_stats(cat).mean_recurrence == 400.0
    assert len(inter_event_times(cat.head(1))) == 0


def synthetic_catalogue(seed, n_micro=300, n_large=60):
    rng = np.random.default_rng(seed)
    sizes = np.concatenate([power_law(rng, 1.5, n_micro, s_min=0.01, s_max=0.5),
                            np.exp(rng.normal(np.log(6.0), 0.4, n_large))])
    rng.shuffle(sizes)
    t = np.cumsum(rng.exponential(100.0, len(sizes)))
    drops = sizes / 100.0 - np.where(sizes < 0.5, 0.002, 0.0)  # some microslips load the fault
    return catalogue(sizes, t, stress_drop=drops)


def test_slip_statistics_pools_catalogues_and_summarises_them():
    a, b = synthetic_catalogue(1), synthetic_catalogue(2)
    st = slip_statistics([a, b], n_bootstrap=20, seed=3)
    assert st.n_catalogues == 2 and st.n_events == 720 and st.n_incomplete == 0
    assert st.sizes.n_values == 600 and st.sizes.fit.s_max == 0.5
    assert st.sizes.distribution["count"].sum() == 720  # the histogram covers the large slips too
    assert abs(st.sizes.fit.tau - 1.5) < 3 * st.sizes.fit.tau_err
    assert st.bump.n_large == 120 and abs(st.bump.position - 6.0) < 3 * st.bump.position_err
    # waiting times within each catalogue only: 359 + 359, not 719
    assert st.waiting.n_values == 718 and st.waiting_large.n_values == 118
    drops = np.concatenate([a["stress_drop"].to_numpy(), b["stress_drop"].to_numpy()])
    assert st.stress_drops.n_excluded == int(np.sum(drops <= 0)) > 0
    assert st.stress_drops.n_values == int(np.sum(drops > 0))
    # exponential waiting times (a Poisson process): the LR test prefers the exponential
    assert st.waiting.vs_exponential.R < 0

    table = summary_table({"seed 1": a, "seed 2": b, "seeds 1+2": [a, b]}, n_bootstrap=20, seed=3)
    assert table["label"].to_list() == ["seed 1", "seed 2", "seeds 1+2"]
    for col in ("n_events", "tau", "tau_err", "s_min", "s_max", "ks_distance", "p_bootstrap", "lr_exp_R",
                "lr_exp_p", "lr_lognormal_R", "lr_lognormal_p", "bump_position", "bump_position_err",
                "bump_event_fraction", "bump_slip_fraction"):
        assert col in table.columns
    assert table.row(2, named=True)["tau"] == st.sizes.fit.tau
    assert table.row(2, named=True)["bump_position_err"] == st.bump.position_err
    assert table.equals(summary_table({"seed 1": a, "seed 2": b, "seeds 1+2": [a, b]}, n_bootstrap=20, seed=3))
    long = summary_table({"both": [a, b]}, by_quantity=True, n_bootstrap=0)
    assert long["quantity"].to_list() == ["size", "waiting_time", "waiting_time_large", "stress_drop"]
    assert long["p_bootstrap"].is_null().all() and long["tau"].is_not_null().all()
    assert to_markdown(table).count("\n") == 4


def test_too_few_events_give_notes_not_errors():
    cat = catalogue([0.01, 0.02, 5.0, 6.0], [0.0, 10.0, 100.0, 300.0])
    st = slip_statistics(cat, n_bootstrap=5)
    assert st.sizes.fit is None and "min_tail" in st.sizes.note
    assert st.bump.n_large == 2 and st.bump.position == 5.5
    row = st.row("tiny")
    assert row.height == 1 and row["tau"].is_null().all() and row["n_large"][0] == 2
    empty = slip_statistics(pl.DataFrame(schema=SLIP_SCHEMA), n_bootstrap=5)
    assert empty.n_events == 0 and math.isnan(empty.bump.position) and empty.waiting.fit is None


def test_plot_slip_statistics_draws_three_panels_outside_pyplot():
    import matplotlib.pyplot as plt

    from granfault.fault.plots import plot_slip_statistics, plot_tail

    st = slip_statistics(synthetic_catalogue(5), n_bootstrap=10)
    fig = plot_slip_statistics(st)
    assert len(fig.axes) == 3 and all(ax.get_xscale() == "log" for ax in fig.axes)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(lab.startswith(r"$\tau") for lab in labels) and any("bump" in lab for lab in labels)
    assert len(fig.axes[1].get_legend().get_texts()) >= 3  # all slips, large slips and fits
    assert plot_tail(st.stress_drops).axes[0].get_yscale() == "log"
    assert plt.get_fignums() == []
    plt.close("all")


def test_bad_input_raises():
    sizes = power_law(np.random.default_rng(0), 2.0, 200)
    fit = fit_power_law(sizes, s_min=1.0)
    with pytest.raises(InvalidParameterError, match="values of the fit"):
        power_law_p_value(sizes[:100], fit, n_bootstrap=5)
    with pytest.raises(InvalidParameterError, match="n_bootstrap"):
        power_law_p_value(sizes, fit, n_bootstrap=0)
    with pytest.raises(InvalidTypeError, match="PowerLawFit"):
        likelihood_ratio(sizes, "fit")
    with pytest.raises(InvalidParameterError, match="alternative"):
        likelihood_ratio(sizes, fit, "weibull")
    with pytest.raises(InvalidParameterError, match="s_min"):
        fit_lognormal(sizes, s_min=0.0)
    with pytest.raises(InvalidParameterError, match="not two distinct"):
        fit_exponential(np.array([1.0, 1.0, 3.0]), s_min=0.5, s_max=2.0)
    with pytest.raises(InvalidParameterError, match="> 0"):
        tail_statistics(np.array([-1.0, 2.0]))
    assert tail_statistics(np.array([-1.0, 0.0, 2.0]), drop_nonpositive=True).n_excluded == 2
    with pytest.raises(InvalidParameterError, match="large_size"):
        large_slip_bump(sizes, large_size=-1.0)
    with pytest.raises(InvalidParameterError, match="complete"):
        slip_statistics(catalogue([0.1], [0.0]).drop("complete"))
    with pytest.raises(InvalidParameterError, match="no group"):
        summary_table({})
