"""Figures of the replica protocols (review Figs. 8 and 9, and χ_α(t) of §2b), from the tables.

Each ``figure_*`` draws on ``fig`` (default None: a new figure outside pyplot, see
:mod:`granfault.figures`) and returns it; ``granfault figure ...`` writes them as PNGs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import polars as pl

from granfault.figures import figure_or_new
from granfault.replicas.response import (
    ADVANCE_FRACTION,
    GROUP,
    RHO_GRAIN,
    advance_by_slip,
    advance_stats,
    omega_max_vs_af,
    peaks,
    pi_selectivity,
    pi_table,
    time_advance,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["LABELS", "departures", "figure_chi", "figure_chi_alpha", "figure_omega_max", "figure_pi",
           "figure_selectivity", "figure_time_advance"]

LABELS = {"P+": r"$P_+$", "P-": r"$P_-$", "sigma+": r"$\sigma_+$", "sigma-": r"$\sigma_-$"}
MARKERS = {"P+": "o", "P-": "s", "sigma+": "^", "sigma-": "v"}


def _plain_log_x(ax, ticks=None) -> None:
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    if ticks is not None and 1 < len(ticks) <= 10:
        ax.set_xticks(sorted(ticks))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def departures(table: pl.DataFrame, meta: dict[str, Any] | None = None) -> list[str]:
    """Where a response scan departs from the review's protocol (§4c(i)), for figure titles:
    Δx read later than t + τ, α at or above the linear bound 0.05, a fault other than the
    paper's (W = 10, k_n = 2000, 10 × 10; the review gives no box size, 10 × 10 is our default)."""
    out = []
    t_obs = sorted(set(table["t_obs"].to_list())) if "t_obs" in table.columns else [0.0]
    if any(t != 0 for t in t_obs):
        out.append("Δx read at t+τ+" + ",".join(f"{t:g}" for t in t_obs) + " (review: t+τ)")
    if "alpha" in table.columns and (table["alpha"] >= 0.05).any():
        out.append("α ≥ 0.05 (review: linear for α < 0.05)")
    p = (meta or {}).get("params") or {}
    if p and (p.get("width") != 10.0 or p.get("kn") != 2000.0 or p.get("lx") != 10.0 or p.get("ly") != 10.0):
        out.append(f"fault {p.get('lx'):g}×{p.get('ly'):g}, W = {p.get('width'):g}, k_n = {p.get('kn'):g} "
                   "(review: W = 10, k_n = 2000)")
    return out


def _departure_title(fig, table, meta, head: str) -> None:
    dep = departures(table, meta)
    fig.suptitle(head + ("\nDEPARTS FROM THE REVIEW: " + "; ".join(dep) if dep else "\nthe review's protocol"),
                 fontsize=8, color="firebrick" if dep else "black")


