"""Power-law MLE, KS choice of s_min, log bins and the large-slip bump on synthetic samples."""

import numpy as np
import polars as pl
import pytest

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.fault import (
    fit_power_law,
    gutenberg_richter,
    large_slip_stats,
    size_distribution,
)
from granfault.fault.gutenberg import DISTRIBUTION_SCHEMA
from granfault.fault.slips import SLIP_SCHEMA


def power_law(rng, tau, n, s_min=1.0, s_max=np.inf):
    """n sizes from P(s) ∝ s^-tau on [s_min, s_max] by inverting the CDF."""
    u = rng.random(n)
    if np.isinf(s_max):
        return s_min * (1.0 - u) ** (-1.0 / (tau - 1.0))
    if tau == 1.0:
        return s_min * (s_max / s_min) ** u
    e = 1.0 - tau
    return (s_min**e + u * (s_max**e - s_min**e)) ** (1.0 / e)


@pytest.mark.parametrize("tau", [1.5, 2.0])
def test_mle_recovers_exponent_within_three_standard_errors(tau):
    fit = fit_power_law(power_law(np.random.default_rng(42), tau, 5000), s_min=1.0)
    assert fit.n_tail == 5000 and fit.s_min_method == "given" and fit.error_method == "fisher"
    assert fit.tau_err == pytest.approx((tau - 1) / np.sqrt(5000), rel=0.05)
    assert abs(fit.tau - tau) < 3 * fit.tau_err


@pytest.mark.parametrize("tau, s_max, seeds", [(1.5, np.inf, 1000), (2.0, np.inf, 1000),
                                               (1.5, 100.0, 500), (0.8, 100.0, 500)])
def test_standard_error_matches_spread_over_seeds(tau, s_max, seeds):
    fits = [fit_power_law(power_law(np.random.default_rng(seed), tau, 5000, s_max=s_max),
                          s_min=1.0, s_max=s_max) for seed in range(seeds)]
    taus = np.array([f.tau for f in fits])
    errs = np.array([f.tau_err for f in fits])
    # the sample std over >= 500 seeds is known to <= 3.2 %, so 10 % is a 3-sigma band
    assert taus.std(ddof=1) == pytest.approx(errs.mean(), rel=0.10)
    assert abs(taus.mean() - tau) < 4 * errs.mean() / np.sqrt(seeds)


def test_truncated_mle_needs_the_truncation():
    sizes = power_law(np.random.default_rng(7), 1.5, 5000, s_max=100.0)
    trunc = fit_power_law(sizes, s_min=1.0, s_max=100.0)
    naive = fit_power_law(sizes, s_min=1.0)
    assert abs(trunc.tau - 1.5) < 3 * trunc.tau_err
    assert naive.tau - 1.5 > 10 * naive.tau_err  # ignoring s_max biases tau upwards
    assert trunc.s_max == 100.0 and np.isinf(naive.s_max)


@pytest.mark.parametrize("tau", [0.8, 1.0])
def test_truncated_mle_allows_tau_at_or_below_one(tau):
    sizes = power_law(np.random.default_rng(3), tau, 5000, s_max=1000.0)
    fit = fit_power_law(sizes, s_min=1.0, s_max=1000.0)
    assert abs(fit.tau - tau) < 3 * fit.tau_err


def test_fitted_pdf_is_normalised():
    for s_max in (np.inf, 50.0):
        fit = fit_power_law(power_law(np.random.default_rng(1), 1.7, 2000, s_max=s_max),
                            s_min=1.0, s_max=s_max)
        s = np.geomspace(1.0, 50.0 if np.isfinite(s_max) else 1e9, 400001)
        assert np.trapezoid(fit.pdf(s), s) == pytest.approx(1.0, abs=1e-4)
        assert fit.pdf(np.array([0.5]))[0] == 0.0


def test_ks_chooses_the_start_of_the_power_law():
    """A log-uniform body below s0 = 0.01 and a tau = 1.6 tail above it, over 7 seeds.

    The KS choice fluctuates (CSN 2009 report the same): it may stop a few times above s0
    but must not reach into the body; its median sits at s0.
    """
    chosen = []
    for seed in range(5, 12):
        rng = np.random.default_rng(seed)
        sizes = np.concatenate([10 ** rng.uniform(-3, -2, 3000),
                                power_law(rng, 1.6, 4000, s_min=0.01)])
        fit = fit_power_law(sizes)
        assert fit.s_min_method == "ks"
        assert 0.009 < fit.s_min < 0.05
        assert abs(fit.tau - 1.6) < 3 * fit.tau_err
        assert fit_power_law(sizes, s_min=1e-3).ks_distance > 3 * fit.ks_distance
        chosen.append(fit.s_min)
    assert 0.0095 < np.median(chosen) < 0.015


def test_ks_with_truncation_recovers_exponent():
    rng = np.random.default_rng(8)
    sizes = np.concatenate([power_law(rng, 1.5, 3000, s_min=0.01, s_max=0.5),
                            10 ** rng.uniform(-3, -2, 1000)])
    fit = fit_power_law(sizes, s_max=0.5)
    assert 0.009 < fit.s_min < 0.03
    assert abs(fit.tau - 1.5) < 3 * fit.tau_err


