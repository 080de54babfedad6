"""Analysis of replica response tables: Π(t), the time advance Δt_a(ω), ω_max vs ω_AF, χ_α(t).

Input tables are those of :mod:`granfault.replicas.scan` (schemas ``RESPONSE_SCHEMA`` and
``SUSCEPTIBILITY_SCHEMA`` there). Pure numpy/polars.

Time advance (review §4c): Δt_a is defined by Δx(t_s − Δt_a) = f · Δx_slip(t_s), f = 0.2.
**Choices** made here:

- Δx_slip(t_s) is the size of the target slip in the catalogue (``slip_size``: plate
  displacement between the quiet samples bracketing the slip, see
  :mod:`granfault.fault.slips`).
- Δx is signed (a slip moves the plate to +x; a perturbation that pushes it back does not
  anticipate the slip).
- On the grid of leads L = t_s − t, Δt_a is the *largest* lead at which Δx ≥ f·Δx_slip (the
  earliest branch time from which the perturbation anticipates the slip), refined by linear
  interpolation of Δx(L) towards the next larger lead on the grid (where Δx is below the
  threshold). If no lead reaches the threshold, Δt_a = 0. If the largest lead of the grid
  reaches it, Δt_a is that lead and ``censored`` is True (the grid is too short).

ω_max (Fig. 9 bottom): the ω of the largest Δt_a for a kind; when several ω share the largest
value (a plateau on the grid), ω_max is their geometric mean (a choice).

AF frequency, Eq. 4.1: ω_AF = (π/W) sqrt(k_n / (6 ρ d)). **Choice:** ρ = 6/π, the mass density of
the grains (m = 1 per sphere of diameter d = 1), and W the nominal gouge width
``FaultParams.width``. This gives ω_AF = 1.32π for W = 10, k_n = 2000, within 6–12 % of the
review's 1.4π–1.5π (which correspond to ρ ≈ 1.70 and 1.48); the scaling ω_AF ∝ sqrt(k_n)/W
does not depend on ρ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = [
    "ADVANCE_FRACTION",
    "GROUP",
    "LEAD_BANDS",
    "LINEAR_TOLERANCE",
    "PEAK_SIGMAS",
    "RHO_GRAIN",
    "advance_by_slip",
    "advance_stats",
    "chi_alpha_slope",
    "chi_table",
    "free_mass_response",
    "linear_alphas",
    "linearity_table",
    "omega_af_eq41",
    "omega_max",
    "omega_max_vs_af",
    "peak_frequency",
    "peaks",
    "pi_selectivity",
    "pi_table",
    "select_linear",
    "time_advance",
]

#: Mass density of the grains, m/(π d³/6) with m = d = 1: the ρ used in Eq. 4.1 (a choice).
RHO_GRAIN = 6.0 / math.pi
#: Fraction f of the slip size in the definition of the time advance (review §4c).
ADVANCE_FRACTION = 0.2

GROUP = ["kind", "alpha", "omega", "tau", "t_obs"]


def omega_af_eq41(*, width: float, kn: float, rho: float = RHO_GRAIN, d: float = 1.0) -> float:
    """ω_AF = (π/W) sqrt(k_n/(6 ρ d)) (review Eq. 4.1); ρ default 6/π (see the module doc)."""
    for name, v in (("width", width), ("kn", kn), ("rho", rho), ("d", d)):
        if not (math.isfinite(v) and v > 0):
            raise InvalidParameterError(f"invalid parameter `{name}`: must be > 0, got {v}")
    return math.pi / width * math.sqrt(kn / (6.0 * rho * d))


def peak_frequency(omega: np.ndarray, power: np.ndarray, *, band: tuple[float, float] = (0.3, 60.0)) -> float:
    """The ω of the largest ``power`` within ``band`` (rad per time unit), refined by a parabola
    through the peak and its neighbours."""
    omega, power = np.asarray(omega, float), np.asarray(power, float)
    m = np.flatnonzero((omega >= band[0]) & (omega <= band[1]))
    if len(m) == 0:
        raise InvalidParameterError(f"invalid parameter `band`: no frequency in {band}")
    k = m[np.argmax(power[m])]
    if 0 < k < len(power) - 1:
        y0, y1, y2 = power[k - 1], power[k], power[k + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            shift = min(0.5, max(-0.5, 0.5 * (y0 - y2) / den))
            return float(omega[k] + shift * (omega[k + 1] - omega[k]))
    return float(omega[k])


def pi_table(table: pl.DataFrame) -> pl.DataFrame:
    """Π(t) / Σ(t) curves: the response table sorted by kind, α, ω, τ and lead."""
    return table.sort(GROUP + ["lead"])


def _advance(leads: np.ndarray, dx: np.ndarray, threshold: float) -> tuple[float, bool]:
    order = np.argsort(leads)
    L, y = leads[order], dx[order]
    above = np.flatnonzero(y >= threshold)
    if len(above) == 0:
        return 0.0, False
    k = above[-1]
    if k == len(L) - 1:
        return float(L[k]), True
    # interpolate between (L[k], y[k] >= thr) and (L[k+1], y[k+1] < thr)
    frac = (y[k] - threshold) / (y[k] - y[k + 1])
    return float(L[k] + frac * (L[k + 1] - L[k])), False


def time_advance(table: pl.DataFrame, *, fraction: float = ADVANCE_FRACTION,
                 slip_size: float | None = None) -> pl.DataFrame:
    """Δt_a for every (kind, α, ω, τ, t_obs) of a response table (see the module docstring).

    ``slip_size`` overrides the table's ``slip_size`` column. Returns columns kind, alpha, omega,
    tau, t_obs, dt_a, censored, threshold, n_leads, max_dx.
    """
    if not (0 < fraction <= 1):
        raise InvalidParameterError(f"invalid parameter `fraction`: must be in (0, 1], got {fraction}")
    size = slip_size
    if size is None:
        sizes = table["slip_size"].unique().to_list()
        if len(sizes) != 1 or not math.isfinite(sizes[0]):
            raise InvalidParameterError(
                "invalid parameter `slip_size`: the table holds no single finite slip size (several slips or "
                "none given to the scan); pass slip_size or filter one slip")
        size = sizes[0]
    thr = fraction * size
    rows = []
    for key, g in table.group_by(GROUP, maintain_order=True):
        dta, cens = _advance(g["lead"].to_numpy(), g["dx"].to_numpy(), thr)
        rows.append(dict(zip(GROUP, key), dt_a=dta, censored=cens, threshold=thr, n_leads=g.height,
                         max_dx=float(np.max(g["dx"].to_numpy()))))
    return pl.DataFrame(rows).sort(GROUP)


def omega_max(advance: pl.DataFrame) -> pl.DataFrame:
    """ω_max per (kind, α, τ, t_obs): the ω of the largest Δt_a (ties: geometric mean)."""
    rows = []
    for key, g in advance.group_by(["kind", "alpha", "tau", "t_obs"], maintain_order=True):
        d = g["dt_a"].to_numpy()
        w = g["omega"].to_numpy()
        best = d.max()
        if best <= 0:
            wm = math.nan
        else:
            wm = float(np.exp(np.mean(np.log(w[d == best]))))
        rows.append(dict(zip(["kind", "alpha", "tau", "t_obs"], key), omega_max=wm, dt_a_max=float(best),
                         n_at_max=int((d == best).sum())))
    return pl.DataFrame(rows).sort(["kind", "alpha", "tau", "t_obs"])


def _omega_max_selectivity(table: pl.DataFrame) -> pl.DataFrame:
    """Per (kind, α, τ, t_obs): the ω where the selectivity q(ω) of :func:`pi_selectivity`, pooled
    over all leads, is largest (``omega_max_q``), that largest q (``q_max``) and whether it is a
    peak by :func:`peaks` (``q_max_is_peak``). It defines ω_max where Δt_a is 0 at every ω."""
    sel = pi_selectivity(table, bands=((0.0, math.inf, "all"),))
    best = sel.sort("mean", descending=True).group_by(["kind", "alpha", "tau", "t_obs"]).first()
    return best.select(["kind", "alpha", "tau", "t_obs", pl.col("omega").alias("omega_max_q"),
                        pl.col("mean").alias("q_max"), pl.col("is_peak").alias("q_max_is_peak")])


def omega_max_vs_af(tables: Sequence[tuple[pl.DataFrame, dict[str, Any]]], *, rho: float = RHO_GRAIN,
                    fraction: float = ADVANCE_FRACTION) -> pl.DataFrame:
    """ω_max against ω_AF (Eq. 4.1 with ``rho``) for scans of several faults (Fig. 9 bottom).

    Each item is ``(table, metadata)`` as :func:`granfault.tables.read_parquet` returns; W and
    k_n come from ``metadata["params"]``, the measured ω_AF (if the scan measured it) from
    ``metadata["omega_af_measured"]``, the measured gap from ``metadata["gap"]``. A table of
    several slips gives ω_max of the mean Δt_a over them (:func:`advance_stats`), and
    ``omega_max_q`` the ω of the strongest response relative to the other ω
    (:func:`pi_selectivity` pooled over leads), which stays defined when Δt_a = 0 everywhere.
    """
    rows = []
    for df, meta in tables:
        p = meta.get("params", {})
        if "width" not in p or "kn" not in p:
            raise InvalidParameterError("invalid parameter `tables`: a table's metadata lacks params.width/kn")
        # several slips: ω_max of the mean Δt_a over them
        adv = advance_stats(advance_by_slip(df, fraction=fraction)).rename({"mean": "dt_a"})
        wm = omega_max(adv).join(_omega_max_selectivity(df), on=["kind", "alpha", "tau", "t_obs"], how="left")
        for r in wm.iter_rows(named=True):
            rows.append({"width": float(p["width"]), "kn": float(p["kn"]),
                         "omega_af_eq41": omega_af_eq41(width=p["width"], kn=p["kn"], rho=rho),
                         "omega_af_eq41_gap": omega_af_eq41(width=meta["gap"], kn=p["kn"], rho=rho)
                         if meta.get("gap") else math.nan,
                         "omega_af_measured": float(meta.get("omega_af_measured", math.nan)),
                         "n_slips": df.select(["seed", "slip"]).n_unique(), **r})
    return pl.DataFrame(rows)


def chi_table(table: pl.DataFrame) -> pl.DataFrame:
    """χ_α(t) curves: the susceptibility table sorted by slip, α and lead."""
    return table.sort(["slip", "alpha", "lead"])


# -- linear regime (review §4c(i): Π is α-independent for α < 0.05) -------------------------
#: Relative tolerance within which Π (or Σ) counts as α-independent (the brief's 20 %).
LINEAR_TOLERANCE = 0.2
CURVE = ["kind", "tau", "t_obs"]


def linearity_table(table: pl.DataFrame, *, tol: float = LINEAR_TOLERANCE,
                    floor: float | None = None) -> pl.DataFrame:
    """The linear-regime check: Π_α (or Σ_α) against Π at the smallest α > 0, per (kind, ω, τ).

    For every (seed, slip, kind, ω, τ, t_obs, lead) the relative deviation
    |Π_α − Π_ref| / |Π_ref| is taken, Π_ref the response at the smallest α > 0 of the table;
    leads where |Π_ref| is below ``floor`` (default: 1e-3 of the largest |Π_ref| of that
    (kind, ω, τ)) are left out (a ratio of two round-off numbers says nothing). **Choice:** the
    deviation of a (kind, ω, τ, α) is the *median* over its leads and slips (a lead at which
    the replica is pushed over the slip is nonlinear by nature and would dominate a maximum);
    the maximum is reported beside it. ``linear`` is ``median_dev <= tol``; the reference α
    is linear by definition.

    Returns columns kind, omega, tau, t_obs, alpha, alpha_ref, n, median_dev, max_dev, linear.
    """
    if not tol > 0:
        raise InvalidParameterError(f"invalid parameter `tol`: must be > 0, got {tol}")
    df = table.filter(pl.col("alpha") > 0)
    if df.height == 0:
        raise InvalidParameterError("invalid parameter `table`: no replica with α > 0")
    keys = ["kind", "omega", "tau", "t_obs"]
    site = ["seed", "slip", "lead"]
    ref_alpha = df.group_by(keys).agg(pl.col("alpha").min().alias("alpha_ref"))
    df = df.join(ref_alpha, on=keys)
    ref = (df.filter(pl.col("alpha") == pl.col("alpha_ref"))
           .select(keys + site + [pl.col("response").alias("ref")]))
    df = df.join(ref, on=keys + site)
    scale = df.group_by(keys).agg(pl.col("ref").abs().max().alias("ref_scale"))
    df = df.join(scale, on=keys)
    thr = pl.lit(floor) if floor is not None else 1e-3 * pl.col("ref_scale")
    df = df.filter(pl.col("ref").abs() > thr).with_columns(
        ((pl.col("response") - pl.col("ref")).abs() / pl.col("ref").abs()).alias("dev"))
    out = (df.group_by(keys + ["alpha", "alpha_ref"])
           .agg(pl.len().alias("n"), pl.col("dev").median().alias("median_dev"), pl.col("dev").max().alias("max_dev"))
           .with_columns((pl.col("median_dev") <= tol).alias("linear")))
    return out.sort(keys + ["alpha"])


def linear_alphas(lin: pl.DataFrame) -> pl.DataFrame:
    """Per (kind, τ, t_obs): the largest α such that every α up to it is linear at *every* ω
    of the linearity table (:func:`linearity_table`). Δt_a must use one α per kind across ω
    (the curve Δt_a(ω) compares frequencies), so the selection is the intersection over ω.

    Returns columns kind, tau, t_obs, alpha_linear (NaN: not even the second-smallest α is
    tested; the smallest is then the only usable one), alphas_tested, nonlinear_at (the ω/π of
    the first failure, or None).
    """
    rows = []
    for key, g in lin.group_by(CURVE, maintain_order=True):
        alphas = sorted(g["alpha"].unique().to_list())
        best = alphas[0]
        fail = None
        for a in alphas:
            ga = g.filter(pl.col("alpha") == a)
            if ga["linear"].all():
                best = a
            else:
                bad = ga.filter(~pl.col("linear"))["omega"].to_list()
                fail = [round(w / math.pi, 4) for w in bad]
                break
        rows.append(dict(zip(CURVE, key), alpha_linear=float(best), alphas_tested=len(alphas), nonlinear_at=fail))
    return pl.DataFrame(rows, schema={"kind": pl.String, "tau": pl.Float64, "t_obs": pl.Float64,
                                      "alpha_linear": pl.Float64, "alphas_tested": pl.Int64,
                                      "nonlinear_at": pl.List(pl.Float64)}).sort(CURVE)


def select_linear(table: pl.DataFrame, selection: pl.DataFrame) -> pl.DataFrame:
    """The rows of a response table at the α :func:`linear_alphas` selected for their kind and τ."""
    sel = selection.select(CURVE + [pl.col("alpha_linear").alias("alpha")])
    return table.join(sel, on=CURVE + ["alpha"], how="semi")


# -- statistics over slips and seeds --------------------------------------------------------
def advance_by_slip(table: pl.DataFrame, *, fraction: float = ADVANCE_FRACTION) -> pl.DataFrame:
    """Δt_a (:func:`time_advance`) for each (seed, slip) of a table holding several slips.

    Each slip uses its own Δx_slip. Returns the columns of :func:`time_advance` with seed,
    slip, t_s and slip_size in front.
    """
    parts = []
    for (seed, slip), g in table.group_by(["seed", "slip"], maintain_order=True):
        adv = time_advance(g, fraction=fraction)
        parts.append(adv.with_columns(pl.lit(seed).alias("seed"), pl.lit(slip).alias("slip"),
                                      pl.lit(float(g["t_s"][0])).alias("t_s"),
                                      pl.lit(float(g["slip_size"][0])).alias("slip_size")))
    if not parts:
        raise InvalidParameterError("invalid parameter `table`: empty response table")
    out = pl.concat(parts)
    return out.select(["seed", "slip", "t_s", "slip_size"] + [c for c in out.columns
                                                             if c not in ("seed", "slip", "t_s", "slip_size")]
                      ).sort(["seed", "slip"] + GROUP)


def advance_stats(per_slip: pl.DataFrame) -> pl.DataFrame:
    """Mean and standard error of Δt_a over slips, per (kind, α, ω, τ, t_obs).

    ``sem`` = sample standard deviation (ddof 1) / sqrt(n); NaN for a single slip. A censored
    Δt_a (the grid of leads ended) enters with its lower bound; ``n_censored`` counts them.
    """
    out = (per_slip.group_by(GROUP)
           .agg(pl.len().alias("n"), pl.col("dt_a").mean().alias("mean"),
                (pl.col("dt_a").std(ddof=1) / pl.len().sqrt()).alias("sem"),
                pl.col("censored").sum().alias("n_censored"))
           .with_columns(pl.col("sem").fill_null(math.nan)))
    return out.sort(GROUP)


#: A peak stands above each neighbour by more than this many combined standard errors.
PEAK_SIGMAS = 2.0


def peaks(stats: pl.DataFrame, *, k: float = PEAK_SIGMAS) -> pl.DataFrame:
    """Mark the peaks of mean Δt_a(ω): a point counts when it exceeds *both* neighbours on the
    ω grid by more than ``k`` × sqrt(sem² + sem_neighbour²) (the brief: twice the combined error).

    End points of the grid have one neighbour and are never peaks; a point with an unknown
    error (one slip) is never a peak. Adds columns ``margin`` (the smaller of the two
    differences in units of their combined error) and ``is_peak``.
    """
    parts = []
    for _key, g in stats.group_by(["kind", "alpha", "tau", "t_obs"], maintain_order=True):
        g = g.sort("omega")
        m, s = g["mean"].to_numpy(), g["sem"].to_numpy()
        margin = np.full(len(m), math.nan)
        for i in range(1, len(m) - 1):
            z = []
            for j in (i - 1, i + 1):
                err = math.sqrt(s[i] ** 2 + s[j] ** 2)
                if not math.isfinite(err):
                    z.append(math.nan)  # unknown error (one slip): no peak can be established
                elif err > 0:
                    z.append((m[i] - m[j]) / err)
                else:
                    z.append(math.inf if m[i] > m[j] else -math.inf)
            margin[i] = math.nan if any(math.isnan(v) for v in z) else min(z)
        parts.append(g.with_columns(pl.Series("margin", margin),
                                    pl.Series("is_peak", np.nan_to_num(margin, nan=-np.inf) > k)))
    return pl.concat(parts).sort(GROUP)


# -- frequency selectivity of Π (item (b) of §4c(i)) -----------------------------------------
#: Lead bands (t_s − t) over which :func:`pi_selectivity` pools response curves (a choice:
#: "near" is within the duration of one pulse of τ = 10, "far" is beyond the lead grid's middle).
LEAD_BANDS = ((0.0, 2.0, "near"), (2.0, 10.0, "mid"), (10.0, math.inf, "far"))


def free_mass_response(omega: np.ndarray | float, tau: np.ndarray | float) -> np.ndarray:
    """Displacement at t + τ of a free unit mass at rest pushed by the review's pulse shape
    f(s) = [1 − cos ωs]/2 for 0 ≤ s ≤ τ (P± and σ± all have it): ∫₀^τ (τ − s) f(s) ds =
    τ²/4 − (1 − cos ωτ)/(2ω²). It depends on ω only through the pulse's kinematics: largest
    when ωτ is a multiple of 2π, ∝ ω² for ωτ ≪ 1, → τ²/4 for ωτ ≫ 1. Its ω-profile is what
    the response of a fault with no frequency of its own would show."""
    w = np.asarray(omega, dtype=float)
    return tau**2 / 4 - (1 - np.cos(w * tau)) / (2 * w**2)


def pi_selectivity(table: pl.DataFrame, *, bands: Sequence[tuple[float, float, str]] = LEAD_BANDS) -> pl.DataFrame:
    """How strongly Π(ω) (or Σ(ω)) depends on ω: the review's item (b), Π(t, ω) ≃ 0 away from ω_AF.

    Each response curve — one (seed, slip, lead, kind, α, τ, t_obs) over the ω grid — is
    normalised by its mean over ω of |Π|: q(ω) = |Π(ω)| / mean_ω |Π|. A flat response gives
    q ≈ 1 at every ω; a resonance at ω_AF gives q(ω_AF) ≫ 1 and q ≈ 0 far from it. The curves
    are pooled per lead band (``bands``: (lo, hi, name), lo ≤ lead < hi) and the mean and
    standard error of q over the curves are returned per (band, kind, α, ω, τ, t_obs), with the
    columns ``mean`` and ``sem`` that :func:`peaks` reads, plus ``argmax_share``: the fraction of
    the curves whose largest |Π| falls at this ω, and ``q_free_mass``: the same normalisation of
    :func:`free_mass_response` over the group's ω grid, the ω-profile that the pulse shape alone
    gives (a peak of ``mean`` that ``q_free_mass`` also has is kinematics, not a resonance).
    ``excess`` ± ``excess_sem`` is the signed displacement Δx(ω) − median_ω Δx of the curve (d),
    averaged the same way: a forward (> 0) excess at one ω under both signs of a perturbation
    (P+ and P−) is a weakening that does not follow the sign of the load, which a linear
    response cannot give. Curves with |Π| = 0 at every ω (α = 0) are left out.
    """
    pert = table.filter(pl.col("alpha") > 0)
    curve = ["seed", "slip", "lead", "kind", "alpha", "tau", "t_obs"]
    q = (pert.with_columns(pl.col("response").abs().alias("abs_r"))
         .with_columns((pl.col("abs_r") / pl.col("abs_r").mean().over(curve)).alias("q"),
                       (pl.col("abs_r") == pl.col("abs_r").max().over(curve)).alias("is_max"),
                       (pl.col("dx") - pl.col("dx").median().over(curve)).alias("ex"))
         .filter(pl.col("q").is_finite()))
    parts = []
    for lo, hi, name in bands:
        g = q.filter((pl.col("lead") >= lo) & (pl.col("lead") < hi))
        if g.height == 0:
            continue
        parts.append(g.group_by(GROUP)
                     .agg(pl.len().alias("n"), pl.col("q").mean().alias("mean"),
                          (pl.col("q").std(ddof=1) / pl.len().sqrt()).alias("sem"),
                          pl.col("is_max").mean().alias("argmax_share"),
                          pl.col("ex").mean().alias("excess"),
                          (pl.col("ex").std(ddof=1) / pl.len().sqrt()).alias("excess_sem"))
                     .with_columns(pl.col("sem").fill_null(math.nan), pl.lit(name).alias("band"),
                                   pl.lit(lo).alias("lead_lo"), pl.lit(hi).alias("lead_hi")))
    if not parts:
        raise InvalidParameterError("invalid parameter `table`: no perturbed replica in any lead band")
    out = pl.concat([peaks(p) for p in parts])
    kin = free_mass_response(out["omega"].to_numpy(), out["tau"].to_numpy())
    out = out.with_columns(pl.Series("kin", kin)).with_columns(
        (pl.col("kin") / pl.col("kin").mean().over(["band", "kind", "alpha", "tau", "t_obs"])).alias("q_free_mass")
    ).drop("kin")
    return out.select(["band", "lead_lo", "lead_hi"] + [c for c in out.columns
                                                        if c not in ("band", "lead_lo", "lead_hi")]
                      ).sort(["lead_lo"] + GROUP)


# -- susceptibility: linear response in α ----------------------------------------------------
def chi_alpha_slope(table: pl.DataFrame, *, column: str = "rms_dr") -> pl.DataFrame:
    """Slope of log Δr against log α per (seed, slip, lead): 1 is linear response, 0 a floor
    that does not depend on α (χ ∝ 1/α). ``column``: ``rms_dr`` (backbone grains) or
    ``rms_dr_all``. Needs at least two α > 0 with Δr > 0 per lead; else the slope is NaN."""
    rows = []
    for key, g in table.filter(pl.col("alpha") > 0).group_by(["seed", "slip", "lead"], maintain_order=True):
        g = g.filter(pl.col(column) > 0)
        slope = math.nan
        if g.height >= 2:
            slope = float(np.polyfit(np.log(g["alpha"].to_numpy()), np.log(g[column].to_numpy()), 1)[0])
        rows.append(dict(zip(["seed", "slip", "lead"], key), slope=slope, n_alpha=g.height,
                         slip_size=float(g["slip_size"][0]) if g.height else math.nan,
                         slip_kind=g["slip_kind"][0] if g.height else None))
    return pl.DataFrame(rows).sort(["seed", "slip", "lead"])
