"""Figures of the endogenous oscillations (review Figs. 10–12) from the tables of
:func:`granfault.endogenous.protocol.endogenous_scan` (see that module for their columns).

Each ``plot_*`` draws on ``ax``/``fig`` (default None: a new figure outside pyplot, see
:mod:`granfault.figures`) and returns the figure; :func:`endogenous_figures` writes the PNGs
of a run's tables. Frequencies ω in rad per time unit, leads t_s − t in time units (negative
after the slip). The review's C is component ``xyz`` in reference ``raw``, the default here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import polars as pl

from granfault.figures import axes_or_new, figure_of, figure_or_new, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "PI", "SPECTRUM_LINES", "endogenous_figures", "nine_leads", "plot_angles", "plot_chat_map", "plot_chat_vs_lead",
    "plot_correlation", "plot_orbits", "plot_pooled_chat", "plot_spectra", "plot_trajectories",
]

PI = math.pi


def _select(table: pl.DataFrame, component: str, reference: str) -> pl.DataFrame:
    return table.filter((pl.col("component") == component) & (pl.col("reference") == reference))


def _chat_grid(spectrum: pl.DataFrame, component: str = "xyz",
               reference: str = "raw") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t − t_s (ascending), ω and |Ĉ(t, ω)| (times × ω) of one component and reference."""
    spec = _select(spectrum, component, reference).with_columns((-pl.col("lead")).alias("t_rel"))
    omegas = np.sort(spec["omega"].unique().to_numpy())
    grid = spec.pivot(on="omega", index="t_rel", values="C_hat").sort("t_rel")
    return grid["t_rel"].to_numpy(), omegas, grid.drop("t_rel").to_numpy()


def plot_chat_map(spectrum: pl.DataFrame, *, omega_marks: dict[str, float], reference: str = "raw",
                  ax: Axes | None = None) -> Figure:
    """Fig. 10 (upper right): contour map of log10 |Ĉ(t, ω)| (component ``xyz``) against ω and
    t − t_s, with ``omega_marks`` (label → ω) as vertical lines."""
    t_rel, omegas, grid = _chat_grid(spectrum, reference=reference)
    ax = axes_or_new(ax, size=(6, 4))
    fig = figure_of(ax)
    cs = ax.contourf(omegas / PI, t_rel, np.log10(np.maximum(grid, 1e-6)), levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label=f"log10 |Ĉ(t, ω)| ({reference})")
    for (label, w), ls in zip(omega_marks.items(), ("--", ":", "-.")):
        ax.axvline(w / PI, color="w", ls=ls, lw=1, label=f"{label} = {w / PI:.2f}π")
    ax.axhline(0.0, color="w", lw=0.5)
    ax.set_xlabel("ω / π")
    ax.set_ylabel("t − t_s")
    ax.set_xlim(0, 4)
    ax.legend(fontsize=7)
    return fig


def plot_chat_vs_lead(spectrum: pl.DataFrame, *, omega_marks: dict[str, float], reference: str = "raw",
                      ax: Axes | None = None) -> Figure:
    """Fig. 10 (upper left, lower right): |Ĉ| at π/2, each of ``omega_marks`` (label → ω) and
    2π against t − t_s."""
    t_rel, omegas, grid = _chat_grid(spectrum, reference=reference)
    ax = axes_or_new(ax, size=(6, 3.5))
    for w, label in ((PI / 2, "ω = π/2"), *((w, k) for k, w in omega_marks.items()), (2 * PI, "ω = 2π")):
        k = int(np.argmin(np.abs(omegas - w)))
        ax.plot(t_rel, grid[:, k], "o-", ms=3, label=f"{label} ({omegas[k] / PI:.2f}π)")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel("t − t_s")
    ax.set_ylabel(f"|Ĉ(t, ω)| ({reference})")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    return figure_of(ax)


def nine_leads(leads: np.ndarray) -> list[float]:
    """The review's panels a–i: the three largest leads, the three smallest positive ones and the
    three after the slip nearest to it (fewer where the table has fewer)."""
    before = np.sort(leads[leads > 0])
    after = np.sort(leads[leads <= 0])[::-1]
    return [*before[::-1][:3], *before[:3][::-1], *after[:3]]


