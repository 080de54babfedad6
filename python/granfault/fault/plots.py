"""Figures of fault runs: the plate-position staircase (the review's Fig. 7), friction against
time, the slip-size distribution and the statistics of a catalogue (sizes, inter-event times,
stress drops, from :mod:`granfault.fault.statistics`).

Each ``plot_*`` draws into ``ax`` (default None: a new figure outside pyplot, see
:mod:`granfault.figures`) and returns the figure; :func:`fault_figures` writes the PNGs of a
run. Units: lengths in d, times in sqrt(m/k_d).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import polars as pl

from granfault.fault.gutenberg import PowerLawFit, gutenberg_richter
from granfault.fault.slips import DEFAULT_LARGE_SIZE
from granfault.fault.statistics import SlipStatistics, TailStatistics
from granfault.figures import axes_or_new, figure_of, figure_or_new, save_figure
from granfault.tables import require_columns

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["fault_figures", "plot_friction", "plot_size_distribution", "plot_slip_statistics", "plot_staircase",
           "plot_tail"]


def _need(df: pl.DataFrame, columns: tuple[str, ...], where: str) -> None:
    require_columns(df, columns, where, "pass a time series (Fault.timeseries) or a table of granfault.fault")


def plot_staircase(ts: pl.DataFrame, slips: pl.DataFrame | None = None, ax: Axes | None = None) -> Figure:
    """Top-plate position ``plate_x`` (d) against ``t``, the stick-slip staircase.

    With a slip catalogue (from :func:`granfault.fault.detect_slips`), large slips are
    shaded from ``t_start`` to ``t_end`` and marked with a red triangle at their start, and
    microslips get a small grey dot at their start. Returns the figure.
    """
    _need(ts, ("t", "plate_x"), "plot_staircase")
    ax = axes_or_new(ax, size=(7, 4))
    t = ts.get_column("t").to_numpy()
    x = ts.get_column("plate_x").to_numpy()
    ax.plot(t, x, color="k", lw=1.0, label="top plate")
    if slips is not None and slips.height:
        _need(slips, ("t_start", "t_end", "kind"), "plot_staircase")
        styles: tuple[tuple[str, dict[str, Any]], ...] = (("micro", {"marker": ".", "color": "0.45", "ms": 5}),
                                                          ("large", {"marker": "^", "color": "tab:red", "ms": 7}))
        for kind, style in styles:
            sel = slips.filter(pl.col("kind") == kind)
            if sel.height == 0:
                continue
            t0 = sel.get_column("t_start").to_numpy()
            ax.plot(t0, np.interp(t0, t, x), ls="none", label=f"{kind} slips ({sel.height})",
                    **style)
            if kind == "large":
                for a, b in zip(t0, sel.get_column("t_end").to_numpy()):
                    ax.axvspan(a, b, color="tab:red", alpha=0.15, lw=0)
        ax.legend(loc="upper left", frameon=False)
    ax.set_xlabel(r"time $t$  [$\sqrt{m/k_d}$]")
    ax.set_ylabel(r"plate position $x$  [$d$]")
    return figure_of(ax)


def plot_friction(ts: pl.DataFrame, ax: Axes | None = None) -> Figure:
    """Macroscopic friction ``friction`` = sigma/P against ``t``. Returns the figure."""
    _need(ts, ("t", "friction"), "plot_friction")
    ax = axes_or_new(ax, size=(7, 4))
    ax.plot(ts.get_column("t").to_numpy(), ts.get_column("friction").to_numpy(),
            color="tab:blue", lw=0.8)
    ax.set_xlabel(r"time $t$  [$\sqrt{m/k_d}$]")
    ax.set_ylabel(r"friction $\sigma/P$")
    return figure_of(ax)


def plot_size_distribution(dist_table: pl.DataFrame, fit: PowerLawFit | None = None, ax: Axes | None = None,
                           *, large_size: float | None = None) -> Figure:
    """Log-binned size density (from :func:`size_distribution`) with the fitted power law.

    The fit is drawn on [s_min, s_max] scaled by n_tail / N (N = the table's total count) so
    it overlays the density of all events; ``large_size`` (d) adds a dashed line at the
    micro/large threshold. Returns the figure.
    """
    _need(dist_table, ("s_centre", "count", "density", "density_err"), "plot_size_distribution")
    ax = axes_or_new(ax, size=(7, 4))
    _draw_points(ax, dist_table, label="slips", color="k")
    if fit is not None:
        _draw_fit(ax, dist_table, fit, color="tab:red", label=rf"$\tau = {fit.tau:.2f} \pm {fit.tau_err:.2f}$")
    if large_size is not None:
        ax.axvline(large_size, color="0.5", ls="--", lw=1, label="large-slip threshold")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"slip size $\Delta x$  [$d$]")
    ax.set_ylabel(r"$P(\Delta x)$  [$d^{-1}$]")
    ax.legend(frameon=False)
    return figure_of(ax)


def _draw_points(ax: Axes, dist_table: pl.DataFrame, *, label: str, color: str, marker: str = "o") -> None:
    """The log-binned density of a :func:`size_distribution` table with Poisson error bars."""
    nz = dist_table.filter(pl.col("count") > 0)
    ax.errorbar(nz.get_column("s_centre").to_numpy(), nz.get_column("density").to_numpy(),
                yerr=nz.get_column("density_err").to_numpy(), fmt=marker, color=color, ms=4,
                capsize=2, label=label)


def _draw_fit(ax: Axes, dist_table: pl.DataFrame, fit: PowerLawFit, *, color: str, label: str | None) -> None:
    """``fit`` on [s_min, s_max] scaled by n_tail / N, N the table's total count, so that it overlays
    the density of every value binned, not only of those fitted; an infinite s_max is drawn up to
    the table's last edge."""
    hi = fit.s_max if np.isfinite(fit.s_max) else float(np.max(dist_table.get_column("s_hi").to_numpy()))
    s = np.geomspace(fit.s_min, hi, 200)
    total = dist_table.get_column("count").sum()
    ax.plot(s, fit.pdf(s) * fit.n_tail / total, color=color, label=label)


def _draw_tail(ax: Axes, tail: TailStatistics, *, label: str, color: str, fit_color: str,
               marker: str = "o") -> None:
    _draw_points(ax, tail.distribution, label=label, color=color, marker=marker)
    if tail.fit is not None:
        _draw_fit(ax, tail.distribution, tail.fit, color=fit_color, label=_fit_label(tail))


def _fit_label(tail: TailStatistics) -> str | None:
    """τ ± error, and the bootstrap p when there is one."""
    fit = tail.fit
    if fit is None:
        return None
    text = rf"$\tau = {fit.tau:.2f} \pm {fit.tau_err:.2f}$"
    return text if tail.goodness is None else text + f", p = {tail.goodness.p_value:.2f}"


def plot_tail(tail: TailStatistics, ax: Axes | None = None, *, xlabel: str = "value", label: str | None = None,
              color: str = "k", fit_color: str = "tab:red", marker: str = "o") -> Figure:
    """Log-log density of one quantity of :func:`~granfault.fault.statistics.tail_statistics` with its fit.

    The points are the log-binned density with Poisson errors (``label`` default: the quantity);
    the line is the power law over its fitted range, labelled with τ ± error and the bootstrap
    p. Example: ``plot_tail(stats.waiting, xlabel="waiting time")``. Returns the figure.
    """
    ax = axes_or_new(ax, size=(5, 4))
    if tail.distribution.height:
        _draw_tail(ax, tail, label=label or tail.quantity, color=color, fit_color=fit_color, marker=marker)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(frameon=False, fontsize="small")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("probability density")
    return figure_of(ax)


def plot_slip_statistics(stats: SlipStatistics, *, fig: Figure | None = None) -> Figure:
    """Three panels of :func:`~granfault.fault.statistics.slip_statistics`: sizes, inter-event times, stress drops.

    Sizes: the density of all complete slips with the microslip power law over its range, the
    micro/large threshold (dashed) and the bump's median ± error (shaded). Inter-event times:
    between consecutive slips and between consecutive large slips, each with its fit. Stress
    drops: the positive ones (the count left out is in the title). Example:
    ``save_figure(plot_slip_statistics(slip_statistics(cat)), "statistics.png")``.
    """
    fig = figure_or_new(fig, size=(14, 4.2))
    ax_s, ax_t, ax_d = fig.subplots(1, 3)
    plot_size_distribution(stats.sizes.distribution, None, ax=ax_s, large_size=stats.large_size)
    if stats.sizes.fit is not None:
        _draw_fit(ax_s, stats.sizes.distribution, stats.sizes.fit, color="tab:red", label=_fit_label(stats.sizes))
    bump = stats.bump
    if np.isfinite(bump.position):
        err = bump.position_err if np.isfinite(bump.position_err) else 0.0
        ax_s.axvspan(bump.position - err, bump.position + err, color="tab:orange", alpha=0.3, lw=0,
                     label=f"bump: median {bump.position:.2f}, {100 * bump.event_fraction:.0f} % of events")
    if stats.sizes.distribution.height:
        ax_s.legend(frameon=False, fontsize="small")
    plot_tail(stats.waiting, ax=ax_t, label="all slips", color="k",
              xlabel=r"inter-event time  [$\sqrt{m/k_d}$]")
    if stats.waiting_large.distribution.height:
        _draw_tail(ax_t, stats.waiting_large, label="large slips", color="tab:blue", fit_color="tab:cyan",
                   marker="s")
        ax_t.set_xscale("log")
        ax_t.set_yscale("log")
        ax_t.legend(frameon=False, fontsize="small")
    plot_tail(stats.stress_drops, ax=ax_d, label="positive stress drops",
              xlabel=r"stress drop $\Delta\sigma$  [$k_d/d$]")
    ax_d.set_title(f"{stats.stress_drops.n_excluded} non-positive left out", fontsize="small")
    fig.set_layout_engine("constrained")
    return fig


def fault_figures(ts: pl.DataFrame, slips: pl.DataFrame, out_dir, *,
                  large_size: float = DEFAULT_LARGE_SIZE, dpi: int = 120) -> list[Path]:
    """Write the fault figures as PNGs into ``out_dir`` (created); returns the paths.

    ``staircase.png`` (plate position with slips marked) and ``friction.png`` always;
    ``size_distribution.png`` (with the Gutenberg–Richter fit of
    :func:`granfault.fault.gutenberg_richter` when there are enough microslips) only
    when the catalogue holds a complete slip of positive size. ``large_size`` (d) is the
    micro/large threshold, as in :func:`detect_slips`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save(name, draw):
        fig = figure_or_new(size=(7, 4))
        fig.set_layout_engine("constrained")
        draw(fig.add_subplot())
        written.append(save_figure(fig, out / name, dpi=dpi))

    save("staircase.png", lambda ax: plot_staircase(ts, slips, ax=ax))
    save("friction.png", lambda ax: plot_friction(ts, ax=ax))
    gr = gutenberg_richter(slips, large_size=large_size)
    if gr.n_events:
        save("size_distribution.png",
             lambda ax: plot_size_distribution(gr.distribution, gr.fit, ax=ax,
                                               large_size=large_size))
    return written
