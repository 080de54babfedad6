"""Numerical stability on stiff and extreme cases: the stability matrix.

Each cell is a small fault (5 × 5 box; **choice**: small enough that the matrix runs in a few
minutes on 2 cores) prepared and driven with the *automatic* time step (a tenth of the shortest
contact) for ``until`` time units, with one or more parameters pushed to an extreme. A cell
ends in one of three ways:

- ``stable``: the run finished, no overlap passed the guard, and the energy books close: the
  balance residual stays below ``residual_limit`` (default 0.25) of the energy scale
  max(|W|, D, |E0|). Its value is in the table: it is the accuracy of the cell, first order in
  dt (see :mod:`granfault.accuracy.integrator`);
- ``refused``: the parameters were rejected up front, with a message saying which limit they
  hit and what to change (e.g. P0/k_n too large, a vibration under-resolved);
- ``unstable``: the guard stopped the run (never silent: the reason, step and particle are kept).

A cell that is neither ``stable`` nor ``refused`` is a defect of the engine; the tests run a
subset and require exactly that. The full matrix is ``granfault stability --out DIR``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

import polars as pl

import granfault as gf
from granfault.errors import GranfaultError, InstabilityError, InvalidParameterError
from granfault.fault.scene import BOTTOM, FaultParams
from granfault.tables import to_markdown

__all__ = ["AXES", "BASE", "CORNERS", "VIBRATION_FRACTIONS", "cells", "matrix", "render", "run_cell"]

#: The values the issue asks for, per parameter (baseline: the review's values).
AXES: dict[str, tuple[float, ...]] = {
    "kn": (200.0, 2e3, 2e4, 2e5),
    "restitution": (0.05, 0.5, 0.8, 0.99, 1.0),
    "mu": (0.0, 0.2, 1.0, 10.0),
    "pressure": (0.01, 1.0, 100.0),
    "width": (2.0, 5.0, 10.0, 40.0),
    "v_drive": (1e-4, 1e-2, 1.0),
}

#: Bottom-plate vibrations as multiples of the time-step limit f_max = 1/(10 dt); 2 is refused.
VIBRATION_FRACTIONS = (0.01, 0.1, 0.5, 1.0, 2.0)

#: Combined extremes: the stiffest, most elastic, most frictional, most loaded corners.
CORNERS: tuple[dict[str, float], ...] = (
    {"kn": 2e5, "restitution": 1.0, "mu": 10.0, "pressure": 100.0},
    {"kn": 2e5, "restitution": 0.05, "mu": 0.0, "v_drive": 1.0},
    {"kn": 200.0, "restitution": 0.99, "pressure": 0.01, "width": 40.0},
    {"kn": 200.0, "pressure": 100.0},
)

BASE = FaultParams(lx=5.0, ly=5.0, width=5.0, dt=None, compress_time=30.0, thermalize_time=20.0,
                   relax_time=20.0, kick_interval=5.0, seed=1)


def cells(quick: bool = False) -> list[dict[str, Any]]:
    """The matrix: one parameter at a time around the baseline, the corners, the vibrations.

    ``quick`` keeps one extreme per axis plus two corners (for tests)."""
    out: list[dict[str, Any]] = []
    for name, values in AXES.items():
        chosen = (values[0], values[-1]) if quick else values
        out += [{name: v} for v in chosen]
    out += list(CORNERS[:2] if quick else CORNERS)
    out += [{"vibration": f} for f in ((0.5, 2.0) if quick else VIBRATION_FRACTIONS)]
    return out


def run_cell(cell: dict[str, Any], *, until: float = 10.0, residual_limit: float = 0.25,
             base: FaultParams = BASE, threads: int = 1) -> dict[str, Any]:
    """Run one cell; returns its row (status, reason, dt, resolution, residual, overlap, wall)."""
    vib = cell.get("vibration")
    params = replace(base, **{k: v for k, v in cell.items() if k != "vibration"})
    row: dict[str, Any] = {**{k: float("nan") for k in AXES}, **{k: getattr(params, k) for k in AXES},
                           "vibration_fraction": float("nan") if vib is None else float(vib),
                           "label": ", ".join(f"{k}={v:g}" for k, v in cell.items()),
                           "status": "", "reason": "", "dt": float("nan"), "steps_per_contact": float("nan"),
                           "energy_residual_relative": float("nan"), "max_overlap": float("nan"), "wall": 0.0}
    t0 = time.perf_counter()
    try:
        f = gf.Fault.from_params(params, threads=threads)
        row["dt"] = f.dt
        row["steps_per_contact"] = min(c.steps_per_contact for c in f.contact_scales())
        if vib is not None:
            f_max = 1.0 / (10.0 * f.dt)
            f.set_law(BOTTOM, "z", gf.Vibration(amplitude=0.01, frequency=vib * f_max))
        f.run(until=until)
        err = f.error_indicators()
        rel = err.energy_residual_relative
        row["energy_residual_relative"] = rel
        row["max_overlap"] = err.max_overlap
        ok = math.isfinite(rel) and abs(rel) < residual_limit
        row["status"] = "stable" if ok else "drifting"
        row["reason"] = "" if ok else f"energy residual {rel:.2g} of the energy scale (limit {residual_limit})"
    except InvalidParameterError as exc:
        row["status"], row["reason"] = "refused", str(exc)
    except InstabilityError as exc:
        row["status"], row["reason"] = "unstable", str(exc)
    except GranfaultError as exc:  # any other named failure is reported, never hidden
        row["status"], row["reason"] = "error", str(exc)
    row["wall"] = time.perf_counter() - t0
    return row


def matrix(cell_list: Iterable[dict[str, Any]] | None = None, **kwargs: Any) -> pl.DataFrame:
    """Run every cell (default :func:`cells`) and return the table."""
    return pl.DataFrame([run_cell(c, **kwargs) for c in (cell_list if cell_list is not None else cells())])


def render(table: pl.DataFrame) -> str:
    """A Markdown summary of the matrix: one line per cell, then the totals."""
    short = table.select(
        "label", "status", "dt", "steps_per_contact", "energy_residual_relative", "max_overlap", "wall",
        pl.col("reason").map_elements(lambda r: r if len(r) < 160 else r[:157] + "...", return_dtype=pl.String))
    counts = table.group_by("status").len().sort("status")
    totals = "Totals: " + ", ".join(f"{s}: {n}" for s, n in counts.iter_rows())
    return to_markdown(short, floatfmt=".2g") + "\n\n" + totals
