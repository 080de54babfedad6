"""Figures of fault runs: the plate-position staircase (the review's Fig. 7), friction against
time and the slip-size distribution.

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
from granfault.figures import axes_or_new, figure_of, figure_or_new, save_figure
from granfault.tables import require_columns

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["fault_figures", "plot_friction", "plot_size_distribution", "plot_staircase"]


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
    nz = dist_table.filter(pl.col("count") > 0)
    ax.errorbar(nz.get_column("s_centre").to_numpy(), nz.get_column("density").to_numpy(),
                yerr=nz.get_column("density_err").to_numpy(), fmt="o", color="k", ms=4,
                capsize=2, label="slips")
    if fit is not None:
        hi = fit.s_max if np.isfinite(fit.s_max) else float(np.max(dist_table.get_column("s_hi").to_numpy()))
        s = np.geomspace(fit.s_min, hi, 200)
        total = dist_table.get_column("count").sum()
        ax.plot(s, fit.pdf(s) * fit.n_tail / total, color="tab:red",
                label=rf"$\tau = {fit.tau:.2f} \pm {fit.tau_err:.2f}$")
    if large_size is not None:
        ax.axvline(large_size, color="0.5", ls="--", lw=1, label="large-slip threshold")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"slip size $\Delta x$  [$d$]")
    ax.set_ylabel(r"$P(\Delta x)$  [$d^{-1}$]")
    ax.legend(frameon=False)
    return figure_of(ax)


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
