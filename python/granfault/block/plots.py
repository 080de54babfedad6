"""Figures of the block models; each function draws on ``ax``/``fig`` (default None: a new
figure outside pyplot, see :mod:`granfault.figures`) and returns the figure."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import polars as pl

from granfault.block.phase import PHI_STICK_SLIP
from granfault.figures import axes_or_new, figure_of, figure_or_new

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_phase_diagram", "plot_stiffness_scan", "plot_trajectory", "plot_velocity_scan", "plot_work_precision"]


def plot_phase_diagram(table: pl.DataFrame, *, title: str | None = None, ax: Axes | None = None) -> Figure:
    """log10 φ over (f, A), log-log axes, with the detachment line A = g/(2πf)² (solid), the
    linear-response unloading line (dashed) and the contour φ = PHI_STICK_SLIP (white)."""
    freqs = np.unique(table["freq"].to_numpy())
    amps = np.unique(table["amp"].to_numpy())
    t = table.sort(["freq", "amp"])
    phi = t["phi"].to_numpy().reshape(freqs.size, amps.size).T
    ax = axes_or_new(ax, size=(5.6, 4.4))
    fig = figure_of(ax)
    mesh = ax.pcolormesh(freqs, amps, np.log10(np.maximum(phi, 1e-4)), shading="nearest",
                         cmap="viridis", vmin=-4, vmax=2)
    fig.colorbar(mesh, ax=ax, label=r"$\log_{10}\,\phi$")
    if freqs.size > 1 and amps.size > 1:
        ax.contour(freqs, amps, phi, levels=[PHI_STICK_SLIP], colors="white", linewidths=1.0)
    ff = np.geomspace(freqs.min(), freqs.max(), 200)
    lines = t.group_by("freq").agg(pl.col("a_detach").first()).sort("freq")
    g_eff = float(lines["a_detach"][0] * (2 * np.pi * lines["freq"][0]) ** 2)
    ax.plot(ff, g_eff / (2 * np.pi * ff) ** 2, "r-", lw=1.5, label=r"$A = g/(2\pi f)^2$")
    un = t.group_by("freq").agg(pl.col("a_unload").first()).sort("freq")
    ax.plot(un["freq"], un["a_unload"], "r--", lw=1.0, label="unloading (linear response)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(freqs.min(), freqs.max())
    ax.set_ylim(amps.min(), amps.max())
    ax.set_xlabel("f")
    ax.set_ylabel("A")
    model = t["model"][0]
    ax.set_title(title or f"model {model}: log10 φ, white contour φ = {PHI_STICK_SLIP:g}")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    return fig


def plot_work_precision(table: pl.DataFrame, *, fig: Figure | None = None) -> Figure:
    """Error against wall time, log-log, one line per (case, scheme), dt annotated."""
    cases = table["case"].unique(maintain_order=True).to_list()
    fig = figure_or_new(fig, size=(5.0 * len(cases), 4.0))
    axes = fig.subplots(1, len(cases), squeeze=False)
    for ax, case in zip(axes[0], cases):
        for scheme, style in (("fixed_rk4", "o-"), ("event_rk4", "s-")):
            d = table.filter((pl.col("case") == case) & (pl.col("scheme") == scheme)).sort("dt")
            ax.loglog(d["wall_seconds"], np.maximum(d["error"].to_numpy(), 1e-16), style, label=scheme)
            for w, e, dt in zip(d["wall_seconds"], d["error"], d["dt"]):
                ax.annotate(f"{dt:g}", (w, max(e, 1e-16)), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("max error")
        ax.set_title(case)
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_trajectory(traj: pl.DataFrame, *, v_d: float, title: str = "", fig: Figure | None = None) -> Figure:
    """ẋ'/V_d, drive stretch and overlap against time for one run."""
    fig = figure_or_new(fig, size=(6.0, 4.5))
    axes = fig.subplots(2, 1, sharex=True)
    t = traj["t"].to_numpy()
    axes[0].plot(t, traj["v"].to_numpy() / v_d, lw=0.7)
    axes[0].set_ylabel(r"$\dot x'/V_d$")
    axes[1].plot(t, traj["overlap"].to_numpy(), lw=0.7)
    axes[1].set_ylabel(r"overlap $\delta$")
    axes[1].set_xlabel("t")
    axes[0].set_title(title)
    fig.tight_layout()
    return fig


def _vibration_label(freq: float, amp: float, accel: float) -> str:
    return "no vibration" if amp == 0 else f"f={freq:g}, A={amp:g} ({accel:.3g} g)"


def plot_velocity_scan(table: pl.DataFrame, *, v_star: float | None = None, v_bump: float | None = None,
                       title: str = "", ax: Axes | None = None) -> Figure:
    """φ against V_d (log-log), one line per vibration (f, A), the threshold φ = PHI_STICK_SLIP
    dotted and, if given, v* = μ_s m g/sqrt(m k_t) (dashed) and the speed v_bump = sqrt(k_d/m)/k_x
    at which the bumps are passed at the drive's own frequency (dash-dotted) as vertical lines."""
    ax = axes_or_new(ax, size=(5.6, 4.2))
    fig = figure_of(ax)
    for (freq, amp), grp in table.group_by(["freq", "amp"], maintain_order=True):
        grp = grp.sort("v_d")
        label = _vibration_label(float(freq), float(amp), float(grp["accel"][0]))
        ax.loglog(grp["v_d"], np.maximum(grp["phi"].to_numpy(), 1e-8), "o-", ms=3, lw=1, label=label)
    ax.axhline(PHI_STICK_SLIP, color="k", ls=":", lw=1)
    if v_star is not None:
        ax.axvline(v_star, color="grey", ls="--", lw=1, label=f"v* = {v_star:.3g}")
    if v_bump is not None:
        ax.axvline(v_bump, color="grey", ls="-.", lw=1, label=f"sqrt(k_d/m)/k_x = {v_bump:.3g}")
    ax.set_xlabel(r"$V_d$")
    ax.set_ylabel(r"$\phi$")
    ax.set_title(title or f"model {table['model'][0]}: φ against the drive velocity")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_stiffness_scan(table: pl.DataFrame, *, fig: Figure | None = None) -> Figure:
    """φ against f/f0, one panel per scaled amplitude A k_n/(m g), one line per k_n; the dotted
    vertical line is where that amplitude crosses the detachment line, f/f0 = (A k_n/(m g))^(-1/2)."""
    scales = sorted(table["amp_scaled"].unique().to_list())
    fig = figure_or_new(fig, size=(4.6 * len(scales), 3.8))
    axes = fig.subplots(1, len(scales), squeeze=False, sharey=True)
    for ax, c in zip(axes[0], scales):
        sub = table.filter(pl.col("amp_scaled") == c)
        for (k_n,), grp in sub.group_by(["k_n"], maintain_order=True):
            grp = grp.sort("f_over_f0")
            ax.loglog(grp["f_over_f0"], np.maximum(grp["phi"].to_numpy(), 1e-8), "o-", ms=3, lw=1,
                      label=f"$k_n$={k_n:g}")
        ax.axhline(PHI_STICK_SLIP, color="k", ls=":", lw=1)
        ax.axvline(c ** -0.5, color="r", ls=":", lw=1)
        ax.set_xlabel(r"$f/f_0$")
        ax.set_title(f"A = {c:g} m g/k_n")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel(r"$\phi$")
    fig.tight_layout()
    return fig