def figure_pi(table: pl.DataFrame, *, meta: dict[str, Any] | None = None, alpha: float | None = None,
              tau: float | None = None, fig: Figure | None = None) -> Figure:
    """Π±(t) and Σ±(t) against t_s − t for every ω of the table, one panel per kind (Fig. 8).

    ``alpha``/``tau`` select one amplitude/duration (default: per kind the smallest α > 0, and
    the smallest τ of the table).
    """
    from matplotlib import colormaps

    df = pi_table(table)
    n_slips = df.select(["seed", "slip"]).n_unique()
    if n_slips > 1:
        # several slips: the mean over slips at each (kind, α, ω, τ, lead)
        df = df.group_by(GROUP + ["lead"]).agg(pl.col("response").mean()).sort(GROUP + ["lead"])
    tau = float(np.min(df["tau"].to_numpy())) if tau is None else tau
    df = df.filter((pl.col("tau") == tau) & (pl.col("alpha") > 0))
    if alpha is None:
        df = df.filter(pl.col("alpha") == pl.col("alpha").min().over("kind"))
    else:
        df = df.filter(pl.col("alpha") == alpha)
    kinds = [k for k in LABELS if k in df["kind"].unique().to_list()]
    omegas = sorted(df["omega"].unique().to_list())
    cmap = colormaps["viridis"]
    fig = figure_or_new(fig, size=(4.2 * len(kinds), 3.6))
    axes = fig.subplots(1, len(kinds), squeeze=False)
    for ax, kind in zip(axes[0], kinds):
        for i, w in enumerate(omegas):
            g = df.filter((pl.col("kind") == kind) & (pl.col("omega") == w)).sort("lead")
            ax.plot(g["lead"], g["response"], "o-", ms=3, lw=1, color=cmap(i / max(1, len(omegas) - 1)),
                    label=f"{w / math.pi:.2g}π")
        name = "Sigma" if kind.startswith("sigma") else "Pi"
        leads = sorted(df["lead"].unique().to_list())
        _plain_log_x(ax, [round(v, 2) for v in leads] if len(leads) <= 6 else None)
        ax.set_xlabel(r"$t_s - t$")
        ax.set_ylabel((r"$\Sigma$" if name == "Sigma" else r"$\Pi$") + f" ({LABELS[kind]})")
        a_k = df.filter(pl.col("kind") == kind)["alpha"][0]
        ax.set_title(f"{LABELS[kind]}, α = {a_k:g}, τ = {tau:g}")
    axes[0][-1].legend(title="ω", fontsize=6, ncol=2, loc="best")
    head = "response"
    if meta and meta.get("slip"):
        s = meta["slip"]
        head = f"response before slip {s.get('slip')} (t_s = {s.get('t_s'):.1f}, Δx_slip = {s.get('size'):.2f})"
    if n_slips > 1:
        head = f"response: mean over {n_slips} slips (seeds {sorted(table['seed'].unique().to_list())})"
    _departure_title(fig, df, meta, head)  # the rows drawn
    fig.tight_layout()
    return fig


def figure_time_advance(table: pl.DataFrame, *, meta: dict[str, Any] | None = None,
                        fraction: float = ADVANCE_FRACTION, fig: Figure | None = None) -> Figure:
    """Δt_a(ω) for every kind and α, one panel per τ (Fig. 9 top), with ω_AF marked.

    With several slips (seeds) the points are the mean over slips with the standard error as
    error bars, and a star marks a peak (above both neighbours by more than twice the combined
    error, :func:`~granfault.replicas.response.peaks`). Censored values are ringed. The title
    states every departure from the review's protocol (:func:`departures`).
    """
    multi = table.select(["seed", "slip"]).n_unique() > 1
    if multi:
        st = peaks(advance_stats(advance_by_slip(table, fraction=fraction)))
    else:
        st = time_advance(table, fraction=fraction).with_columns(
            pl.col("dt_a").alias("mean"), pl.lit(math.nan).alias("sem"), pl.col("censored").cast(pl.Int64)
            .alias("n_censored"), pl.lit(False).alias("is_peak"))
    taus = sorted(st["tau"].unique().to_list())
    fig = figure_or_new(fig, size=(5.0 * len(taus), 4.0))
    axes = fig.subplots(1, len(taus), squeeze=False)[0]
    meta = meta or {}
    for ax, tau in zip(axes, taus):
        for (kind, alpha), g in st.filter(pl.col("tau") == tau).group_by(["kind", "alpha"], maintain_order=True):
            g = g.sort("omega")
            x = g["omega"].to_numpy() / math.pi
            err = g["sem"].to_numpy()
            line = ax.errorbar(x, g["mean"], yerr=None if np.isnan(err).all() else err, marker=MARKERS.get(kind, "o"),
                               ms=4, lw=1, capsize=2, label=f"{LABELS.get(kind, kind)} α={alpha:g}")
            color = line[0].get_color()
            c = g.filter(pl.col("n_censored") > 0)
            if c.height:
                ax.plot(c["omega"] / math.pi, c["mean"], marker="o", ms=10, ls="none", mfc="none", color=color)
            pk = g.filter(pl.col("is_peak"))
            if pk.height:
                ax.plot(pk["omega"] / math.pi, pk["mean"], marker="*", ms=12, ls="none", color=color)
        if "omega_af_measured" in meta and not meta.get("omega_af_at_band_edge"):
            ax.axvline(meta["omega_af_measured"] / math.pi, color="k", ls="--", lw=1, label="ω_AF measured")
        if "omega_af_eq41" in meta:
            ax.axvline(meta["omega_af_eq41"] / math.pi, color="orange", ls=":", lw=1.2,
                       label="ω_AF Eq. 4.1, nominal W (ρ=6/π)")
        if "omega_af_eq41_gap" in meta:
            ax.axvline(meta["omega_af_eq41_gap"] / math.pi, color="tab:red", ls="-.", lw=1,
                       label="ω_AF Eq. 4.1, measured gap (ρ=6/π)")
        _plain_log_x(ax)
        ax.set_xlabel(r"$\omega/\pi$")
        ax.set_ylabel(r"$\Delta t_a$")
        reading = {round(v, 9): k for k, v in (meta.get("tau_readings") or {}).items()}.get(round(tau, 9))
        ax.set_title(f"τ = {tau:.3g}" + (f" ({reading})" if reading and reading != f"{tau:g}" else ""), fontsize=8)
        ax.legend(fontsize=6)
    n = table.select(["seed", "slip"]).n_unique()
    head = (f"time advance Δx(t_s−Δt_a) = {fraction:g} Δx_slip; "
            + (f"mean ± s.e. over {n} slips, ★ peak > 2 combined errors" if multi else "one slip")
            + "; ring: censored (≥ largest lead)")
    _departure_title(fig, table, meta, head)
    fig.tight_layout()
    return fig


