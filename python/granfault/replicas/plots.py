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
from granfault.replicas.response import ADVANCE_FRACTION, RHO_GRAIN, omega_max_vs_af, pi_table, time_advance

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["LABELS", "figure_chi", "figure_omega_max", "figure_pi", "figure_time_advance"]

LABELS = {"P+": r"$P_+$", "P-": r"$P_-$", "sigma+": r"$\sigma_+$", "sigma-": r"$\sigma_-$"}


def _plain_log_x(ax, ticks=None) -> None:
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    if ticks is not None and 1 < len(ticks) <= 10:
        ax.set_xticks(sorted(ticks))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def figure_pi(table: pl.DataFrame, *, meta: dict[str, Any] | None = None, alpha: float | None = None,
              tau: float | None = None, fig: Figure | None = None) -> Figure:
    """Π±(t) and Σ±(t) against t_s − t for every ω of the table, one panel per kind (Fig. 8).

    ``alpha``/``tau`` select one amplitude/duration (default: per kind the smallest α > 0, and
    the smallest τ of the table).
    """
    from matplotlib import colormaps

    df = pi_table(table)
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
        _plain_log_x(ax, [round(v, 2) for v in df["lead"].unique().to_list()])
        ax.set_xlabel(r"$t_s - t$")
        ax.set_ylabel((r"$\Sigma$" if name == "Sigma" else r"$\Pi$") + f" ({LABELS[kind]})")
        a_k = df.filter(pl.col("kind") == kind)["alpha"][0]
        ax.set_title(f"{LABELS[kind]}, α = {a_k:g}, τ = {tau:g}")
    axes[0][-1].legend(title="ω", fontsize=6, ncol=2, loc="best")
    if meta and "slip" in meta:
        s = meta["slip"]
        fig.suptitle(f"response before slip {s.get('slip')} (t_s = {s.get('t_s'):.1f}, "
                     f"Δx_slip = {s.get('size'):.2f})", fontsize=9)
    fig.tight_layout()
    return fig


def figure_time_advance(table: pl.DataFrame, *, meta: dict[str, Any] | None = None,
                        fraction: float = ADVANCE_FRACTION, fig: Figure | None = None) -> Figure:
    """Δt_a(ω) for every kind (and α, τ) of the table (Fig. 9 top), with ω_AF marked."""
    adv = time_advance(table, fraction=fraction)
    fig = figure_or_new(fig, size=(5.5, 3.8))
    ax = fig.add_subplot()
    markers = {"P+": "o", "P-": "s", "sigma+": "^", "sigma-": "v"}
    for (kind, alpha, tau, _t_obs), g in adv.group_by(["kind", "alpha", "tau", "t_obs"], maintain_order=True):
        g = g.sort("omega")
        line, = ax.plot(g["omega"] / math.pi, g["dt_a"], marker=markers.get(kind, "o"), ms=4, lw=1,
                        label=f"{LABELS.get(kind, kind)} α={alpha:g} τ={tau:g}")
        c = g.filter(pl.col("censored"))
        if c.height:  # Δt_a only bounded below: the grid of leads ends there
            ax.plot(c["omega"] / math.pi, c["dt_a"], marker=markers.get(kind, "o"), ms=9, ls="none",
                    mfc="none", color=line.get_color())
    meta = meta or {}
    if "omega_af_measured" in meta:
        ax.axvline(meta["omega_af_measured"] / math.pi, color="k", ls="--", lw=1, label="ω_AF measured")
    if "omega_af_eq41" in meta:
        ax.axvline(meta["omega_af_eq41"] / math.pi, color="orange", ls=":", lw=1.2, label="ω_AF Eq. 4.1 (ρ=6/π)")
    _plain_log_x(ax)
    ax.set_xlabel(r"$\omega/\pi$")
    ax.set_ylabel(r"$\Delta t_a$")
    t_obs = adv["t_obs"].unique().to_list()
    ax.set_title(f"time advance: Δx(t_s−Δt_a) = {fraction:g} Δx_slip; Δx at t+τ+{t_obs[0]:g}", fontsize=8)
    ax.legend(fontsize=6)
    ax.text(0.01, 0.99, "large open symbol: censored (≥ largest lead)", transform=ax.transAxes, fontsize=6,
            va="top")
    fig.tight_layout()
    return fig


def figure_omega_max(tables: Sequence[tuple[pl.DataFrame, dict[str, Any]]], *, rho: float = RHO_GRAIN,
                     fig: Figure | None = None) -> Figure:
    """ω_max against ω_AF of Eq. 4.1 for faults of several W and k_n (Fig. 9 bottom)."""
    df = omega_max_vs_af(tables, rho=rho)
    fig = figure_or_new(fig, size=(4.5, 4.0))
    ax = fig.add_subplot()
    for kind, g in df.group_by("kind", maintain_order=True):
        ax.plot(g["omega_af_eq41"] / math.pi, g["omega_max"] / math.pi, "o", label=LABELS.get(kind[0], kind[0]))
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