def plot_correlation(correlation: pl.DataFrame, *, reference: str = "raw", fig: Figure | None = None) -> Figure:
    """Fig. 10 panels a–i: C(t, t') against t' − t (component ``xyz``) far before, just before
    and after the slip (:func:`nine_leads`)."""
    corr = _select(correlation, "xyz", reference)
    leads = nine_leads(np.unique(corr["lead"].to_numpy()))
    fig = figure_or_new(fig, size=(10, 7))
    axes = fig.subplots(3, 3).ravel()
    colours = ["tab:blue"] * 3 + ["tab:red"] * 3 + ["tab:green"] * 3
    for ax, lead, colour, letter in zip(axes, leads, colours, "abcdefghi"):
        d = corr.filter((pl.col("lead") - lead).abs() < 1e-6)
        ax.plot(d["t_prime"] - d["t"], d["C"], lw=0.7, color=colour)
        ax.set_title(f"({letter}) t − t_s = {-lead:+.3g}", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[len(leads):]:
        ax.set_visible(False)
    for ax in axes[6:]:
        ax.set_xlabel("t' − t", fontsize=8)
    for ax in axes[::3]:
        ax.set_ylabel(f"C(t, t') ({reference})", fontsize=8)
    return fig


#: Spectra drawn by :func:`plot_spectra`: (component, reference).
SPECTRUM_LINES = (("xyz", "raw"), ("x", "raw"), ("y", "raw"), ("z", "raw"), ("layer_mean_z", "raw"),
                  ("plate_z", "raw"), ("plate_x", "raw"), ("xyz", "layer"), ("xyz", "global"))


def plot_angles(angles: pl.DataFrame, *, leads: Sequence[float] | None = None, grains: str = "backbone",
                reference: str = "raw", fig: Figure | None = None) -> Figure:
    """Fig. 12: P(θ) before the slip at ``leads`` (default those of the P+ replicas),
    unperturbed (left) and under P+ (right), beside the isotropic sin θ / 2. A table of one slip
    shows its counting errors; a table of several (``source`` column, :mod:`granfault.endogenous.pool`)
    the mean over slips ± its standard error."""
    from granfault.endogenous.pool import mean_se

    a = angles.filter((pl.col("grains") == grains) & (pl.col("reference") == reference) &
                      (pl.col("lead") > 0))
    kinds = [k for k in ("none", "P+") if k in a["perturbation"].unique().to_list()]
    if leads is None:
        leads = sorted(a.filter(pl.col("perturbation") == kinds[-1])["lead"].unique().to_list(), reverse=True)
    pooled = "source" in a.columns and a["source"].n_unique() > 1
    if pooled:
        a = mean_se(a, ["perturbation", "lead", "theta_deg", "isotropic"], ["p"]).rename(
            {"p_mean": "p", "p_se": "p_err"}).with_columns(pl.col("p_err").fill_null(0.0))
    fig = figure_or_new(fig, size=(4.5 * len(kinds), 3.5))
    axes = np.atleast_1d(fig.subplots(1, len(kinds), sharey=True))
    for ax, kind in zip(axes, kinds):
        for lead in leads:
            d = a.filter((pl.col("perturbation") == kind) & ((pl.col("lead") - lead).abs() < 1e-6)).sort("theta_deg")
            if d.height:
                n = f" ({d['n_slips'][0]} slips)" if pooled else ""
                ax.errorbar(d["theta_deg"], d["p"], yerr=d["p_err"], fmt="o-", ms=3, capsize=2,
                            label=f"t_s − t = {lead:g}{n}")
        ax.plot(d["theta_deg"], d["isotropic"], "k:", label="isotropic: sin θ / 2")
        ax.set_title("unperturbed" if kind == "none" else "P+ (α = 0.05, τ = 10)", fontsize=9)
        ax.set_xlabel("θ [deg] (velocity vs z)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel(f"P(θ) [1/rad], {grains}, {reference} v")
    return fig


def plot_trajectories(traj: pl.DataFrame, *, fig: Figure | None = None) -> Figure:
    """Fig. 11: high-passed displacements dx, dy, dz against t' − t of the chosen grains, and
    their orbits superposed at a common centre (dy and dz against dx; every curve has mean 0 by
    the filter), one row per lead (:mod:`granfault.endogenous.trajectories`)."""
    leads = sorted(traj["lead"].unique().to_list(), reverse=True)
    fig = figure_or_new(fig, size=(13, 2.5 * len(leads)))
    axes = np.atleast_2d(fig.subplots(len(leads), 4))
    for row, lead in zip(axes, leads):
        d = traj.filter(pl.col("lead") == lead)
        for g in d["grain"].unique(maintain_order=True).to_list():
            dg = d.filter(pl.col("grain") == g)
            ls = "-" if dg["role"][0] == "backbone" else "--"
            for ax, c in zip(row, ("dx", "dy", "dz")):
                ax.plot(dg["t_rel"], dg[c], lw=0.8, ls=ls, label=f"{g} ({dg['role'][0]})")
            line = row[3].plot(dg["dx"], dg["dz"], lw=0.7, ls=ls)[0]
            row[3].plot(dg["dx"], dg["dy"], lw=0.5, ls=":", color=line.get_color())
        for ax, c in zip(row, ("x", "y", "z")):
            ax.set_title(f"t_s − t = {lead:g}: {c}, high-passed", fontsize=9)
            ax.set_xlabel("t' − t", fontsize=8)
        row[3].set_title(f"t_s − t = {lead:g}: dz (—), dy (⋯) vs dx", fontsize=9)
        row[3].set_xlabel("dx [d]", fontsize=8)
        row[3].set_aspect("equal", adjustable="datalim")
        row[0].set_ylabel("displacement [d]")
    axes[0, 0].legend(fontsize=6)
    return fig


def plot_orbits(orbits: pl.DataFrame, *, role: str = "backbone", fig: Figure | None = None) -> Figure:
    """Orbit orientation: P(θ) of the major axes of the ``role`` grains' orbits against z, per
    lead, beside the isotropic sin θ (left); their flatness (right)."""
    from granfault.endogenous.orbits import axis_histogram

    d = orbits.filter(pl.col("role") == role)
    fig = figure_or_new(fig, size=(9, 3.5))
    a1, a2 = fig.subplots(1, 2)
    for lead in sorted(d["lead"].unique().to_list(), reverse=True):
        dl = d.filter(pl.col("lead") == lead)
        h = axis_histogram(dl["theta_deg"].to_numpy())
        a1.errorbar(h["theta_deg"], h["p"], yerr=h["p_err"], fmt="o-", ms=3, label=f"t_s − t = {lead:g}")
        a2.hist(dl["flatness"].to_numpy(), bins=20, range=(0, 1), histtype="step", label=f"t_s − t = {lead:g}")
    a1.plot(h["theta_deg"], h["isotropic"], "k--", label="isotropic: sin θ")
    a1.set_xlabel("θ of the orbit's major axis vs z [deg]")
    a1.set_ylabel(f"P(θ) [1/rad], {role}")
    a2.set_xlabel("flatness sqrt(λ2/λ1) (0 line, 1 circle)")
    a2.set_ylabel("grains")
    a1.legend(fontsize=7)
    a2.legend(fontsize=7)
    return fig


def endogenous_figures(tables: dict[str, pl.DataFrame], meta: dict[str, Any], out: Path, *,
                       only: str | None = None) -> list[Path]:
    """Write the PNGs (110 dpi) the ``tables`` of a run support into ``out``: spectrum
    (chat_map, chat_vs_lead, correlation, spectra), angles (raw, global, layer),
    trajectories, orbits; ``only`` one of these groups (default all). ``meta`` is the tables'
    metadata (ω_AF of Eq. 4.1 and the measured peak are marked)."""
    out = Path(out)
    paths: list[Path] = []

    def save(fig: Figure, name: str) -> None:
        fig.tight_layout()
        paths.append(save_figure(fig, out / name, dpi=110))

    if only in (None, "spectrum") and "spectrum" in tables:
        marks = {"ω_AF Eq. 4.1": float(meta["omega_af_eq41"])}
        measured = float(meta["omega_af_measured"].get("xyz/raw", "nan"))
        if measured == measured:
            marks["|Ĉ| peak"] = measured
        spectrum = tables["spectrum"]
        save(plot_chat_map(spectrum, omega_marks=marks), "chat_map.png")
        save(plot_chat_vs_lead(spectrum, omega_marks=marks), "chat_vs_lead.png")
        save(plot_correlation(tables["correlation"]), "correlation.png")
        save(plot_spectra(spectrum, omega_marks=marks), "spectra.png")
    if only in (None, "angles") and "angles" in tables:
        for ref in ("raw", "global", "layer"):
            save(plot_angles(tables["angles"], reference=ref), f"angles_{ref}.png")
    if only in (None, "trajectories") and "trajectories" in tables:
        save(plot_trajectories(tables["trajectories"]), "trajectories.png")
    if only in (None, "orbits") and "orbits" in tables:
        save(plot_orbits(tables["orbits"]), "orbits.png")
    return paths


# -- pooled over slips (granfault.endogenous.pool) ---------------------------------------------
def _axis() -> pl.Expr:
    """The pooled time axis: t − t_s (= −offset) before the slip, t − t_e (= offset) after."""
    return pl.when(pl.col("phase") == "before").then(-pl.col("offset")).otherwise(pl.col("offset"))


def plot_pooled_chat(chat: pl.DataFrame, *, spectrum: pl.DataFrame, marks: Sequence[str],
                     fig: Figure | None = None) -> Figure:
    """Fig. 10 pooled over slips (component ``xyz``, reference ``raw``): |Ĉ| at each label of
    ``marks`` (the ω_AF values first, then ω ≠ ω_AF) near the slip (upper left) and over the
    whole record (lower right, log), the selectivity at the same ω (lower left), and the mean
    log10 |Ĉ(t, ω)| over slips as a map (upper right). Means ± standard errors over slips; the
    time axis is t − t_s before the slip and t − t_e after its end (each slip's own end)."""
    from granfault.endogenous.pool import mean_se

    d = chat.filter((pl.col("component") == "xyz") & (pl.col("reference") == "raw")).with_columns(
        _axis().alias("t_axis"))
    pooled = mean_se(d, ["label", "t_axis"], ["C_hat", "selectivity"])
    omega_of = dict(d.group_by("label").agg(pl.col("omega").first()).iter_rows())
    fig = figure_or_new(fig, size=(11, 7.5))
    (ul, ur), (ll, lr) = fig.subplots(2, 2)
    for label in marks:
        p = pooled.filter(pl.col("label") == label).sort("t_axis")
        for ax, col in ((ul, "C_hat"), (lr, "C_hat"), (ll, "selectivity")):
            q = p.filter(pl.col("t_axis") >= -20) if ax is ul else p
            ax.errorbar(q["t_axis"], q[f"{col}_mean"], yerr=q[f"{col}_se"].fill_null(0.0), fmt="o-", ms=3,
                        capsize=2, lw=0.9, label=f"{label} ({omega_of[label] / PI:.2f}π)")
    for ax, ylabel in ((ul, "|Ĉ(t, ω)|, near the slip"), (lr, "|Ĉ(t, ω)|"), (ll, "|Ĉ(t, ω)| / median over ω")):
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel("t − t_s (before)  |  t − t_e (after)")
        ax.set_ylabel(ylabel)
        ax.set_yscale("log")
        ax.legend(fontsize=6)
    ll.axhline(1.0, color="k", ls=":", lw=0.8)
    spec = spectrum.filter((pl.col("component") == "xyz") & (pl.col("reference") == "raw")).with_columns(
        _axis().alias("t_axis"), pl.col("C_hat").log10().alias("log_chat"))
    m = spec.group_by("t_axis", "omega").agg(pl.col("log_chat").mean()).sort("t_axis", "omega")
    grid = m.pivot(on="omega", index="t_axis", values="log_chat").sort("t_axis")
    omegas = np.array([float(c) for c in grid.columns[1:]])
    cs = ur.contourf(omegas / PI, grid["t_axis"].to_numpy(), grid.drop("t_axis").to_numpy(), levels=20,
                     cmap="viridis")
    fig.colorbar(cs, ax=ur, label="mean over slips of log10 |Ĉ(t, ω)|")
    for label in marks:
        if label.startswith("ω_AF"):
            ur.axvline(omega_of[label] / PI, color="w", ls="--", lw=0.8)
    ur.axhline(0.0, color="w", lw=0.5)
    ur.set_xlim(0, 4)
    ur.set_xlabel("ω / π")
    ur.set_ylabel("t − t_s (before)  |  t − t_e (after)")
    return fig


def plot_spectra(spectrum: pl.DataFrame, *, omega_marks: dict[str, float], fig: Figure | None = None) -> Figure:
    """Where the mode lives: the spectrum in 0.3π–4π of each of :data:`SPECTRUM_LINES`, each
    branch point's divided by its median over that band (a line stands out as ≫ 1 whatever the
    signal's level), averaged over the branch points (and slips, for a pooled table with
    ``source``) far before (t_s − t > 20), near (0 < t_s − t ≤ 20) and after the slip."""
    from granfault.endogenous.pool import BAND, normalised_spectra

    spec = normalised_spectra(spectrum)
    titles = {"far": "t_s − t > 20", "near": "0 < t_s − t ≤ 20", "after": "after the slip's end"}
    phases = [(title, pl.col("bucket") == b) for b, title in titles.items() if (spec["bucket"] == b).any()]
    fig = figure_or_new(fig, size=(9, 2.7 * len(phases)))
    axes = np.atleast_1d(fig.subplots(len(phases), 1, sharex=True))
    for ax, (title, sel) in zip(axes, phases):
        for comp, ref in SPECTRUM_LINES:
            m = (_select(spec.filter(sel), comp, ref).group_by("omega").agg(pl.col("norm").mean()).sort("omega"))
            if m.height:
                ax.plot(m["omega"] / PI, m["norm"], lw=0.9, ls="-" if ref == "raw" else "--",
                        label=f"{comp} ({ref})")
        for (label, w), ls in zip(omega_marks.items(), (":", "-.", "--")):
            ax.axvline(w / PI, color="k", ls=ls, lw=0.8, label=label if ax is axes[0] else None)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("mean |Ĉ| / its median")
        ax.set_yscale("log")
        ax.set_xlim(BAND[0] / PI, BAND[1] / PI)
    axes[0].legend(fontsize=6, ncol=4)
    axes[-1].set_xlabel("ω / π")
    return fig
