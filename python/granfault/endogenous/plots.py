"""Figures of the endogenous oscillations (review Figs. 10–12) from the tables of
:func:`granfault.endogenous.protocol.endogenous_scan` (see that module for their columns).

Each ``plot_*`` draws on ``ax``/``fig`` (default None: a new figure outside pyplot, see
:mod:`granfault.figures`) and returns the figure; :func:`endogenous_figures` writes the PNGs
of a run's tables. Frequencies ω in rad per time unit, leads t_s − t in time units.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import polars as pl

from granfault.figures import axes_or_new, figure_of, figure_or_new, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "PI", "endogenous_figures", "plot_angles", "plot_chat_map", "plot_chat_vs_lead", "plot_correlation",
    "plot_orbits", "plot_spectrum_components", "plot_trajectories",
]

PI = math.pi


def _chat_grid(spectrum: pl.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leads, ω and |Ĉ(t, ω)| (leads × ω) of the review's C (component ``xyz``)."""
    spec = spectrum.filter(pl.col("component") == "xyz").sort(["lead", "omega"])
    leads = np.sort(spec["lead"].unique().to_numpy())
    omegas = np.sort(spec["omega"].unique().to_numpy())
    grid = spec.pivot(on="omega", index="lead", values="C_hat").sort("lead").drop("lead").to_numpy()
    return leads, omegas, grid


def plot_chat_map(spectrum: pl.DataFrame, *, omega_marks: dict[str, float], ax: Axes | None = None) -> Figure:
    """Fig. 10: contour map of log10 |Ĉ(t, ω)| (component ``xyz``) with ``omega_marks``
    (label → ω) as vertical lines."""
    leads, omegas, grid = _chat_grid(spectrum)
    ax = axes_or_new(ax, size=(6, 4))
    fig = figure_of(ax)
    cs = ax.contourf(omegas / PI, leads, np.log10(np.maximum(grid, 1e-6)), levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="log10 |Ĉ(t, ω)|")
    for (label, w), ls in zip(omega_marks.items(), ("--", ":", "-.")):
        ax.axvline(w / PI, color="w", ls=ls, lw=1, label=f"{label} = {w / PI:.2f}π")
    ax.set_xlabel("ω / π")
    ax.set_ylabel("t_s − t")
    ax.set_xlim(0, 4)
    ax.legend(fontsize=7)
    return fig


def plot_chat_vs_lead(spectrum: pl.DataFrame, *, omega_marks: dict[str, float], ax: Axes | None = None) -> Figure:
    """|Ĉ| at π, each of ``omega_marks`` (label → ω) and 2π against t_s − t."""
    leads, omegas, grid = _chat_grid(spectrum)
    ax = axes_or_new(ax, size=(6, 3.5))
    for w, label in ((PI, "ω = π"), *((w, k) for k, w in omega_marks.items()), (2 * PI, "ω = 2π")):
        k = int(np.argmin(np.abs(omegas - w)))
        ax.plot(leads, grid[:, k], "o-", ms=3, label=f"{label} ({omegas[k] / PI:.2f}π)")
    ax.set_xlabel("t_s − t")
    ax.set_ylabel("|Ĉ(t, ω)|")
    ax.set_yscale("log")
    ax.invert_xaxis()
    ax.legend(fontsize=7)
    return figure_of(ax)


