"""Figures of the accuracy studies (see :mod:`granfault.figures` for the plotting rule)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import polars as pl

from granfault.figures import figure_or_new

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_work_precision"]


def plot_work_precision(coll: pl.DataFrame, drift: pl.DataFrame, *, t_end: float = 20.0,
                        fig: Figure | None = None) -> Figure:
    """Log-log error against wall time, one point per t_c/dt.

    The cost axis is what that time step costs a real run: wall seconds per unit of simulated
    time of the dense packing of :func:`~granfault.accuracy.integrator.elastic_drift` (a two-grain
    collision costs nothing measurable). Left: the spread over onset phases of e and the error of t_c; right: the
    packing's energy drift. Returns the figure.
    """
    cost = dict(zip(drift["steps_per_contact"].to_list(), (drift["wall"] / t_end).to_list()))
    c = coll.filter(pl.col("steps_per_contact").is_in(list(cost)))
    x = [cost[s] for s in c["steps_per_contact"]]
    fig = figure_or_new(fig, size=(9, 3.6))
    ax1, ax2 = fig.subplots(1, 2)
    ax1.loglog(x, c["e_spread"], "o-", label="spread of e over onset phases")
    ax1.loglog(x, c["e_max_error"], "^--", label="worst error of e")
    ax1.loglog(x, c["tc_mean_error"].abs(), "s-", label="error of t_c")
    for xi, y, s in zip(x, c["e_spread"], c["steps_per_contact"]):
        ax1.annotate(f"{s:.0f}", (xi, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax1.set_xlabel("wall time per unit simulated time [s]")
    ax1.set_ylabel("relative error")
    ax1.set_title("binary collision, e = 0.8 (labels: t_c/dt)")
    ax1.legend(fontsize=7)
    ax2.loglog(drift["wall"] / t_end, drift["max_error"], "o-")
    for xi, y, s in zip(drift["wall"] / t_end, drift["max_error"], drift["steps_per_contact"]):
        ax2.annotate(f"{s:.0f}", (xi, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax2.set_xlabel("wall time per unit simulated time [s]")
    ax2.set_ylabel("max |E − E0| / E0")
    ax2.set_title(f"elastic frictionless packing ({t_end:g} time units)")
    fig.tight_layout()
    return fig
