"""Gutenberg–Richter statistics of a slip catalogue.

Sizes are plate displacements in units of d. The microslips are modelled as a continuous power
law P(s) ∝ s^(-tau) on [s_min, s_max]; the large slips (the "bump" of nearly periodic system-
wide events) are not part of that law and are reported separately.

Estimator
---------
With u = ln(s / s_min) and L = ln(s_max / s_min), the power law on [s_min, s_max] is a
truncated exponential in u with rate beta = tau - 1. The maximum-likelihood beta solves
mean(u) = 1/beta - L / (exp(beta L) - 1) (monotonic in beta, solved by bisection; any real
tau is allowed when L is finite). For s_max = inf this is the closed form
tau = 1 + n / sum(u) (Clauset, Shalizi & Newman 2009, eq. 3.1).

Standard error: from the Fisher information, se = 1 / sqrt(n Var_beta(u)), with
Var_beta(u) = 1/beta^2 - L^2 / (4 sinh^2(beta L / 2)); for s_max = inf, se = (tau - 1)/sqrt(n).
It is conditional on s_min: the uncertainty of the KS choice of s_min is not included.

Lower cutoff s_min (when not given): the Clauset–Shalizi–Newman rule, the candidate that
minimises the Kolmogorov–Smirnov distance between the tail and its fitted law. Candidates are
the distinct sizes leaving at least ``min_tail`` points in the tail (choice: 50, below which the
KS distance is too noisy to rank candidates), thinned to at most ``max_candidates`` (choice:
200) evenly spaced in rank to bound the cost.

In :func:`gutenberg_richter` the microslips are the complete events with size < large_size, so
the fit uses s_max = large_size by default: the selection itself truncates the sample there,
and the truncated likelihood is the one that matches it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.fault.slips import DEFAULT_LARGE_SIZE, inter_event_times
from granfault.tables import require_columns

__all__ = [
    "DEFAULT_BINS_PER_DECADE",
    "DEFAULT_MAX_CANDIDATES",
    "DEFAULT_MIN_TAIL",
    "DISTRIBUTION_SCHEMA",
    "GutenbergRichter",
    "LargeSlipStats",
    "PowerLawFit",
    "fit_power_law",
    "gutenberg_richter",
    "large_slip_stats",
    "size_distribution",
]

#: Fewest tail points a KS candidate for s_min may leave (choice, see module docstring).
DEFAULT_MIN_TAIL = 50
#: Most s_min candidates the KS scan evaluates (choice, see module docstring).
DEFAULT_MAX_CANDIDATES = 200
#: Log bins per decade of the size distribution (choice: 5 gives ~20 % wide bins).
DEFAULT_BINS_PER_DECADE = 5

DISTRIBUTION_SCHEMA = {
    "bin": pl.Int64,
    "s_lo": pl.Float64,
    "s_hi": pl.Float64,
    "s_centre": pl.Float64,
    "count": pl.Int64,
    "density": pl.Float64,
    "density_err": pl.Float64,
}


@dataclass(frozen=True)
class PowerLawFit:
    """Maximum-likelihood fit of P(s) ∝ s^(-tau) on [s_min, s_max].

    ``tau_err`` is the Fisher-information standard error (``error_method = "fisher"``),
    conditional on s_min. ``s_min_method`` is ``"given"`` or ``"ks"``. ``n_tail`` sizes lie in
    [s_min, s_max] out of ``n_total`` passed in. ``ks_distance`` is the KS distance of the tail
    to the fitted law. Sizes in d.
    """

    tau: float
    tau_err: float
    s_min: float
    s_max: float
    n_tail: int
    n_total: int
    ks_distance: float
    s_min_method: str
    error_method: str = "fisher"

    def log_pdf(self, s: np.ndarray) -> np.ndarray:
        """Log of the fitted density at ``s`` (-inf outside [s_min, s_max])."""
        s = np.asarray(s, dtype=float)
        beta = self.tau - 1.0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            norm = _log_norm(beta, np.log(self.s_max / self.s_min))
            logp = -beta * np.log(s / self.s_min) - norm - np.log(s)
        return np.where((s >= self.s_min) & (s <= self.s_max), logp, -np.inf)

    def pdf(self, s: np.ndarray) -> np.ndarray:
        """The fitted probability density at ``s`` (0 outside [s_min, s_max]), per d."""
        return np.exp(self.log_pdf(s))

    def ppf(self, q: np.ndarray) -> np.ndarray:
        """Quantile function: the sizes (d) at which the fitted CDF equals ``q`` in [0, 1)."""
        return _ppf(np.asarray(q, dtype=float), self.tau - 1.0, self.s_min, self.s_max)


@dataclass(frozen=True)
class LargeSlipStats:
    """The large-slip bump: complete events with size >= ``large_size`` (d).

    Sizes in d, stress drops in k_d/d, recurrence times (between consecutive large-slip
    starts) in sqrt(m/k_d). Standard deviations (ddof = 1) are NaN with fewer than 2 values,
    means are NaN with none.
    """

    count: int
    large_size: float
    mean_size: float
    std_size: float
    mean_stress_drop: float
    mean_recurrence: float
    std_recurrence: float


@dataclass(frozen=True)
class GutenbergRichter:
    """Result of :func:`gutenberg_richter`.

    ``distribution`` is the log-binned table of all complete sizes (micro and large);
    ``fit`` the power law of the microslips, or None when there were too few of them
    (``note`` says why); ``large`` the bump.
    """

    distribution: pl.DataFrame
    fit: PowerLawFit | None
    large: LargeSlipStats
    n_events: int
    n_incomplete: int
    n_micro: int
    note: str

    def table(self) -> pl.DataFrame:
        """One row with the fit and the bump; fit columns are null when there is no fit."""
        fit = self.fit
        row = {
            "n_events": self.n_events,
            "n_incomplete": self.n_incomplete,
            "n_micro": self.n_micro,
            "tau": None if fit is None else fit.tau,
            "tau_err": None if fit is None else fit.tau_err,
            "s_min": None if fit is None else fit.s_min,
            "s_max": None if fit is None else fit.s_max,
            "n_fit": None if fit is None else fit.n_tail,
            "ks_distance": None if fit is None else fit.ks_distance,
            "s_min_method": None if fit is None else fit.s_min_method,
            "n_large": self.large.count,
            "large_size": self.large.large_size,
            "large_mean_size": self.large.mean_size,
            "large_std_size": self.large.std_size,
            "large_mean_stress_drop": self.large.mean_stress_drop,
            "large_mean_recurrence": self.large.mean_recurrence,
            "large_std_recurrence": self.large.std_recurrence,
        }
        schema: dict[str, Any] = {k: (pl.Int64 if k.startswith("n_") else pl.Float64) for k in row}
        schema["s_min_method"] = pl.String
        return pl.DataFrame([row], schema=schema, orient="row")


def _as_sizes(sizes, name: str = "sizes") -> np.ndarray:
    """Sizes as a 1-d float array, checked to be finite and > 0."""
    if isinstance(sizes, pl.DataFrame):
        raise InvalidTypeError(f"{name}: pass a column (e.g. slips['size']), not a DataFrame")
    arr = np.asarray(sizes.to_numpy() if isinstance(sizes, pl.Series) else sizes, dtype=float)
    if arr.ndim != 1:
        raise InvalidTypeError(f"{name}: expected a 1-d array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise InvalidParameterError(
            f"{name}: every size must be finite and > 0; filter the catalogue first "
            "(e.g. slips.filter(pl.col('size') > 0))")
    return arr


def size_distribution(sizes, *, bins_per_decade: int = DEFAULT_BINS_PER_DECADE
                      ) -> pl.DataFrame:
    """Log-binned distribution of slip sizes.

    Parameters
    ----------
    sizes : array-like or polars.Series
        Slip sizes, d; all finite and > 0.
    bins_per_decade : int, default 5
        Bins per decade; edges at 10^(k / bins_per_decade), widened at the ends to include
        the smallest and largest size.

    Returns a table with columns ``bin``, ``s_lo``, ``s_hi``, ``s_centre`` (geometric mean of
    the edges), ``count`` (the counts sum to the number of sizes), ``density`` =
    count / (N (s_hi - s_lo)), an estimate of P(s) per d that integrates to 1, and
    ``density_err`` = sqrt(count) / (N (s_hi - s_lo)) (Poisson). Empty input gives an empty
    table with that schema.
    """
    if int(bins_per_decade) != bins_per_decade or bins_per_decade < 1:
        raise InvalidParameterError(
            f"size_distribution: bins_per_decade = {bins_per_decade!r}; use an integer >= 1")
    s = _as_sizes(sizes)
    if len(s) == 0:
        return pl.DataFrame(schema=DISTRIBUTION_SCHEMA)
    b = int(bins_per_decade)
    k_lo = int(np.floor(np.log10(s.min()) * b))
    k_hi = max(int(np.ceil(np.log10(s.max()) * b)), k_lo + 1)
    edges = 10.0 ** (np.arange(k_lo, k_hi + 1) / b)
    edges[0] = min(edges[0], s.min())
    edges[-1] = max(edges[-1], s.max())
    counts, _ = np.histogram(s, bins=edges)
    width = np.diff(edges)
    n = len(s)
    return pl.DataFrame({
        "bin": np.arange(len(counts), dtype=np.int64),
        "s_lo": edges[:-1],
        "s_hi": edges[1:],
        "s_centre": np.sqrt(edges[:-1] * edges[1:]),
        "count": counts.astype(np.int64),
        "density": counts / (n * width),
        "density_err": np.sqrt(counts) / (n * width),
    }, schema=DISTRIBUTION_SCHEMA)


def _h(x: np.ndarray) -> np.ndarray:
    """Mean of u/L for the truncated exponential with beta L = x: 1/x - 1/(e^x - 1)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    with np.errstate(over="ignore"):
        exact = 1.0 / xs - 1.0 / np.expm1(xs)
    return np.where(small, 0.5 - x / 12.0 + x**3 / 720.0, exact)


