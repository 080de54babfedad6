"""Statistics of slip catalogues: goodness of fit of the power law, its rivals, the large-slip bump,
inter-event times and stress drops (review §2a–b: the claims on slip statistics, F2 and F3).

The power-law fit itself (MLE, Fisher error, KS choice of s_min) is :func:`~granfault.fault.
gutenberg.fit_power_law`; this module only adds to it, reusing its formulas.

Goodness of fit (Clauset, Shalizi & Newman 2009, §4)
----------------------------------------------------
:func:`power_law_p_value` is their semi-parametric bootstrap. With n values in the modelled
range (<= s_max), n_tail of them in [s_min, s_max]: each synthetic sample draws
K ~ Binomial(n, n_tail / n) values from the fitted law (inverse CDF) and n - K with replacement
from the observed values below s_min, and is refitted the way the data were (s_min again by the
KS rule when the fit chose it so; with a given s_min, n_tail values from the law, s_min kept).
p is the fraction of synthetic samples whose KS distance to their own fit is >= the observed
one. CSN's rule: the power law is ruled out when p <= 0.1. ``n_bootstrap`` samples give p to
about sqrt(p (1 - p) / n_bootstrap) (CSN use 2500 for ±0.01; default here 1000, choice).
Synthetic samples that cannot be fitted (all values at one end of the range: rare) are counted
in ``n_failed`` and left out of p. Deterministic for a given ``seed``.

Rivals on the same tail (CSN §5, Vuong 1989)
--------------------------------------------
:func:`likelihood_ratio` fits the alternative by maximum likelihood on the same range
[s_min, s_max] (normalised there, like the power law) and forms the pointwise log-likelihood
differences d_i = ln p_pl(s_i) - ln p_alt(s_i). ``log_ratio`` = sum d_i (> 0 favours the power
law), ``R`` = sum d_i / (sqrt(n) sd(d)) the normalised ratio (sd with ddof = 0, as in CSN), and
``p`` = erfc(|R| / sqrt 2) its two-sided p-value: a small p means the sign of R is significant,
a large one that the data cannot tell the two laws apart.

- Exponential: p(s) ∝ e^(-lambda (s - s_min)) on [s_min, s_max]; in v = s - s_min this is the
  truncated exponential of the power-law estimator (u = ln(s / s_min) there), so the same
  solver gives lambda (any real lambda when s_max is finite, lambda > 0 when it is infinite).
- Lognormal: p(s) ∝ exp(-(ln s - mu)^2 / (2 sigma^2)) / s on [s_min, s_max], normalised by
  Phi(b) - Phi(a), a, b = (ln s_min - mu, ln s_max - mu) / sigma. With u = ln(s / s_min) it is
  exp(a1 u - a2 u^2) / (s Z) with the natural parameters a1 = (mu - ln s_min) / sigma^2,
  a2 = 1 / (2 sigma^2) >= 0. The log-likelihood is concave in (a1, a2) (an exponential family),
  so a local maximum is the global one. The MLE (:func:`fit_lognormal`) is found by
  Nelder–Mead in (a1 c, sqrt(a2) c), c the spread of u (scale-free), started from the power-law
  fit and from the moments of ln s, each run restarted from its best point until it stops
  improving; ln Z is computed through erfc, erfcx (exp(x^2) erfc(x), its asymptotic series
  above 25) and erf, so that it neither overflows nor cancels when sigma is large.
- a2 = 0 is the power law itself (sigma -> inf, mu -> -inf with mu / sigma^2 fixed): the power
  law is the boundary of the truncated lognormal family, so a correct MLE never has a lower
  likelihood than the power law, and R <= 0 always against the lognormal. When the maximum lies
  on that boundary (``at_power_law_limit``) the two fits are the same law: R = 0 and p = 1.
  Because the models are nested, the Vuong p is only indicative there; ``p_nested`` adds the
  boundary likelihood-ratio test (Self & Liang 1987): 2 (ln L_ln - ln L_pl) is distributed as
  ½ chi²_0 + ½ chi²_1 under the power law, p_nested = ½ erfc(sqrt(ln L_ln - ln L_pl)).

The large-slip bump (:func:`large_slip_bump`)
---------------------------------------------
Position: the median of the sizes >= ``large_size`` (choice: robust, model-free; the sizes of the
bump are broad and skewed). Weight: the fraction of events that are large and the fraction of
the total slip they carry. Errors: bootstrap standard deviations, resampling the events with
replacement (each resample gives all three numbers). The bootstrap treats events as independent;
the nearly periodic large slips are correlated in time, so these errors are lower bounds.

Inter-event times and stress drops (:func:`slip_statistics`)
------------------------------------------------------------
The same machinery (:func:`tail_statistics`: log-binned density, power-law fit with KS s_min,
bootstrap p, both likelihood-ratio tests) is applied to the times between the starts of
consecutive complete slips, to those between consecutive complete large slips
(:func:`~granfault.fault.slips.inter_event_times`), and to the stress drops of complete slips.
Only positive stress drops can enter a power law: the non-positive ones (a slip during which
the drive loaded the fault faster than the slip unloaded it, frequent among microslips) are
left out and counted in ``n_excluded``. Several catalogues (e.g. seeds of one parameter set)
are pooled by concatenating their events; inter-event times are taken within each catalogue,
never across two.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.fault.gutenberg import (
    DEFAULT_BINS_PER_DECADE,
    DEFAULT_MAX_CANDIDATES,
    DEFAULT_MIN_TAIL,
    PowerLawFit,
    _as_sizes,
    _h,
    _log_norm,
    _require,
    _solve_beta,
    _v,
    fit_power_law,
    size_distribution,
)
from granfault.fault.slips import DEFAULT_LARGE_SIZE, inter_event_times

__all__ = [
    "ALTERNATIVES",
    "DEFAULT_N_BOOTSTRAP",
    "DEFAULT_SEED",
    "Bump",
    "ExponentialFit",
    "GoodnessOfFit",
    "LikelihoodRatio",
    "LognormalFit",
    "SlipStatistics",
    "TailStatistics",
    "fit_exponential",
    "fit_lognormal",
    "large_slip_bump",
    "likelihood_ratio",
    "power_law_p_value",
    "slip_statistics",
    "summary_table",
    "tail_statistics",
]

#: Bootstrap samples of the goodness-of-fit p-value and of the bump errors (choice, see above).
DEFAULT_N_BOOTSTRAP = 1000
#: Seed of the bootstrap generators (numpy default_rng): results are deterministic.
DEFAULT_SEED = 0

_SQRT2 = math.sqrt(2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


# --- goodness of fit -------------------------------------------------------------------------

@dataclass(frozen=True)
class GoodnessOfFit:
    """Bootstrap p-value of a power-law fit (:func:`power_law_p_value`).

    ``p_value`` is the fraction of the ``n_bootstrap - n_failed`` fitted synthetic samples whose
    KS distance is >= ``ks_distance`` (the data's); NaN when none could be fitted.
    """

    p_value: float
    ks_distance: float
    n_bootstrap: int
    n_failed: int
    seed: int
    s_min_method: str


def _check_count(value: int, name: str, where: str, lowest: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < lowest:
        raise InvalidParameterError(f"{where}: {name} = {value!r}; use an integer >= {lowest}")
    return int(value)


def power_law_p_value(values, fit: PowerLawFit, *, n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
                      seed: int = DEFAULT_SEED, min_tail: int = DEFAULT_MIN_TAIL,
                      max_candidates: int = DEFAULT_MAX_CANDIDATES) -> GoodnessOfFit:
    """Clauset–Shalizi–Newman semi-parametric bootstrap p-value of ``fit`` (module docstring).

    Parameters
    ----------
    values : array-like or polars.Series
        The values ``fit`` was made on (all of them: the body below s_min is resampled).
    fit : PowerLawFit
        From :func:`fit_power_law` on ``values``; a KS-chosen s_min is chosen again in every
        synthetic sample, with ``min_tail`` and ``max_candidates`` (pass those of the fit).
    n_bootstrap : int, default 1000
        Synthetic samples; p is known to about sqrt(p (1 - p) / n_bootstrap).
    seed : int, default 0
        Seed of ``numpy.random.default_rng``.

    Example: 2000 values from P(s) ∝ s^-2 on [1, inf), ``fit = fit_power_law(s, s_min=1)``,
    ``power_law_p_value(s, fit, n_bootstrap=200).p_value`` is uniform on [0, 1] over seeds,
    while an exponential sample gives p ≈ 0.
    """
    where = "power_law_p_value"
    if not isinstance(fit, PowerLawFit):
        raise InvalidTypeError(f"{where}: fit must be a PowerLawFit (from fit_power_law), got {type(fit)}")
    n_bootstrap = _check_count(n_bootstrap, "n_bootstrap", where, 1)
    s = np.sort(_as_sizes(values, "values"))
    if len(s) != fit.n_total:
        raise InvalidParameterError(
            f"{where}: {len(s)} values but the fit was made on {fit.n_total}; pass the values of the fit")
    inside = s[s <= fit.s_max]
    body = inside[inside < fit.s_min]
    n = len(inside)
    rng = np.random.default_rng(seed)
    exceed = failed = 0
    for _ in range(n_bootstrap):
        try:
            if fit.s_min_method == "ks":
                k = int(rng.binomial(n, fit.n_tail / n))
                synth = np.concatenate([rng.choice(body, n - k) if n > k else np.empty(0),
                                        fit.ppf(rng.random(k))])
                refit = fit_power_law(synth, s_max=fit.s_max, min_tail=min_tail, max_candidates=max_candidates)
            else:
                refit = fit_power_law(fit.ppf(rng.random(fit.n_tail)), s_min=fit.s_min, s_max=fit.s_max)
        except InvalidParameterError:
            failed += 1
            continue
        exceed += refit.ks_distance >= fit.ks_distance
    done = n_bootstrap - failed
    return GoodnessOfFit(p_value=exceed / done if done else math.nan, ks_distance=fit.ks_distance,
                         n_bootstrap=n_bootstrap, n_failed=failed, seed=int(seed),
                         s_min_method=fit.s_min_method)


# --- the rivals: exponential and lognormal on [s_min, s_max] ---------------------------------

def _tail(values, s_min: float, s_max: float, where: str) -> np.ndarray:
    if not (np.isfinite(s_min) and s_min > 0 and s_max > s_min):
        raise InvalidParameterError(f"{where}: need 0 < s_min < s_max, got s_min = {s_min!r}, s_max = {s_max!r}")
    s = _as_sizes(values, "values")
    tail = s[(s >= s_min) & (s <= s_max)]
    if len(tail) < 2 or tail.min() == tail.max():
        raise InvalidParameterError(
            f"{where}: {len(tail)} value(s) in [s_min, s_max] = [{s_min}, {s_max}], not two distinct; no fit")
    return tail


@dataclass(frozen=True)
class ExponentialFit:
    """MLE of p(s) ∝ exp(-rate (s - s_min)) on [s_min, s_max] (:func:`fit_exponential`).

    ``rate`` in inverse units of the values (any sign when s_max is finite); ``log_likelihood``
    is the sum over the ``n_tail`` values in range.
    """

    rate: float
    s_min: float
    s_max: float
    n_tail: int
    log_likelihood: float

    def log_pdf(self, s: np.ndarray) -> np.ndarray:
        """Log of the fitted density at ``s`` (-inf outside [s_min, s_max])."""
        s = np.asarray(s, dtype=float)
        logp = -self.rate * (s - self.s_min) - _log_norm(self.rate, self.s_max - self.s_min)
        return np.where((s >= self.s_min) & (s <= self.s_max), logp, -np.inf)

    def pdf(self, s: np.ndarray) -> np.ndarray:
        """The fitted density at ``s`` (0 outside [s_min, s_max])."""
        return np.exp(self.log_pdf(s))


def fit_exponential(values, *, s_min: float, s_max: float = np.inf) -> ExponentialFit:
    """Maximum-likelihood exponential on [s_min, s_max] (the values outside are ignored).

    The rate solves the same truncated-exponential equation as the power-law exponent, in
    v = s - s_min instead of ln(s / s_min). Example: 5000 values ``1 + rng.exponential(2.0, 5000)``
    give ``fit_exponential(v, s_min=1).rate`` ≈ 0.5 ± 0.007.
    """
    tail = _tail(values, s_min, s_max, "fit_exponential")
    width = s_max - s_min
    rate = float(_solve_beta(np.array([np.mean(tail - s_min)]), width)[0])
    fit = ExponentialFit(rate=rate, s_min=float(s_min), s_max=float(s_max), n_tail=len(tail),
                         log_likelihood=math.nan)
    return replace(fit, log_likelihood=float(fit.log_pdf(tail).sum()))


def _erfcx(x: float) -> float:
    """exp(x^2) erfc(x) for x >= 0: math.erfc below 25, the asymptotic series above (error < 1e-20)."""
    if x < 25.0:
        return math.exp(x * x) * math.erfc(x)
    y = 1.0 / (2.0 * x * x)
    term = total = 1.0
    for k in range(1, 8):
        term *= -(2 * k - 1) * y
        total += term
    return total / (x * math.sqrt(math.pi))


def _log_norm_gauss(b1: float, b2: float, width: float) -> float:
    """ln of the integral of exp(b1 w - b2 w^2) over w in [0, width], b2 >= 0 (width may be inf).

    inf when the integral diverges. With sigma = 1/sqrt(2 b2), m = b1 sigma^2 and
    z = (w - m)/sigma it is ln(sigma sqrt(2 pi)) + m^2/(2 sigma^2) + ln(Phi(z1) - Phi(z0)); the
    difference of Phi is taken on the side where it does not cancel, and the large exponents
    are combined before exponentiating (erfcx).
    """
    if b2 <= 0.0:
        if not math.isfinite(width) and b1 >= 0.0:
            return math.inf
        return float(_log_norm(-b1, width))
    if math.isfinite(width) and b2 * width * width < 1e-8:
        # near the power law the erfcx difference below cancels; expand instead:
        # ln Z = ln Z0 - b2 E0[w^2] + O((b2 width^2)^2), E0 under exp(b1 w) on [0, width]
        x = np.array(-b1 * width)
        return float(_log_norm(-b1, width) - b2 * width * width * (_v(x) + _h(x) ** 2))
    sigma = 1.0 / math.sqrt(2.0 * b2)
    m = b1 * sigma * sigma
    base = math.log(sigma) + _LOG_SQRT_2PI
    z0 = -m / sigma
    if z0 >= 0.0:  # the peak at or left of 0: both ends on the right-hand side of the Gaussian
        far = 0.0 if not math.isfinite(width) else (
            _erfcx((width - m) / sigma / _SQRT2) * math.exp(-b2 * width * (width - 2.0 * m)))
        diff = _erfcx(z0 / _SQRT2) - far
        return base + math.log(0.5) + math.log(diff) if diff > 0 else -math.inf
    if math.isfinite(width) and m >= width:  # the peak right of the range: mirror image
        far = _erfcx(m / sigma / _SQRT2) * math.exp(-b2 * width * (2.0 * m - width))
        diff = _erfcx((m - width) / sigma / _SQRT2) - far
        return (base + b2 * width * (2.0 * m - width) + math.log(0.5) + math.log(diff)) if diff > 0 else -math.inf
    upper = 1.0 if not math.isfinite(width) else math.erf((width - m) / sigma / _SQRT2)
    return base + b2 * m * m + math.log(0.5 * (upper + math.erf(m / sigma / _SQRT2)))


def _nelder_mead(f: Callable[[np.ndarray], float], x0: np.ndarray, step: np.ndarray, *,
                 xtol: float = 1e-11, ftol: float = 1e-14, max_iter: int = 4000) -> tuple[np.ndarray, float]:
    """Minimise ``f`` from ``x0`` (standard coefficients 1, 2, 1/2, 1/2); returns (x, f(x))."""
    pts = np.vstack([x0, x0 + np.diag(step)])
    vals = np.array([f(p) for p in pts])
    for _ in range(max_iter):
        order = np.argsort(vals)
        pts, vals = pts[order], vals[order]
        if (np.max(np.abs(pts[1:] - pts[0])) <= xtol * max(1.0, float(np.max(np.abs(pts[0]))))
                and vals[-1] - vals[0] <= ftol * max(1.0, abs(vals[0]))):
            break
        centre = pts[:-1].mean(axis=0)
        xr = centre + (centre - pts[-1])
        fr = f(xr)
        if fr < vals[0]:
            xe = centre + 2.0 * (centre - pts[-1])
            fe = f(xe)
            pts[-1], vals[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < vals[-2]:
            pts[-1], vals[-1] = xr, fr
        else:
            xc = centre + 0.5 * ((xr if fr < vals[-1] else pts[-1]) - centre)
            fc = f(xc)
            if fc < min(fr, vals[-1]):
                pts[-1], vals[-1] = xc, fc
            else:
                pts[1:] = pts[0] + 0.5 * (pts[1:] - pts[0])
                vals[1:] = [f(p) for p in pts[1:]]
    best = int(np.argmin(vals))
    return pts[best], float(vals[best])


def _minimise(f: Callable[[np.ndarray], float], starts: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """Nelder–Mead from each start, each restarted from its best point until it stops improving."""
    best_x, best_f = starts[0], math.inf
    for x in starts:
        fx = math.inf
        for _ in range(20):
            x, f_new = _nelder_mead(f, x, np.maximum(0.05 * np.abs(x), 0.05))
            if f_new >= fx - 1e-14 * max(1.0, abs(fx)):
                fx = min(fx, f_new)
                break
            fx = f_new
        if fx < best_f:
            best_x, best_f = x, fx
    return best_x, best_f


@dataclass(frozen=True)
class LognormalFit:
    """MLE of the lognormal on [s_min, s_max] (:func:`fit_lognormal`).

    ``mu`` and ``sigma`` are the mean and standard deviation of ln s of the untruncated law
    (ln of the units of the values). ``at_power_law_limit``: the maximum lies at sigma = inf,
    where the law is the power law with exponent ``1 - a1`` (then mu = -inf, sigma = inf).
    ``a1``, ``a2`` are the natural parameters in u = ln(s / s_min) (module docstring).
    """

    mu: float
    sigma: float
    s_min: float
    s_max: float
    n_tail: int
    log_likelihood: float
    at_power_law_limit: bool
    a1: float
    a2: float

    def log_pdf(self, s: np.ndarray) -> np.ndarray:
        """Log of the fitted density at ``s`` (-inf outside [s_min, s_max])."""
        s = np.asarray(s, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.log(s / self.s_min)
            norm = _log_norm_gauss(self.a1, self.a2, math.log(self.s_max / self.s_min))
            logp = self.a1 * u - self.a2 * u * u - norm - np.log(s)
        return np.where((s >= self.s_min) & (s <= self.s_max), logp, -np.inf)

    def pdf(self, s: np.ndarray) -> np.ndarray:
        """The fitted density at ``s`` (0 outside [s_min, s_max])."""
        return np.exp(self.log_pdf(s))


def fit_lognormal(values, *, s_min: float, s_max: float = np.inf) -> LognormalFit:
    """Maximum-likelihood lognormal on [s_min, s_max] (the values outside are ignored).

    Nelder–Mead in the natural parameters, where the log-likelihood is concave (module
    docstring); a maximum at the power-law boundary is reported as ``at_power_law_limit``.
    Example: 20000 values ``np.exp(rng.normal(0, 1, ...))`` kept in [0.5, 20] give
    ``fit_lognormal(v, s_min=0.5, s_max=20)`` with mu ≈ 0 and sigma ≈ 1 (±0.02).
    """
    tail = _tail(values, s_min, s_max, "fit_lognormal")
    n = len(tail)
    u = np.log(tail / s_min)
    c = float(u.std()) or float(u.mean())
    w = u / c
    m1, m2 = float(w.mean()), float((w * w).mean())
    width = math.log(s_max / s_min) / c

    def objective(x: np.ndarray) -> float:  # minus the mean log-likelihood in w, up to constants
        b1, b2 = float(x[0]), float(x[1]) ** 2
        val = b2 * m2 - b1 * m1 + _log_norm_gauss(b1, b2, width)
        return val if math.isfinite(val) else math.inf

    beta_w = float(_solve_beta(np.array([m1]), width)[0])  # the power law, b2 = 0
    var_w = m2 - m1 * m1
    starts = [np.array([-beta_w, 0.3]), np.array([m1 / var_w, math.sqrt(0.5 / var_w)])]
    x, fx = _minimise(objective, starts)
    f_pl = objective(np.array([-beta_w, 0.0]))
    limit = not fx < f_pl - 1e-12 * max(1.0, abs(f_pl))
    b1, b2 = (-beta_w, 0.0) if limit else (float(x[0]), float(x[1]) ** 2)
    a1, a2 = b1 / c, b2 / (c * c)
    if limit:
        mu, sigma = -math.inf, math.inf
    else:
        sigma = 1.0 / math.sqrt(2.0 * a2)
        mu = math.log(s_min) + a1 * sigma * sigma
    fit = LognormalFit(mu=mu, sigma=sigma, s_min=float(s_min), s_max=float(s_max), n_tail=n,
                       log_likelihood=math.nan, at_power_law_limit=limit, a1=a1, a2=a2)
    return replace(fit, log_likelihood=float(fit.log_pdf(tail).sum()))


@dataclass(frozen=True)
class LikelihoodRatio:
    """Vuong test of the power law against ``alternative`` on the fit's tail (:func:`likelihood_ratio`).

    ``log_ratio`` = sum of ln p_pl - ln p_alt over the ``n`` tail values (> 0 favours the power
    law), ``R`` the normalised ratio, ``p`` its two-sided p-value; ``p_nested`` the boundary
    test of the nested lognormal (NaN for the exponential). ``fit`` is the alternative's fit.
    """

    alternative: str
    log_ratio: float
    R: float
    p: float
    p_nested: float
    n: int
    fit: ExponentialFit | LognormalFit


#: The rival laws :func:`likelihood_ratio` knows.
ALTERNATIVES = ("exponential", "lognormal")


def likelihood_ratio(values, fit: PowerLawFit, alternative: str = "exponential") -> LikelihoodRatio:
    """Likelihood-ratio (Vuong) test of ``fit`` against an ``"exponential"`` or ``"lognormal"``.

    The alternative is fitted by maximum likelihood on the same [s_min, s_max] as ``fit``, to
    the same values (module docstring). Example: for 3000 values from P(s) ∝ s^-2.5 on [1, inf),
    ``likelihood_ratio(s, fit_power_law(s, s_min=1), "exponential")`` gives R of 3–7 and p < 0.001.
    """
    if not isinstance(fit, PowerLawFit):
        raise InvalidTypeError(f"likelihood_ratio: fit must be a PowerLawFit, got {type(fit)}")
    if alternative not in ALTERNATIVES:
        raise InvalidParameterError(
            f"likelihood_ratio: alternative = {alternative!r}; use one of {list(ALTERNATIVES)}")
    tail = _tail(values, fit.s_min, fit.s_max, "likelihood_ratio")
    alt: ExponentialFit | LognormalFit
    if alternative == "exponential":
        alt = fit_exponential(tail, s_min=fit.s_min, s_max=fit.s_max)
    else:
        alt = fit_lognormal(tail, s_min=fit.s_min, s_max=fit.s_max)
    d = fit.log_pdf(tail) - alt.log_pdf(tail)
    n = len(d)
    total = float(d.sum())
    sd = float(d.std())
    same = isinstance(alt, LognormalFit) and alt.at_power_law_limit
    if same or not sd > 1e-12 * max(1.0, float(np.mean(np.abs(fit.log_pdf(tail))))):
        r, p = 0.0, 1.0
    else:
        r = total / (sd * math.sqrt(n))
        p = math.erfc(abs(r) / _SQRT2)
    p_nested = math.nan
    if isinstance(alt, LognormalFit):
        gain = max(-total, 0.0)
        p_nested = 0.5 * math.erfc(math.sqrt(gain)) if gain > 0 and not same else 1.0
    return LikelihoodRatio(alternative=alternative, log_ratio=0.0 if same else total, R=r, p=p,
                           p_nested=p_nested, n=n, fit=alt)


# --- one quantity: distribution, fit, goodness of fit, rivals --------------------------------

@dataclass(frozen=True)
class TailStatistics:
    """Distribution and power-law analysis of one quantity (:func:`tail_statistics`).

    ``n_values`` positive values were analysed, ``n_excluded`` non-positive ones dropped.
    ``fit``, ``goodness``, ``vs_exponential`` and ``vs_lognormal`` are None when no fit could
    be made (``note`` says why) or, for ``goodness``, when ``n_bootstrap`` = 0.
    """

    quantity: str
    n_values: int
    n_excluded: int
    distribution: pl.DataFrame
    fit: PowerLawFit | None
    goodness: GoodnessOfFit | None
    vs_exponential: LikelihoodRatio | None
    vs_lognormal: LikelihoodRatio | None
    note: str

    def row(self) -> dict[str, Any]:
        """The numbers of the analysis as one dict (None where there is no fit)."""
        fit, gof, ex, ln = self.fit, self.goodness, self.vs_exponential, self.vs_lognormal
        return {
            "quantity": self.quantity, "n_values": self.n_values, "n_excluded": self.n_excluded,
            "tau": None if fit is None else fit.tau, "tau_err": None if fit is None else fit.tau_err,
            "s_min": None if fit is None else fit.s_min, "s_max": None if fit is None else fit.s_max,
            "n_fit": None if fit is None else fit.n_tail,
            "ks_distance": None if fit is None else fit.ks_distance,
            "s_min_method": None if fit is None else fit.s_min_method,
            "p_bootstrap": None if gof is None else gof.p_value,
            "n_bootstrap": None if gof is None else gof.n_bootstrap,
            "lr_exp_R": None if ex is None else ex.R, "lr_exp_p": None if ex is None else ex.p,
            "lr_lognormal_R": None if ln is None else ln.R, "lr_lognormal_p": None if ln is None else ln.p,
            "lr_lognormal_p_nested": None if ln is None else ln.p_nested,
            "note": self.note,
        }


def tail_statistics(values, *, quantity: str = "value", s_min: float | None = None,
                    s_max: float = np.inf, histogram_values=None, drop_nonpositive: bool = False,
                    min_tail: int = DEFAULT_MIN_TAIL, max_candidates: int = DEFAULT_MAX_CANDIDATES,
                    n_bootstrap: int = DEFAULT_N_BOOTSTRAP, seed: int = DEFAULT_SEED,
                    bins_per_decade: int = DEFAULT_BINS_PER_DECADE) -> TailStatistics:
    """Log-binned density, power-law fit, bootstrap p and both likelihood-ratio tests of ``values``.

    Parameters
    ----------
    values : array-like or polars.Series
        The values to fit (finite; > 0 unless ``drop_nonpositive``).
    quantity : str
        Its name, for tables.
    s_min, s_max, min_tail, max_candidates
        As in :func:`fit_power_law` (s_min default: the KS choice).
    histogram_values : array-like, optional
        Values of the log-binned ``distribution`` (default ``values``): e.g. all slip sizes
        while the fit sees only the microslips.
    drop_nonpositive : bool, default False
        Drop values <= 0 (counted in ``n_excluded``) instead of raising.
    n_bootstrap, seed
        Of :func:`power_law_p_value`; ``n_bootstrap = 0`` skips it.
    bins_per_decade : int, default 5
        Of :func:`size_distribution`.

    Example: ``tail_statistics(sizes, quantity="size", s_max=0.5, n_bootstrap=200)``.
    """
    n_bootstrap = _check_count(n_bootstrap, "n_bootstrap", "tail_statistics", 0)
    arr = np.asarray(values.to_numpy() if isinstance(values, pl.Series) else values, dtype=float)
    excluded = 0
    if drop_nonpositive:
        if arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise InvalidParameterError(f"tail_statistics: {quantity} must be a 1-d array of finite values")
        excluded = int(np.sum(arr <= 0))
        arr = arr[arr > 0]
    arr = _as_sizes(arr, quantity)
    hist = arr if histogram_values is None else _as_sizes(histogram_values, f"{quantity} histogram values")
    inside = arr[arr <= s_max]
    in_range = inside if s_min is None else inside[inside >= s_min]
    fit = gof = ex = ln = None
    note = "ok"
    if s_min is None and len(inside) < min_tail:
        note = f"{len(inside)} value(s) <= s_max, fewer than min_tail = {min_tail} needed to choose s_min"
    elif len(in_range) < 2:
        note = f"{len(in_range)} value(s) in [s_min, s_max]; no fit"
    else:
        try:
            fit = fit_power_law(arr, s_min=s_min, s_max=s_max, min_tail=min_tail, max_candidates=max_candidates)
        except InvalidParameterError as err:
            note = str(err)
    if fit is not None:
        if n_bootstrap:
            gof = power_law_p_value(arr, fit, n_bootstrap=n_bootstrap, seed=seed, min_tail=min_tail,
                                    max_candidates=max_candidates)
        ex = likelihood_ratio(arr, fit, "exponential")
        ln = likelihood_ratio(arr, fit, "lognormal")
    return TailStatistics(quantity=quantity, n_values=len(arr), n_excluded=excluded,
                          distribution=size_distribution(hist, bins_per_decade=bins_per_decade),
                          fit=fit, goodness=gof, vs_exponential=ex, vs_lognormal=ln, note=note)


# --- the large-slip bump ---------------------------------------------------------------------

@dataclass(frozen=True)
class Bump:
    """The large-slip bump (:func:`large_slip_bump`): sizes >= ``large_size`` among ``n_events``.

    ``position`` is the median large-slip size (d), ``event_fraction`` the fraction of events
    that are large, ``slip_fraction`` the fraction of the summed size they carry; each ``*_err``
    is the bootstrap standard deviation over ``n_bootstrap`` resamples of the events (NaN
    without resamples or, for ``position``, without large slips). Lower bounds: see the module
    docstring.
    """

    large_size: float
    n_events: int
    n_large: int
    position: float
    position_err: float
    event_fraction: float
    event_fraction_err: float
    slip_fraction: float
    slip_fraction_err: float
    n_bootstrap: int
    seed: int
    position_method: str = "median"
    error_method: str = "bootstrap"


def _bump_numbers(s: np.ndarray, large_size: float) -> tuple[float, float, float]:
    big = s[s >= large_size]
    position = float(np.median(big)) if len(big) else math.nan
    return position, len(big) / len(s), float(big.sum() / s.sum())


def large_slip_bump(sizes, *, large_size: float = DEFAULT_LARGE_SIZE, n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
                    seed: int = DEFAULT_SEED) -> Bump:
    """Position (median size, d) and weight of the large-slip bump, with bootstrap errors.

    ``sizes`` are those of all complete events (d, > 0); large means >= ``large_size`` (d,
    default :data:`~granfault.fault.slips.DEFAULT_LARGE_SIZE`). Example: 500 microslips and 100
    large slips of sizes ``np.exp(rng.normal(np.log(8), 0.3, 100))`` give position ≈ 8 ± 0.3,
    event fraction 1/6 ± 0.015.
    """
    if not (np.isfinite(large_size) and large_size > 0):
        raise InvalidParameterError(f"large_slip_bump: large_size = {large_size!r}; it must be finite and > 0")
    n_bootstrap = _check_count(n_bootstrap, "n_bootstrap", "large_slip_bump", 0)
    s = _as_sizes(sizes)
    n = len(s)
    if n == 0:
        nan = math.nan
        return Bump(float(large_size), 0, 0, nan, nan, nan, nan, nan, nan, n_bootstrap, int(seed))
    position, frac, slip = _bump_numbers(s, large_size)
    errs = [math.nan] * 3
    if n_bootstrap:
        rng = np.random.default_rng(seed)
        boot = np.array([_bump_numbers(s[rng.integers(0, n, n)], large_size) for _ in range(n_bootstrap)])
        with np.errstate(invalid="ignore"):
            errs = [float(np.nanstd(col, ddof=1)) if np.sum(np.isfinite(col)) > 1 else math.nan
                    for col in boot.T]
    return Bump(large_size=float(large_size), n_events=n, n_large=int(np.sum(s >= large_size)),
                position=position, position_err=errs[0], event_fraction=frac, event_fraction_err=errs[1],
                slip_fraction=slip, slip_fraction_err=errs[2], n_bootstrap=n_bootstrap, seed=int(seed))


# --- a catalogue (or several, pooled) --------------------------------------------------------

@dataclass(frozen=True)
class SlipStatistics:
    """Everything :func:`slip_statistics` computes for one catalogue or a pool of catalogues.

    ``sizes``: all complete sizes in the distribution, the power law on the microslips
    (< ``large_size``, s_max = large_size); ``bump``; ``waiting``: times between consecutive
    complete slips; ``waiting_large``: between consecutive complete large slips;
    ``stress_drops``: the positive stress drops of complete slips (k_d/d).
    """

    n_catalogues: int
    n_events: int
    n_incomplete: int
    large_size: float
    sizes: TailStatistics
    bump: Bump
    waiting: TailStatistics
    waiting_large: TailStatistics
    stress_drops: TailStatistics

    def row(self, label: str = "") -> pl.DataFrame:
        """One row: counts, the size fit (with goodness of fit and both tests) and the bump."""
        r = self.sizes.row()
        b = self.bump
        row: dict[str, Any] = {"label": label, "n_catalogues": self.n_catalogues, "n_events": self.n_events,
                               "n_incomplete": self.n_incomplete, "n_micro": self.n_events - b.n_large}
        row |= {k: v for k, v in r.items() if k not in ("quantity", "n_values", "n_excluded")}
        row |= {"large_size": b.large_size, "n_large": b.n_large, "bump_position": b.position,
                "bump_position_err": b.position_err, "bump_event_fraction": b.event_fraction,
                "bump_event_fraction_err": b.event_fraction_err, "bump_slip_fraction": b.slip_fraction,
                "bump_slip_fraction_err": b.slip_fraction_err}
        return pl.DataFrame([row], schema=_schema(row), orient="row")

    def tails_table(self, label: str = "") -> pl.DataFrame:
        """One row per quantity (size, waiting_time, waiting_time_large, stress_drop)."""
        rows = [{"label": label} | t.row()
                for t in (self.sizes, self.waiting, self.waiting_large, self.stress_drops)]
        return pl.DataFrame(rows, schema=_schema(rows[0]), orient="row")


_STRINGS = ("label", "quantity", "s_min_method", "note")


def _schema(row: Mapping[str, Any]) -> dict[str, Any]:
    return {k: pl.String if k in _STRINGS else pl.Int64 if k.startswith("n_") else pl.Float64 for k in row}


def _catalogues(slips) -> list[pl.DataFrame]:
    cats = [slips] if isinstance(slips, pl.DataFrame) else list(slips)
    if not cats:
        raise InvalidParameterError("slip_statistics: no catalogue given")
    for cat in cats:
        _require(cat, ("t_start", "size", "stress_drop", "complete"), "slip_statistics")
    return cats


def slip_statistics(slips: pl.DataFrame | Sequence[pl.DataFrame], *, large_size: float = DEFAULT_LARGE_SIZE,
                    s_min: float | None = None, min_tail: int = DEFAULT_MIN_TAIL,
                    max_candidates: int = DEFAULT_MAX_CANDIDATES, n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
                    seed: int = DEFAULT_SEED, bins_per_decade: int = DEFAULT_BINS_PER_DECADE) -> SlipStatistics:
    """Sizes, bump, inter-event times and stress drops of a catalogue, or of several pooled.

    Parameters
    ----------
    slips : polars.DataFrame or sequence of them
        Catalogue(s) from :func:`detect_slips`; several (seeds of one parameter set) are pooled
        (inter-event times within each catalogue).
    large_size : float, default 0.5
        Micro/large threshold, d (:data:`~granfault.fault.slips.DEFAULT_LARGE_SIZE`).
    s_min : float, optional
        Lower cutoff of the size fit, d; default the KS choice. The inter-event times and stress
        drops always use the KS choice (and s_max = inf).
    min_tail, max_candidates, n_bootstrap, seed, bins_per_decade
        As in :func:`tail_statistics`.

    Only complete events enter (sizes > 0). Example::

        cat = detect_slips(read_timeseries("runs/seed1"))
        slip_statistics(cat, n_bootstrap=500).row("seed 1")
    """
    if not (np.isfinite(large_size) and large_size > 0):
        raise InvalidParameterError(f"slip_statistics: large_size = {large_size!r}; it must be finite and > 0")
    cats = _catalogues(slips)
    done = [c.filter(pl.col("complete") & (pl.col("size") > 0)) for c in cats]
    sizes = np.concatenate([c.get_column("size").to_numpy() for c in done])
    drops = np.concatenate([c.get_column("stress_drop").to_numpy() for c in done])
    waits = np.concatenate([inter_event_times(c) for c in done])
    waits_large = np.concatenate([inter_event_times(c, large_size=large_size) for c in done])
    common: dict[str, Any] = {"min_tail": min_tail, "max_candidates": max_candidates, "n_bootstrap": n_bootstrap,
                              "seed": seed, "bins_per_decade": bins_per_decade}
    return SlipStatistics(
        n_catalogues=len(cats), n_events=len(sizes),
        n_incomplete=sum(c.height - c.filter(pl.col("complete")).height for c in cats),
        large_size=float(large_size),
        sizes=tail_statistics(sizes[sizes < large_size], quantity="size", s_min=s_min, s_max=large_size,
                              histogram_values=sizes, **common),
        bump=large_slip_bump(sizes, large_size=large_size, n_bootstrap=n_bootstrap, seed=seed),
        waiting=tail_statistics(waits, quantity="waiting_time", **common),
        waiting_large=tail_statistics(waits_large, quantity="waiting_time_large", **common),
        stress_drops=tail_statistics(drops, quantity="stress_drop", drop_nonpositive=True, **common))


def summary_table(groups: Mapping[str, pl.DataFrame | Sequence[pl.DataFrame]], *, by_quantity: bool = False,
                  **options: Any) -> pl.DataFrame:
    """One row per group (a catalogue, or a list of catalogues pooled) of :meth:`SlipStatistics.row`.

    ``groups`` maps a label (e.g. ``"seed 1"``, ``"k_d = 1, seeds 1-2"``) to its catalogue(s);
    ``options`` go to :func:`slip_statistics`. With ``by_quantity`` the rows are those of
    :meth:`SlipStatistics.tails_table` instead (four per group). Ready for
    ``write_parquet``/``write_csv`` and :func:`granfault.tables.to_markdown`. Example::

        summary_table({"seed 1": cat1, "seed 2": cat2, "seeds 1+2": [cat1, cat2]}, n_bootstrap=500)
    """
    if not groups:
        raise InvalidParameterError("summary_table: no group given")
    frames = []
    for label, slips in groups.items():
        st = slip_statistics(slips, **options)
        frames.append(st.tails_table(str(label)) if by_quantity else st.row(str(label)))
    return pl.concat(frames, how="vertical")