def figure_selectivity(table: pl.DataFrame, *, meta: dict[str, Any] | None = None, alpha: float | None = None,
                       tau: float | None = None, fig: Figure | None = None) -> Figure:
    """Frequency selectivity of the response, q(ω) = |Π(ω)| / mean_ω |Π| per curve, mean ± s.e.
    over slips and leads (:func:`~granfault.replicas.response.pi_selectivity`), one column per
    lead band: a flat q ≈ 1 is no selectivity, the review's item (b) is q(ω_AF) ≫ 1. The lower
    row is the signed excess Δx(ω) − median_ω Δx (10⁻³ d) of the same curves.

    ``alpha``/``tau`` select one amplitude/duration (default: the smallest of each).
    """
    pert = table.filter(pl.col("alpha") > 0)
    alpha = float(np.min(pert["alpha"].to_numpy())) if alpha is None else alpha
    tau = float(np.min(pert["tau"].to_numpy())) if tau is None else tau
    drawn = table.filter((pl.col("alpha") == alpha) & (pl.col("tau") == tau))
    sel = pi_selectivity(drawn)  # each curve is one (α, τ): the subset gives the same rows
    bands = sel.select(["lead_lo", "band"]).unique().sort("lead_lo")["band"].to_list()
    fig = figure_or_new(fig, size=(4.2 * len(bands), 6.6))
    grid = fig.subplots(2, len(bands), squeeze=False)
    axes, lower = grid[0], grid[1]
    meta = meta or {}
    for ax, low, band in zip(axes, lower, bands):
        g_band = sel.filter(pl.col("band") == band)
        kin = g_band.group_by("omega").agg(pl.col("q_free_mass").first()).sort("omega")
        ax.plot(kin["omega"] / math.pi, kin["q_free_mass"], color="0.4", ls="--", lw=1.2,
                label="pulse kinematics (free mass)")
        for kind in [k for k in LABELS if k in g_band["kind"].unique().to_list()]:
            g = g_band.filter(pl.col("kind") == kind).sort("omega")
            line = ax.errorbar(g["omega"] / math.pi, g["mean"], yerr=g["sem"], marker=MARKERS[kind], ms=4, lw=1,
                               capsize=2, label=LABELS[kind])
            pk = g.filter(pl.col("is_peak"))
            if pk.height:
                ax.plot(pk["omega"] / math.pi, pk["mean"], marker="*", ms=12, ls="none", color=line[0].get_color())
            low.errorbar(g["omega"] / math.pi, g["excess"] * 1e3, yerr=g["excess_sem"] * 1e3, marker=MARKERS[kind],
                         ms=4, lw=1, capsize=2, label=LABELS[kind])
        for key, style in (("omega_af_used", dict(color="k", ls="--")),
                           ("omega_af_eq41_gap", dict(color="tab:red", ls="-."))):
            if math.isfinite(meta.get(key, math.nan)):
                ax.axvline(meta[key] / math.pi, lw=1, label=key.removeprefix("omega_af_"), **style)
        ax.axhline(1.0, color="0.6", lw=0.8)
        _plain_log_x(ax)
        lo, hi = g_band["lead_lo"][0], g_band["lead_hi"][0]
        n = int(np.max(g_band["n"].to_numpy()))
        ax.set_title(f"{band}: {lo:g} ≤ t_s − t < {hi:g} (n = {n} curves)", fontsize=8)
        ax.set_xlabel(r"$\omega/\pi$")
        ax.set_ylabel(r"$|\Pi(\omega)|\,/\,\langle|\Pi|\rangle_\omega$")
        ax.legend(fontsize=6)
        low.axhline(0.0, color="0.6", lw=0.8)
        if math.isfinite(meta.get("omega_af_used", math.nan)):
            low.axvline(meta["omega_af_used"] / math.pi, color="k", ls="--", lw=1)
        _plain_log_x(low)
        low.set_xlabel(r"$\omega/\pi$")
        low.set_ylabel(r"$\Delta x(\omega) - \mathrm{median}_\omega\,\Delta x$ ($10^{-3}$ d)")
        low.legend(fontsize=6)
    _departure_title(fig, drawn, meta,
                     f"frequency selectivity, α = {alpha:g}, τ = {tau:.3g}; mean ± s.e. over curves, "
                     "★ > 2 combined errors above both neighbours")
    fig.tight_layout()
    return fig