def test_log_bins_count_every_size_and_integrate_to_one():
    sizes = power_law(np.random.default_rng(2), 1.5, 3001, s_min=1e-3, s_max=0.1)
    sizes[0], sizes[1] = 1e-3, 0.1  # values exactly on decade edges are still counted
    table = size_distribution(sizes, bins_per_decade=4)
    assert dict(table.schema) == DISTRIBUTION_SCHEMA
    assert table["count"].sum() == len(sizes)
    width = table["s_hi"] - table["s_lo"]
    assert (table["density"] * width).sum() == pytest.approx(1.0)
    assert table.height == 8  # 2 decades x 4 bins
    assert table["s_lo"][0] == pytest.approx(1e-3) and table["s_hi"][-1] == pytest.approx(0.1)
    assert np.allclose(np.diff(np.log10(table["s_centre"].to_numpy())), 0.25)
    # the density follows the law: log-log slope of the counts-based density ~ -tau
    slope = np.polyfit(np.log(table["s_centre"]), np.log(table["density"]), 1)[0]
    assert slope == pytest.approx(-1.5, abs=0.1)
    assert size_distribution([]).height == 0
    assert size_distribution([0.3]).height == 1


def catalogue(sizes, t_start, complete=None):
    n = len(sizes)
    return pl.DataFrame({
        "event": np.arange(n), "t_start": t_start, "t_end": np.asarray(t_start) + 1.0,
        "duration": np.ones(n), "size": sizes, "stress_drop": np.asarray(sizes) / 100.0,
        "peak_velocity": np.ones(n), "friction_before": np.zeros(n),
        "friction_after": np.zeros(n),
        "kind": np.where(np.asarray(sizes) >= 0.5, "large", "micro"),
        "complete": np.ones(n, bool) if complete is None else complete,
    }, schema=SLIP_SCHEMA)


def test_large_slip_bump_reported_separately():
    rng = np.random.default_rng(9)
    micro = power_law(rng, 1.5, 2000, s_min=1e-3, s_max=0.5)
    large = np.array([12.0, 15.0, 9.0, 14.0, 11.0])
    t_large = np.array([1000.0, 3000.0, 5000.0, 7100.0, 8900.0])
    sizes = np.concatenate([micro, large, [20.0]])
    t = np.concatenate([np.sort(rng.uniform(0, 9000, len(micro))), t_large, [9500.0]])
    complete = np.r_[np.ones(len(sizes) - 1, bool), False]  # the last one is unfinished
    order = np.argsort(t)
    gr = gutenberg_richter(catalogue(sizes[order], t[order], complete[order]), s_min=1e-3)
    assert gr.n_events == len(sizes) - 1 and gr.n_incomplete == 1 and gr.n_micro == 2000
    assert gr.large.count == 5
    assert gr.large.mean_size == pytest.approx(large.mean())
    assert gr.large.std_size == pytest.approx(large.std(ddof=1))
    assert gr.large.mean_recurrence == pytest.approx(np.diff(t_large).mean())
    assert gr.large.mean_stress_drop == pytest.approx(large.mean() / 100.0)
    assert gr.fit.s_max == 0.5 and gr.fit.n_tail == 2000
    assert abs(gr.fit.tau - 1.5) < 3 * gr.fit.tau_err
    assert gr.distribution["count"].sum() == len(sizes) - 1
    row = gr.table()
    assert row.height == 1 and row["n_large"][0] == 5 and row["tau"][0] == gr.fit.tau


def test_too_few_microslips_give_no_fit_but_bump_stats():
    gr = gutenberg_richter(catalogue([0.01, 0.02, 5.0, 6.0], [0.0, 10.0, 100.0, 300.0]))
    assert gr.fit is None and "min_tail" in gr.note
    assert gr.large.count == 2 and gr.large.mean_recurrence == 200.0
    row = gr.table()
    assert row["tau"].is_null().all() and row["n_large"][0] == 2
    empty = gutenberg_richter(pl.DataFrame(schema=SLIP_SCHEMA))
    assert empty.n_events == 0 and empty.fit is None and np.isnan(empty.large.mean_size)
    assert large_slip_stats(pl.DataFrame(schema=SLIP_SCHEMA)).count == 0


def test_bad_input_raises():
    good = power_law(np.random.default_rng(0), 2.0, 100)
    with pytest.raises(InvalidParameterError, match="> 0"):
        fit_power_law(np.r_[good, -1.0], s_min=1.0)
    with pytest.raises(InvalidParameterError, match="s_min"):
        fit_power_law(good, s_min=0.0)
    with pytest.raises(InvalidParameterError, match="s_max"):
        fit_power_law(good, s_min=2.0, s_max=1.0)
    with pytest.raises(InvalidParameterError, match="min_tail"):
        fit_power_law(good[:10])
    with pytest.raises(InvalidParameterError, match="only 1"):
        fit_power_law(np.array([1.0, 2.0]), s_min=1.5)
    with pytest.raises(InvalidParameterError, match="bins_per_decade"):
        size_distribution(good, bins_per_decade=0)
    with pytest.raises(InvalidTypeError):
        size_distribution(pl.DataFrame({"size": good}))
    with pytest.raises(InvalidParameterError, match="large_size"):
        gutenberg_richter(catalogue([0.1, 1.0], [0.0, 1.0]), s_max=2.0)
    with pytest.raises(InvalidParameterError, match="complete"):
        gutenberg_richter(catalogue([0.1], [0.0]).drop("complete"))