def _v(x: np.ndarray) -> np.ndarray:
    """Variance of u/L for the truncated exponential with beta L = x (equals -h'(x))."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    with np.errstate(over="ignore"):
        exact = 1.0 / xs**2 - 1.0 / (4.0 * np.sinh(xs / 2.0) ** 2)
    return np.where(small, 1.0 / 12.0 - x**2 / 240.0 + x**4 / 6048.0, exact)


def _log_norm(beta: float, log_range: float) -> float:
    """ln((1 - e^(-beta L)) / beta): the log normalisation of e^(-beta u) on [0, L].

    Any real beta when L is finite (for beta L < 0 written as -beta L + ln((1 - e^(beta L)) / -beta),
    which does not overflow); beta > 0 when L is infinite.
    """
    if not np.isfinite(log_range):
        return -np.log(beta)
    x = beta * log_range
    if abs(x) < 1e-8:
        return np.log(log_range)
    if x > 0:
        return np.log(-np.expm1(-x)) - np.log(beta)
    return -x + np.log(-np.expm1(x)) - np.log(-beta)


def _solve_beta(mean_u: np.ndarray, log_range) -> np.ndarray:
    """MLE of beta = tau - 1 given mean(u), elementwise; L = log_range (all finite or inf)."""
    mean_u = np.asarray(mean_u, dtype=float)
    log_range = np.broadcast_to(np.asarray(log_range, dtype=float), mean_u.shape)
    if np.all(np.isinf(log_range)):
        return 1.0 / mean_u
    target = mean_u / log_range  # in (0, 1); _h decreases from 1 (x -> -inf) to 0 (x -> inf)
    lo = np.full_like(target, -1.0)
    hi = np.full_like(target, 1.0)
    for _ in range(1100):  # 2^1100 exceeds any float: the bracket always closes
        grow_lo, grow_hi = _h(lo) < target, _h(hi) > target
        if not (grow_lo.any() or grow_hi.any()):
            break
        lo = np.where(grow_lo, lo * 2.0, lo)
        hi = np.where(grow_hi, hi * 2.0, hi)
    for _ in range(1200):  # bisection down to a relative width of 1e-13
        mid = 0.5 * (lo + hi)
        if np.all(hi - lo <= 1e-13 * np.maximum(1.0, np.abs(mid))):
            break
        above = _h(mid) > target
        lo = np.where(above, mid, lo)
        hi = np.where(above, hi, mid)
    return 0.5 * (lo + hi) / log_range


def _beta_err(beta: np.ndarray, n: np.ndarray, log_range: float) -> np.ndarray:
    """Fisher standard error of beta (equal to that of tau)."""
    if not np.isfinite(log_range):
        return beta / np.sqrt(n)
    return 1.0 / np.sqrt(n * log_range**2 * _v(beta * log_range))


def _cdf(s: np.ndarray, beta: float, s_min: float, s_max: float) -> np.ndarray:
    """CDF of the power law on [s_min, s_max] at sorted sizes ``s`` within the range."""
    u = np.log(s / s_min)
    log_range = np.log(s_max / s_min)
    if not np.isfinite(log_range):
        return -np.expm1(-beta * u)
    if abs(beta * log_range) < 1e-8:
        return u / log_range
    return np.expm1(-beta * u) / np.expm1(-beta * log_range)


def _ppf(q: np.ndarray, beta: float, s_min: float, s_max: float) -> np.ndarray:
    """Inverse of :func:`_cdf`: the sizes at CDF values ``q`` in [0, 1)."""
    log_range = np.log(s_max / s_min)
    if not np.isfinite(log_range):
        u = -np.log1p(-q) / beta
    elif abs(beta * log_range) < 1e-8:
        u = q * log_range
    else:
        u = -np.log1p(q * np.expm1(-beta * log_range)) / beta
    return s_min * np.exp(u)


def _ks(tail_sorted: np.ndarray, beta: float, s_min: float, s_max: float) -> float:
    """Kolmogorov–Smirnov distance between sorted sizes and the fitted CDF."""
    m = len(tail_sorted)
    f = _cdf(tail_sorted, beta, s_min, s_max)
    i = np.arange(1, m + 1)
    return float(max(np.max(i / m - f), np.max(f - (i - 1) / m)))


def _fit_fixed(s_sorted: np.ndarray, s_min: float, s_max: float, n_total: int,
               method: str) -> PowerLawFit:
    """Fit on the sizes within [s_min, s_max] of the sorted array, for a fixed s_min."""
    tail = s_sorted[(s_sorted >= s_min) & (s_sorted <= s_max)]
    n = len(tail)
    if n < 2:
        raise InvalidParameterError(
            f"fit_power_law: only {n} size(s) in [s_min, s_max] = [{s_min}, {s_max}]; "
            "widen the range or collect more events")
    u = np.log(tail / s_min)
    log_range = np.log(s_max / s_min)
    mean_u = u.mean()
    if mean_u <= 0 or (np.isfinite(log_range) and mean_u >= log_range):
        raise InvalidParameterError(
            "fit_power_law: all sizes in the range sit at one end of it; no exponent fits")
    beta = float(_solve_beta(np.array([mean_u]), log_range)[0])
    err = float(_beta_err(np.array([beta]), np.array([n]), log_range)[0])
    return PowerLawFit(tau=1.0 + beta, tau_err=err, s_min=float(s_min), s_max=float(s_max),
                       n_tail=n, n_total=n_total, ks_distance=_ks(tail, beta, s_min, s_max),
                       s_min_method=method)


def _ks_s_min(s_sorted: np.ndarray, s_max: float, min_tail: int, max_candidates: int) -> float:
    """The Clauset–Shalizi–Newman s_min: the candidate of least KS distance."""
    inside = s_sorted[s_sorted <= s_max]
    n = len(inside)
    if n < min_tail:
        raise InvalidParameterError(
            f"fit_power_law: {n} size(s) <= s_max, fewer than min_tail = {min_tail} needed "
            "to choose s_min by the KS rule; pass s_min or lower min_tail")
    # first index of every distinct value leaving >= min_tail points (and > 1 distinct value)
    idx = np.flatnonzero(np.r_[True, np.diff(inside) > 0])
    idx = idx[(idx <= n - min_tail) & (inside[idx] < inside[-1])]
    if len(idx) == 0:
        raise InvalidParameterError("fit_power_law: the sizes take a single value; no fit")
    if len(idx) > max_candidates:
        idx = idx[np.unique(np.linspace(0, len(idx) - 1, max_candidates).round().astype(int))]
    logs = np.log(inside)
    suffix = np.cumsum(logs[::-1])[::-1]  # suffix[k] = sum(logs[k:])
    n_tail = n - idx
    mean_u = suffix[idx] / n_tail - logs[idx]
    log_ranges = np.log(s_max / inside[idx])
    betas = _solve_beta(mean_u, log_ranges)
    dist = [_ks(inside[k:], b, inside[k], s_max) for k, b in zip(idx, betas)]
    return float(inside[idx[int(np.argmin(dist))]])


def fit_power_law(sizes, *, s_min: float | None = None, s_max: float = np.inf,
                  min_tail: int = DEFAULT_MIN_TAIL,
                  max_candidates: int = DEFAULT_MAX_CANDIDATES) -> PowerLawFit:
    """Maximum-likelihood exponent tau of P(s) ∝ s^(-tau) on [s_min, s_max].

    Parameters
    ----------
    sizes : array-like or polars.Series
        Sizes (d), finite and > 0; those outside [s_min, s_max] are ignored.
    s_min : float, optional
        Lower cutoff (d). Default: chosen by the Clauset–Shalizi–Newman KS rule.
    s_max : float, default inf
        Upper cutoff (d); finite gives the truncated-range MLE.
    min_tail : int, default 50
        Fewest points a KS candidate for s_min may leave in the tail (choice).
    max_candidates : int, default 200
        Most candidates the KS scan evaluates, evenly spaced in rank (choice).

    Returns a :class:`PowerLawFit`; ``tau_err`` is the Fisher-information standard error given
    s_min. Example: sizes drawn as ``(1 - U)^(-1/(tau - 1))`` with tau = 2, n = 5000 give
    tau ≈ 2.00 ± 0.014 with ``s_min=1``.
    """
    s = np.sort(_as_sizes(sizes))
    if s_min is not None and not (np.isfinite(s_min) and s_min > 0):
        raise InvalidParameterError(f"fit_power_law: s_min = {s_min!r}; it must be > 0")
    if not s_max > (0 if s_min is None else s_min):
        raise InvalidParameterError(
            f"fit_power_law: s_max = {s_max!r} must exceed s_min = {s_min!r} (and 0)")
    if int(min_tail) != min_tail or min_tail < 2:
        raise InvalidParameterError(f"fit_power_law: min_tail = {min_tail!r}; use an int >= 2")
    if int(max_candidates) != max_candidates or max_candidates < 1:
        raise InvalidParameterError(
            f"fit_power_law: max_candidates = {max_candidates!r}; use an int >= 1")
    if s_min is None:
        chosen = _ks_s_min(s, float(s_max), int(min_tail), int(max_candidates))
        return _fit_fixed(s, chosen, float(s_max), len(s), "ks")
    return _fit_fixed(s, float(s_min), float(s_max), len(s), "given")


def _mean(a: np.ndarray) -> float:
    return float(a.mean()) if len(a) else float("nan")


def _std(a: np.ndarray) -> float:
    return float(a.std(ddof=1)) if len(a) > 1 else float("nan")


def large_slip_stats(slips: pl.DataFrame, *,
                     large_size: float = DEFAULT_LARGE_SIZE) -> LargeSlipStats:
    """Count, mean size, mean stress drop and recurrence of the complete large slips.

    Reads the catalogue columns ``t_start``, ``size``, ``stress_drop`` and ``complete``;
    a slip is large if ``size >= large_size`` (d, default 0.5 as in :func:`detect_slips`).
    The recurrence times are the differences of consecutive ``t_start`` of large slips.
    """
    _require(slips, ("t_start", "size", "stress_drop", "complete"), "large_slip_stats")
    big = slips.filter(pl.col("complete") & (pl.col("size") >= large_size)).sort("t_start")
    size = big.get_column("size").to_numpy()
    recur = inter_event_times(big, large_size=large_size)
    return LargeSlipStats(count=big.height, large_size=float(large_size),
                          mean_size=_mean(size), std_size=_std(size),
                          mean_stress_drop=_mean(big.get_column("stress_drop").to_numpy()),
                          mean_recurrence=_mean(recur), std_recurrence=_std(recur))


def _require(df: pl.DataFrame, columns: tuple[str, ...], where: str) -> None:
    require_columns(df, columns, where, "pass the catalogue returned by detect_slips")


def gutenberg_richter(slips: pl.DataFrame, *, large_size: float = DEFAULT_LARGE_SIZE,
                      s_min: float | None = None, s_max: float | None = None,
                      bins_per_decade: int = DEFAULT_BINS_PER_DECADE,
                      min_tail: int = DEFAULT_MIN_TAIL) -> GutenbergRichter:
    """Gutenberg–Richter analysis of a slip catalogue.

    Only complete events with size > 0 are used (incomplete ones are counted in
    ``n_incomplete``). The log-binned distribution covers all of them. The power law is
    fitted to the microslips (size < ``large_size``, d; default 0.5 as in detect_slips) on
    [s_min, s_max]: s_max defaults to ``large_size`` (a larger s_max is an error), s_min to
    the KS choice (see :func:`fit_power_law`). The large slips (size >= ``large_size``) go
    to :func:`large_slip_stats`. With fewer than ``min_tail`` (default 50) microslips and no
    ``s_min``, or fewer than 2 in range, ``fit`` is None and ``note`` says why.
    """
    _require(slips, ("t_start", "size", "stress_drop", "complete"), "gutenberg_richter")
    if not (np.isfinite(large_size) and large_size > 0):
        raise InvalidParameterError(
            f"gutenberg_richter: large_size = {large_size!r}; it must be finite and > 0")
    if s_max is not None and not s_max <= large_size:
        raise InvalidParameterError(
            f"gutenberg_richter: s_max = {s_max!r} exceeds large_size = {large_size}; the "
            "microslips stop at large_size, so use s_max <= large_size (or raise large_size)")
    done = slips.filter(pl.col("complete") & (pl.col("size") > 0))
    sizes = done.get_column("size").to_numpy()
    micro = sizes[sizes < large_size]
    upper = large_size if s_max is None else s_max
    in_range = micro if s_min is None else micro[(micro >= s_min) & (micro <= upper)]
    fit, note = None, "ok"
    if s_min is None and len(micro) < min_tail:
        note = (f"{len(micro)} microslips, fewer than min_tail = {min_tail} needed to choose "
                "s_min; pass s_min or lower min_tail")
    elif len(in_range) < 2:
        note = f"{len(in_range)} microslip(s) in [s_min, s_max]; no fit"
    else:
        fit = fit_power_law(micro, s_min=s_min, s_max=upper, min_tail=min_tail)
    return GutenbergRichter(
        distribution=size_distribution(sizes, bins_per_decade=bins_per_decade),
        fit=fit, large=large_slip_stats(done, large_size=large_size),
        n_events=done.height,
        n_incomplete=slips.height - slips.filter(pl.col("complete")).height,
        n_micro=len(micro), note=note)