def figure_omega_max(tables: Sequence[tuple[pl.DataFrame, dict[str, Any]]], *, rho: float = RHO_GRAIN,
                     fig: Figure | None = None) -> Figure:
    """ω_max against ω_AF of Eq. 4.1 for faults of several W and k_n (Fig. 9 bottom): filled, the ω
    of the largest mean Δt_a (absent where Δt_a = 0 at every ω); open, the ω of the largest
    relative response q(ω) (:func:`~granfault.replicas.response.pi_selectivity`)."""
    df = omega_max_vs_af(tables, rho=rho)
    fig = figure_or_new(fig, size=(4.5, 4.0))
    ax = fig.add_subplot()
    for kind, g in df.group_by("kind", maintain_order=True):
        line = ax.plot(g["omega_af_eq41"] / math.pi, g["omega_max"] / math.pi, "o",
                       label=LABELS.get(kind[0], kind[0]) + " (largest Δt_a)")
        ax.plot(g["omega_af_eq41"] / math.pi, g["omega_max_q"] / math.pi, "o", mfc="none", ms=9,
                color=line[0].get_color(), label=LABELS.get(kind[0], kind[0]) + " (largest |Π|/⟨|Π|⟩_ω)")
    if df["omega_af_measured"].is_not_nan().any():
        ax.plot(df["omega_af_eq41"] / math.pi, df["omega_af_measured"] / math.pi, "kx", label="ω_AF measured")
    lim = [0.1, max(1.0, float(np.nanmax(df["omega_af_eq41"].to_numpy())) / math.pi * 2)]
    ax.plot(lim, lim, "--", color="orange", label=r"$\omega_{max} = \omega_{AF}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(rf"$\omega_{{AF}}/\pi$ (Eq. 4.1, ρ = {rho:.3g})")
    ax.set_ylabel(r"$\omega_{max}/\pi$")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def figure_chi(table: pl.DataFrame, *, fig: Figure | None = None) -> Figure:
    """χ_α(t) against t_s − t for several α, one panel per slip kind (micro, large)."""
    kinds: list[str | None] = [k for k in ("micro", "large") if k in table["slip_kind"].unique().to_list()] or [None]
    fig = figure_or_new(fig, size=(4.5 * len(kinds), 3.6))
    axes = fig.subplots(1, len(kinds), squeeze=False)
    for ax, sk in zip(axes[0], kinds):
        g0 = table if sk is None else table.filter(pl.col("slip_kind") == sk)
        for (seed, slip, alpha), g in g0.group_by(["seed", "slip", "alpha"], maintain_order=True):
            g = g.sort("lead")
            size = g["slip_size"][0]
            line, = ax.plot(g["lead"], g["chi"], "o-", ms=3, lw=1,
                            label=f"seed {seed} slip {slip} (Δx = {size:.2g}), α = {alpha:g}")
            moving = g.filter(~pl.col("at_rest"))
            if moving.height:
                ax.plot(moving["lead"], moving["chi"], "x", color=line.get_color(), ms=7)
        _plain_log_x(ax, [round(v, 2) for v in g0["lead"].unique().to_list()])
        ax.set_yscale("log")
        ax.set_xlabel(r"$t_s - t$")
        ax.set_ylabel(r"$\chi_\alpha$")
        ax.set_title(f"before {sk or 'the'} slip(s) (× = not at rest)", fontsize=9)
        ax.legend(fontsize=6)
    fig.tight_layout()
    return fig


def figure_chi_alpha(table: pl.DataFrame, *, column: str = "rms_dr", fig: Figure | None = None) -> Figure:
    """Δr (backbone rms |r^α − r^0| at rest) against α for each lead, log–log, with the slope of
    each (:func:`~granfault.replicas.response.chi_alpha_slope`) and a slope-1 guide: linear
    response is slope 1, an α-independent (chaotic) floor slope 0 (χ ∝ 1/α)."""
    from granfault.replicas.response import chi_alpha_slope

    kinds: list[str | None] = [k for k in ("micro", "large") if k in table["slip_kind"].unique().to_list()] or [None]
    slopes = chi_alpha_slope(table, column=column)
    fig = figure_or_new(fig, size=(4.5 * len(kinds), 3.6))
    axes = fig.subplots(1, len(kinds), squeeze=False)
    for ax, sk in zip(axes[0], kinds):
        g0 = table if sk is None else table.filter(pl.col("slip_kind") == sk)
        g0 = g0.filter(pl.col("alpha") > 0)
        for (seed, slip, lead), g in g0.group_by(["seed", "slip", "lead"], maintain_order=True):
            g = g.sort("alpha")
            sl = slopes.filter((pl.col("seed") == seed) & (pl.col("slip") == slip) & (pl.col("lead") == lead))["slope"]
            ax.plot(g["alpha"], g[column], "o-", ms=3, lw=1,
                    label=f"s{seed} slip {slip}, lead {lead:.3g}: slope {sl[0]:.2f}" if sl.len() else None)
        a = np.array(sorted(g0["alpha"].unique().to_list()))
        if len(a) and g0.height:
            y0 = float(np.nanmedian(g0[column].to_numpy()))
            ax.plot(a, y0 * a / a[len(a) // 2], "k--", lw=0.8, label="slope 1 (linear)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\alpha$")
        ax.set_ylabel(r"$\Delta r$ (backbone, d)" if column == "rms_dr" else r"$\Delta r$ (all grains, d)")
        ax.set_title(f"before {sk or 'the'} slip(s)", fontsize=9)
        ax.legend(fontsize=5)
    fig.tight_layout()
    return fig
