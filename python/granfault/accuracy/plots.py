"""Figures of the accuracy studies (see :mod:`granfault.figures` for the plotting rule)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import polars as pl

from granfault.figures import figure_or_new

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_work_precision"]

#: Line style per scheme (colour) and per observable (marker).
_COLOURS = {"verlet": "tab:blue", "onset": "tab:red"}


def plot_work_precision(coll: pl.DataFrame, drift: pl.DataFrame, *, t_end: float = 20.0,
                        cost: pl.DataFrame | None = None, fig: Figure | None = None) -> Figure:
    """Log-log error against wall time, one point per t_c/dt, one colour per scheme.

    The cost axis is what that time step costs a real run with that scheme: wall seconds per
    unit of simulated time of the dense packing of
    :func:`~granfault.accuracy.integrator.elastic_drift` (a two-grain collision costs nothing
    measurable): its measured wall time, or with ``cost`` (the table of
    :func:`~granfault.accuracy.integrator.step_cost`) the scheme's cost per step over the
    packing's dt, free of the noise of single timings. Left: the spread over onset phases of e
    and its worst error; middle: the error of t_c; right: the packing's energy error. Returns
    the figure.
    """
    fig = figure_or_new(fig, size=(13, 3.8))
    ax1, ax2, ax3 = fig.subplots(1, 3)
    for scheme in coll["scheme"].unique(maintain_order=True):
        colour = _COLOURS.get(scheme, "k")
        d = drift.filter(pl.col("scheme") == scheme)
        if cost is None:
            d = d.with_columns((pl.col("wall") / t_end).alias("per_time"))
        else:
            per_step = cost.filter(pl.col("scheme") == scheme)["wall_per_step"][0]
            d = d.with_columns((per_step / pl.col("dt")).alias("per_time"))
        per_time = dict(zip(d["steps_per_contact"].to_list(), d["per_time"].to_list()))
        c = coll.filter((pl.col("scheme") == scheme) & pl.col("steps_per_contact").is_in(list(per_time)))
        x = [per_time[s] for s in c["steps_per_contact"]]
        ax1.loglog(x, c["e_spread"], "o-", color=colour, label=f"{scheme}: spread of e over onset phases")
        ax1.loglog(x, c["e_max_error"], "^--", color=colour, label=f"{scheme}: worst error of e")
        ax2.loglog(x, c["tc_mean_error"].abs(), "s-", color=colour, label=scheme)
        ax3.loglog(d["per_time"], d["max_error"], "o-", color=colour, label=scheme)
        for ax, xs, ys in ((ax1, x, c["e_spread"]), (ax3, d["per_time"], d["max_error"])):
            for xi, y, s in zip(xs, ys, c["steps_per_contact"] if ax is ax1 else d["steps_per_contact"]):
                ax.annotate(f"{s:.0f}", (xi, y), fontsize=6, color=colour, xytext=(3, 3), textcoords="offset points")
    from matplotlib.ticker import NullFormatter

    for ax in (ax1, ax2, ax3):
        ax.xaxis.set_minor_formatter(NullFormatter())  # the decade labels only: no overlaps
        ax.set_xlabel("wall time per unit simulated time [s]")
        ax.set_ylabel("relative error")
        ax.legend(fontsize=6)
    ax1.set_title("binary collision, e = 0.8: e (labels: t_c/dt)", fontsize=9)
    ax2.set_title("binary collision, e = 0.8: t_c", fontsize=9)
    ax3.set_ylabel("max |E − E0| / E0")
    ax3.set_title(f"elastic frictionless packing ({t_end:g} time units)", fontsize=9)
    fig.tight_layout()
    return fig