def plot_correlation(correlation: pl.DataFrame, *, fig: Figure | None = None) -> Figure:
    """C(t, t') against t' − t at the largest, middle and smallest lead (component ``xyz``)."""
    leads = np.sort(correlation.filter(pl.col("component") == "xyz")["lead"].unique().to_numpy())
    corr = correlation.filter(pl.col("component") == "xyz")
    fig = figure_or_new(fig, size=(9, 3))
    axes = fig.subplots(1, 3, sharey=True)
    for ax, lead in zip(axes, (leads[-1], leads[len(leads) // 2], leads[0])):
        d = corr.filter(pl.col("lead") == lead)
        ax.plot(d["t_prime"] - d["t"], d["C"], lw=0.8)
        ax.set_title(f"t_s − t = {lead:g}", fontsize=9)
        ax.set_xlabel("t' − t")
    axes[0].set_ylabel("C(t, t')")
    return fig


def plot_spectrum_components(spectrum: pl.DataFrame, *, omega_marks: dict[str, float],
                             fig: Figure | None = None) -> Figure:
    """The lead-averaged spectrum of each component, far from (t_s − t > 20) and near the slip."""
    fig = figure_or_new(fig, size=(7, 4))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, (title, sel) in zip(axes, (("t_s − t > 20", pl.col("lead") > 20), ("t_s − t ≤ 20", pl.col("lead") <= 20))):
        for comp in ("xyz", "z", "plate_x", "plate_z"):
            m = (spectrum.filter(sel & (pl.col("component") == comp)).group_by("omega")
                 .agg(pl.col("C_hat").mean()).sort("omega"))
            if m.height:
                ax.plot(m["omega"] / PI, m["C_hat"] / m["C_hat"].max(), lw=0.9, label=comp)
        for w in omega_marks.values():
            ax.axvline(w / PI, color="k", ls=":", lw=0.8)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("mean |Ĉ| / max")
        ax.set_xlim(0, 4)
    axes[0].legend(fontsize=7, ncol=4)
    axes[1].set_xlabel("ω / π")
    return fig


def plot_angles(angles: pl.DataFrame, *, grains: str = "backbone", reference: str = "global",
                fig: Figure | None = None) -> Figure:
    """Fig. 12: P(θ) at every lead of the perturbed replicas, unperturbed (left) and under P+
    (right), beside the isotropic sin θ / 2."""
    a = angles.filter((pl.col("grains") == grains) & (pl.col("reference") == reference))
    kinds = [k for k in ("none", "P+") if k in a["perturbation"].unique().to_list()]
    leads = sorted(a.filter(pl.col("perturbation") == kinds[-1])["lead"].unique().to_list(), reverse=True)
    fig = figure_or_new(fig, size=(4.5 * len(kinds), 3.5))
    axes = np.atleast_1d(fig.subplots(1, len(kinds), sharey=True))
    for ax, kind in zip(axes, kinds):
        for lead in leads:
            d = a.filter((pl.col("perturbation") == kind) & ((pl.col("lead") - lead).abs() < 1e-6))
            if d.height:
                ax.errorbar(d["theta_deg"], d["p"], yerr=d["p_err"], fmt="o-", ms=3, label=f"t_s − t = {lead:g}")
        ax.plot(d["theta_deg"], d["isotropic"], "k--", label="isotropic: sin θ / 2")
        ax.set_title("unperturbed (V = 0)" if kind == "none" else "P+ at ω_AF, α = 0.05", fontsize=9)
        ax.set_xlabel("θ [deg] (velocity vs z)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel(f"P(θ) [1/rad], {grains}, v − ⟨v⟩_{reference}")
    return fig


def plot_trajectories(traj: pl.DataFrame, *, fig: Figure | None = None) -> Figure:
    """Fig. 11: layer-relative displacements dx, dy, dz against t' − t of the chosen grains, one
    row per lead; each grain's curves are centred on their mean."""
    leads = sorted(traj["lead"].unique().to_list(), reverse=True)
    fig = figure_or_new(fig, size=(10, 2.4 * len(leads)))
    axes = np.atleast_2d(fig.subplots(len(leads), 3, sharex=True))
    for row, lead in zip(axes, leads):
        d = traj.filter(pl.col("lead") == lead)
        for g in d["grain"].unique(maintain_order=True).to_list():
            dg = d.filter(pl.col("grain") == g)
            for ax, c in zip(row, ("dx", "dy", "dz")):
                y = dg[c].to_numpy()
                ax.plot(dg["t_rel"], y - y.mean(), lw=0.8, ls="-" if dg["role"][0] == "backbone" else "--",
                        label=f"{g} ({dg['role'][0]})")
        for ax, c in zip(row, ("x", "y", "z")):
            ax.set_title(f"t_s − t = {lead:g}: {c} − layer", fontsize=9)
        row[0].set_ylabel("displacement [d]")
    axes[0, 0].legend(fontsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("t' − t")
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
    (chat_map, chat_vs_lead, correlation, spectrum_components), angles (global, layer),
    trajectories, orbits; ``only`` one of these groups (default all). ``meta`` is the tables'
    metadata (ω_AF of Eq. 4.1 and the measured peak are marked)."""
    out = Path(out)
    paths: list[Path] = []

    def save(fig: Figure, name: str) -> None:
        fig.tight_layout()
        paths.append(save_figure(fig, out / name, dpi=110))

    if only in (None, "spectrum") and "spectrum" in tables:
        marks = {"ω_AF Eq. 4.1": float(meta["omega_af_eq41"])}
        measured = float(meta["omega_af_measured"].get("xyz", "nan"))
        if measured == measured:
            marks["|Ĉ| peak"] = measured
        spectrum = tables["spectrum"]
        save(plot_chat_map(spectrum, omega_marks=marks), "chat_map.png")
        save(plot_chat_vs_lead(spectrum, omega_marks=marks), "chat_vs_lead.png")
        save(plot_correlation(tables["correlation"]), "correlation.png")
        save(plot_spectrum_components(spectrum, omega_marks=marks), "spectrum_components.png")
    if only in (None, "angles") and "angles" in tables:
        for ref in ("global", "layer"):
            save(plot_angles(tables["angles"], reference=ref), f"angles_{ref}.png")
    if only in (None, "trajectories") and "trajectories" in tables:
        save(plot_trajectories(tables["trajectories"]), "trajectories.png")
    if only in (None, "orbits") and "orbits" in tables:
        save(plot_orbits(tables["orbits"]), "orbits.png")
    return paths
