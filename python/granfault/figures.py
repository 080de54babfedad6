"""The plotting rule shared by every study's ``plots`` module.

A plotting function takes ``ax=None`` (one panel) or ``fig=None`` (several panels) and returns
the :class:`matplotlib.figure.Figure` it drew on. Without an ``ax``/``fig`` it builds a new
``matplotlib.figure.Figure`` directly, never through pyplot, so the library neither picks a
backend (no ``matplotlib.use``) nor adds figures to pyplot's global list: a notebook keeps its
own backend, and a script or the CLI writes the figure with :func:`save_figure`. matplotlib is
imported only when a figure is made.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["axes_or_new", "figure_of", "figure_or_new", "save_figure"]


def figure_or_new(fig: Figure | None = None, *, size: tuple[float, float] = (6.4, 4.4)) -> Figure:
    """``fig``, or a new figure of ``size`` inches (default 6.4 × 4.4) outside pyplot."""
    if fig is not None:
        return fig
    from matplotlib.figure import Figure

    return Figure(figsize=size)


def axes_or_new(ax: Axes | None = None, *, size: tuple[float, float] = (6.4, 4.4)) -> Axes:
    """``ax``, or the single axes of a new figure of ``size`` inches (see :func:`figure_or_new`)."""
    return ax if ax is not None else figure_or_new(size=size).add_subplot()


def figure_of(ax: Axes) -> Figure:
    """The figure ``ax`` draws on (the root figure when ``ax`` sits in a subfigure)."""
    from matplotlib.figure import Figure

    fig = ax.figure
    return fig if isinstance(fig, Figure) else fig.figure


def save_figure(fig: Figure, path: str | Path, *, dpi: int = 130, **savefig: Any) -> Path:
    """Write ``fig`` to ``path`` (PNG unless the suffix says otherwise; parent directories are
    created) at ``dpi`` (default 130); further keywords go to ``Figure.savefig``. Returns the path.

    Example::

        from granfault.fault.plots import plot_staircase
        save_figure(plot_staircase(fault.timeseries(), fault.slips()), "staircase.png")
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, **savefig)
    return path
