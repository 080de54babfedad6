"""Numerical stability on stiff and extreme cases: the stability matrix (~600 cells).

Each cell is a small system pushed to an extreme and run with the energy books kept:

- ``fault`` cells: a 4 × 4 fault of width W (**choice**: small, with a short preparation and a
  short driven window ``until``, so that the matrix runs in a few minutes on 2 cores), prepared
  and driven with the automatic dt (a tenth of the shortest contact) unless the cell sets the
  time step as ``steps`` = steps per grain–grain contact t_0/dt; a ``vibration`` cell shakes the
  bottom plate at that fraction of the time-step limit f_max = 1/(10 dt);
- ``packing`` cells: the elastic packing of :mod:`granfault.accuracy.integrator` with
  ``min_contact_steps=1`` (the engine's refusal below 5 steps per contact deliberately lowered),
  at time steps around and beyond the Verlet limit: these are the runs only the energy guard
  (:mod:`granfault.guard`) or the overlap guard can stop.

The cells: every value of every axis alone (the others at the baseline), all pairwise
combinations of the four non-baseline values of every two axes (both ends: the extreme corners
and their milder neighbours), a few triple corners, and the packing cells.

A cell ends as exactly one of

- ``stable``: the run finished, no overlap passed the guard, and the energy books close: the
  balance residual |E − E0 − W + D| stays under the guard's bound
  (:data:`granfault.guard.ENERGY_RESIDUAL_LIMIT` = 0.5 of max(|W|, D, |E0|), checked every 100
  steps by the package itself); its value is in the table;
- ``refused``: rejected up front, the message naming the limit (column ``limit``) and the fix;
- ``unstable``: the guard stopped the run; its step, particle and reason are in the table;

and anything else is a ``defect``: a non-finite number in a finished row, a residual past the
bound that nothing flagged, a guard stop without step or particle, any other exception, a cell
past its wall-time bound. The tests run a subset and require 0 defects; the full matrix is
``granfault stability --out DIR --workers 2``.
"""

from __future__ import annotations

import itertools
import math
import time
import traceback
from collections.abc import Iterable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import polars as pl

import granfault as gf
from granfault import guard
from granfault.errors import InstabilityError, Interrupted, InvalidParameterError
from granfault.fault.scene import BOTTOM, FaultParams
from granfault.tables import to_markdown

__all__ = [
    "AXES", "BASE", "BASELINE", "INTRO", "PACKING", "STATUSES", "TRIPLES", "WALL_LIMIT", "axis_values", "cells",
    "check_options", "defects", "matrix", "page", "render", "render_table", "run_cell", "summary",
]

#: Values per axis, mild to extreme; ``BASELINE`` holds each axis's baseline value (None: the
#: automatic dt / no vibration). ``steps``: steps per grain–grain contact t_0/dt (below 5 the
#: engine refuses); ``vibration``: the bottom plate's frequency over f_max = 1/(10 dt).
AXES: dict[str, tuple[float, ...]] = {
    "kn": (100.0, 500.0, 2e3, 2e4, 2e5),
    "restitution": (0.001, 0.05, 0.8, 0.99, 1.0),
    "mu": (0.0, 0.05, 0.2, 2.0, 100.0),
    "pressure": (1e-4, 0.01, 1.0, 20.0, 100.0),
    "width": (1.0, 2.0, 4.0, 10.0, 20.0),
    "v_drive": (0.0, 1e-4, 1e-2, 1.0, 10.0),
    "vibration": (0.01, 0.1, 0.5, 1.0, 2.0),
    "steps": (40.0, 20.0, 7.0, 5.2, 4.0, 1.1),
}
BASELINE: dict[str, float | None] = {"kn": 2e3, "restitution": 0.8, "mu": 0.2, "pressure": 1.0, "width": 4.0,
                                     "v_drive": 1e-2, "vibration": None, "steps": None}
#: The four values of each axis combined pairwise (both ends of the axis).
_ENDS: dict[str, tuple[float, ...]] = {
    **{k: tuple(v for v in vals if v != BASELINE[k]) for k, vals in AXES.items()},
    "vibration": (0.01, 0.5, 1.0, 2.0),
    "steps": (40.0, 5.2, 4.0, 1.1),
}

#: Triple corners: every combination of the two extremes of these three axes.
TRIPLES: tuple[tuple[str, str, str], ...] = (
    ("kn", "restitution", "mu"), ("kn", "pressure", "v_drive"), ("width", "v_drive", "vibration"),
    ("kn", "restitution", "steps"),
)

#: Packing cells: steps per contact t_0/dt × restitution × k_n, with ``min_contact_steps=1``.
PACKING: dict[str, tuple[float, ...]] = {
    "steps": (10.0, 5.0, 3.0, 2.5, 2.0, 1.5, 1.1),
    "restitution": (1.0, 0.8),
    "kn": (200.0, 2e3, 2e4, 2e5),
}

STATUSES = ("stable", "refused", "unstable", "defect")

#: The cells' fault: small box, short preparation (**choice**: a few tenths of a second a cell).
BASE = FaultParams(lx=4.0, ly=4.0, width=4.0, dt=None, compress_time=8.0, thermalize_time=4.0,
                   relax_time=4.0, kick_interval=2.0, record_every=100, seed=1)

#: Wall-time bound of one cell (s); a cell past it is a defect (a hang).
WALL_LIMIT = 120.0


def cells(quick: bool = False) -> list[dict[str, Any]]:
    """The matrix's cells: singles, pairs, triples (fault scene) and the packing cells.

    ``quick`` keeps a subset that runs in seconds and holds every status: the extremes of the
    cheap axes alone, two refused pairs, and four packing cells around the Verlet limit."""
    if quick:
        out: list[dict[str, Any]] = [{"kn": 100.0}, {"restitution": 1.0}, {"mu": 100.0}, {"pressure": 1e-4},
                                     {"v_drive": 10.0}, {"vibration": 1.0}, {"vibration": 2.0}, {"steps": 4.0},
                                     {"restitution": 0.001}, {"kn": 100.0, "pressure": 20.0}]
        out += [{"scene": "packing", "steps": s, "restitution": 1.0, "kn": 2e3} for s in (10.0, 2.5, 1.1)]
        return out
    out = []
    for name, values in AXES.items():
        out += [{name: v} for v in values]
    for a, b in itertools.combinations(AXES, 2):
        out += [{a: va, b: vb} for va in _ENDS[a] for vb in _ENDS[b]]
    for axes in TRIPLES:
        ends = [(AXES[k][0], AXES[k][-1]) for k in axes]
        out += [dict(zip(axes, combo, strict=True)) for combo in itertools.product(*ends)]
    out += [{"scene": "packing", "steps": s, "restitution": e, "kn": k}
            for s in PACKING["steps"] for e in PACKING["restitution"] for k in PACKING["kn"]]
    return out


def check_options(*, until: float, wall_limit: float = WALL_LIMIT) -> None:
    """Refuse a driven window or wall bound that is not a finite positive number (named error)."""
    for name, v in (("until", until), ("wall_limit", wall_limit)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise InvalidParameterError(
                f"invalid parameter `{name}`: must be a finite time > 0, got {v!r} (a cell must run to be judged)")


def _label(cell: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in cell.items())


def _limit_of(message: str) -> str:
    """The parameter an ``InvalidParameterError`` names (``invalid parameter `X```)."""
    start = message.find("`")
    end = message.find("`", start + 1)
    return message[start + 1:end] if 0 <= start < end else ""


def _packing(cell: dict[str, Any]) -> gf.System:
    from granfault.accuracy.integrator import _packing as packing

    c = gf.Contact(kn=float(cell.get("kn", 2e3)), restitution=float(cell.get("restitution", 1.0)), mu=0.0)
    t0 = math.pi * math.sqrt(0.5 / c.kn)
    return packing(contact=c, dt=t0 / float(cell.get("steps", 10.0)))


def _fault(cell: dict[str, Any], threads: int, base: FaultParams) -> tuple[gf.Fault, float | None]:
    params = replace(base, **{k: v for k, v in cell.items() if k in AXES and k not in ("vibration", "steps")})
    if cell.get("steps") is not None:
        params = replace(params, dt=math.pi * math.sqrt(0.5 / params.kn) / float(cell["steps"]))
    return gf.Fault.from_params(params, threads=threads), cell.get("vibration")


def run_cell(cell: dict[str, Any], *, until: float = 3.0, base: FaultParams = BASE, threads: int = 1,
             wall_limit: float = WALL_LIMIT) -> dict[str, Any]:
    """Run one cell; returns its row (see :func:`matrix` for the columns). Never raises for a
    cell's outcome: a failure that is not a refusal or a guard stop becomes a ``defect`` row."""
    check_options(until=until, wall_limit=wall_limit)
    scene = str(cell.get("scene", "fault"))
    axes = {k: v for k, v in cell.items() if k != "scene"}
    row: dict[str, Any] = {"label": _label(cell), "scene": scene, "kind": ("packing" if scene == "packing" else
                           {1: "single", 2: "pair"}.get(len(axes), "triple")),
                           **{k: float(axes[k]) if axes.get(k) is not None else float("nan") for k in AXES},
                           "status": "", "limit": "", "reason": "", "guard_reason": "", "guard_step": -1,
                           "guard_particle": -1, "dt": float("nan"), "steps_per_contact": float("nan"),
                           "energy_residual_relative": float("nan"), "max_overlap": float("nan"),
                           "ke_growth": float("nan"), "wall": 0.0}
    t0 = time.perf_counter()
    alarm = _Alarm(wall_limit)
    try:
        try:
            _run_into(row, axes, scene, until=until, base=base, threads=threads, wall_limit=wall_limit, t0=t0)
        except Interrupted:
            raise
        except Exception as exc:  # anything else is a defect, kept with its traceback tail
            row["status"] = "defect"
            row["reason"] = f"{type(exc).__name__}: {exc} | {traceback.format_exc(limit=-2)[-300:]}"
        finally:
            alarm.cancel()
    except _CellTimeout as exc:  # the alarm went off in a handler above, after the cell's own outcome
        alarm.cancel()
        row["status"], row["reason"] = "defect", str(exc)
    row["wall"] = time.perf_counter() - t0
    if row["wall"] > wall_limit and row["status"] != "defect":
        row["status"], row["reason"] = "defect", f"cell took {row['wall']:.1f} s (bound {wall_limit:g} s)"
    return row


def _run_into(row: dict[str, Any], axes: dict[str, Any], scene: str, *, until: float, base: FaultParams,
              threads: int, wall_limit: float, t0: float) -> None:
    """Run the cell and fill ``row`` (status and measurements); raises only for defects."""
    import warnings

    sim: gf.System | None = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # coarse-dt warnings: the table says the resolution
            if scene == "packing":
                sim = _packing(axes)
                vib = None
            else:
                sim, vib = _fault(axes, threads, base)
        row["dt"] = sim.dt
        row["steps_per_contact"] = min(c.steps_per_contact for c in sim.contact_scales())
        if vib is not None:
            sim.set_law(BOTTOM, "z", gf.Vibration(amplitude=0.01, frequency=float(vib) / (10.0 * sim.dt)))
        ke0 = sim.kinetic_energy()
        start = sim.time
        chunks = max(1, math.ceil(until / 0.5))
        for k in range(1, chunks + 1):  # chunks of <= 0.5 time units: the wall bound is checked between them
            sim.run(until=start + until * k / chunks)
            if time.perf_counter() - t0 > wall_limit:
                raise TimeoutError(f"cell past its wall-time bound of {wall_limit:g} s at t = {sim.time:.3g}")
        books = sim.energy_books()
        rel = books.residual / books.scale if books.scale > 0 else 0.0
        row["energy_residual_relative"] = rel
        row["max_overlap"] = sim.stats().max_overlap
        ke1 = sim.kinetic_energy()
        row["ke_growth"] = ke1 / ke0 if ke0 > 0 else float("nan") if ke1 > 0 else 1.0
        finite = all(math.isfinite(row[c]) for c in ("dt", "steps_per_contact", "energy_residual_relative",
                                                     "max_overlap")) and np.isfinite(sim.velocities()).all()
        if not finite:
            row["status"], row["reason"] = "defect", "a non-finite value in a finished run (silent NaN)"
        elif abs(rel) > guard.ENERGY_RESIDUAL_LIMIT:
            row["status"] = "defect"
            row["reason"] = f"energy residual {rel:.3g} of the scale past {guard.ENERGY_RESIDUAL_LIMIT} and not flagged"
        elif row["max_overlap"] > sim.config["max_overlap"]:
            row["status"], row["reason"] = "defect", f"overlap {row['max_overlap']:.3g} past the guard, not flagged"
        else:
            row["status"] = "stable"
    except InvalidParameterError as exc:
        row["status"], row["reason"], row["limit"] = "refused", str(exc), _limit_of(str(exc))
        if not row["limit"]:
            row["status"] = "defect"
    except InstabilityError as exc:
        row["status"], row["reason"] = "unstable", str(exc)
        row["guard_reason"] = str(exc.reason or "")
        row["guard_step"] = int(exc.step) if exc.step is not None else -1
        row["guard_particle"] = int(exc.particle) if exc.particle is not None else -1
        if row["guard_step"] < 0 or row["guard_particle"] < 0 or not row["guard_reason"]:
            row["status"] = "defect"
        if sim is not None:  # the books where the guard left the state (its sign: created or lost)
            books = sim.energy_books()
            row["energy_residual_relative"] = books.residual / books.scale if books.scale > 0 else float("nan")


class _CellTimeout(Exception):
    """Raised by the wall-time alarm inside a cell (a hang is a defect)."""


class _Alarm:
    """A SIGALRM after ``seconds`` that raises :class:`_CellTimeout` in this thread: the engine
    checks signals between its chunks of steps, so a cell stuck in a long run (preparation
    included) is stopped too. Only in a main thread on a system with ``setitimer`` (pool workers
    and in-process runs; a Dask worker's thread relies on the check between chunks)."""

    def __init__(self, seconds: float):
        import signal
        import threading

        self._old: Any = None
        self.armed = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
        if self.armed:
            def fire(signum: int, frame: Any) -> None:
                raise _CellTimeout(f"cell past its wall-time bound of {seconds:g} s")

            self._old = signal.signal(signal.SIGALRM, fire)
            signal.setitimer(signal.ITIMER_REAL, seconds)

    def cancel(self) -> None:
        if self.armed:
            import signal

            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, self._old if self._old is not None else signal.SIG_DFL)
            self.armed = False


def matrix(cell_list: Iterable[dict[str, Any]] | None = None, *, until: float = 3.0, base: FaultParams = BASE,
           wall_limit: float = WALL_LIMIT, workers: int = 1, client: Any = None,
           progress: bool = False) -> pl.DataFrame:
    """Run every cell (default :func:`cells`) through :func:`granfault.sweep.sweep` and return
    the table: the axes' values (NaN: baseline), label, scene, kind, status, limit (refused:
    the parameter named), reason, guard_reason / guard_step / guard_particle (unstable), dt,
    steps_per_contact, energy_residual_relative, max_overlap, ke_growth, wall [s]."""
    from granfault.sweep import sweep

    check_options(until=until, wall_limit=wall_limit)
    todo = list(cell_list if cell_list is not None else cells())
    rows = sweep(_task, [(c, until, base, wall_limit) for c in todo], workers=workers, client=client,
                 progress=progress, label="cells")
    return pl.DataFrame(rows, infer_schema_length=None)


def _task(cell: dict[str, Any], until: float, base: FaultParams, wall_limit: float) -> dict[str, Any]:
    return run_cell(cell, until=until, base=base, wall_limit=wall_limit)


def summary(table: pl.DataFrame) -> dict[str, Any]:
    """Counts per status, per kind, per axis × status, the limits that refused cells, and the
    worst residuals among stable cells."""
    counts = {s: int((table["status"] == s).sum()) for s in STATUSES}
    per_axis = []
    for ax in AXES:
        sub = table.filter(pl.col(ax).is_not_nan())
        per_axis.append({"axis": ax, "cells": sub.height,
                         **{s: int((sub["status"] == s).sum()) for s in STATUSES}})
    limits = (table.filter(pl.col("status") == "refused").group_by("limit").len()
              .sort(["len", "limit"], descending=[True, False]))
    guards = (table.filter(pl.col("status") == "unstable").group_by("guard_reason").len()
              .sort(["len", "guard_reason"], descending=[True, False]))
    worst = (table.filter(pl.col("status") == "stable")
             .with_columns(pl.col("energy_residual_relative").abs().alias("abs_residual"))
             .sort("abs_residual", descending=True).head(10)
             .select("label", "scene", "steps_per_contact", "energy_residual_relative", "max_overlap", "wall"))
    return {"counts": counts, "per_axis": pl.DataFrame(per_axis), "limits": limits, "guards": guards,
            "worst": worst}


def _short(r: str, n: int = 140) -> str:
    return r if len(r) <= n else r[:n - 3] + "..."


def render(table: pl.DataFrame, *, meta: dict[str, Any] | None = None, full: bool = True) -> str:
    """The Markdown page: summary (counts per status and per axis, refusing limits, guard
    reasons, worst stable residuals), then the full table in a collapsed section."""
    s = summary(table)
    c = s["counts"]
    lines = [f"**{table.height} cells**: " + ", ".join(f"{k}: {v}" for k, v in c.items()) + ".", ""]
    if meta:
        lines += ["Run: " + ", ".join(f"{k} = {v}" for k, v in meta.items()) + ".", ""]
    kinds = table.group_by("kind").len().sort("kind")
    lines += ["Cells per kind: " + ", ".join(f"{k}: {n}" for k, n in kinds.iter_rows()) + ".", "",
              "### Per axis (the cells that set the axis)", "", to_markdown(s["per_axis"]), "",
              "### Limits that refused cells", "", to_markdown(s["limits"].rename({"len": "cells"})), "",
              "### What the guard stopped", "", to_markdown(s["guards"].rename({"len": "cells"})), "",
              "### Worst energy residuals among stable cells", "", to_markdown(s["worst"], floatfmt=".3g"), ""]
    if full:
        lines += [render_table(table)]
    return "\n".join(lines)


INTRO = """\
# Stability matrix

`granfault stability --out DIR --workers 2` regenerates this page and its table (Parquet with
the run metadata, beside this page in `stability/stability.parquet`); `--quick` runs the 13-cell
subset the tests use. The cells (module `granfault.accuracy.stability`):

- **fault** cells: a 4 × 4 fault of width W prepared in 16 time units and driven for 3, with the
  automatic dt (a tenth of the shortest contact) unless the cell sets `steps` = t_0/dt, the
  steps per grain–grain contact (the engine refuses fewer than 5); `vibration` shakes the bottom
  plate at that fraction of the time-step limit f_max = 1/(10 dt) (amplitude 0.01 d);
- **packing** cells: the elastic packing of the accuracy study with `min_contact_steps=1` (the
  engine's refusal deliberately lowered) at 10 down to 1.1 steps per contact: the runs that only
  a guard can stop.

Axes (baseline in bold): k_n 100, 500, **2000**, 2e4, 2e5; e 0.001, 0.05, **0.8**, 0.99, 1;
μ 0, 0.05, **0.2**, 2, 100; P0 1e-4, 0.01, **1**, 20, 100; W 1, 2, **4**, 10, 20;
V 0, 1e-4, **0.01**, 1, 10; f/f_max **none**, 0.01, 0.1, 0.5, 1, 2; steps **auto (10)**, 40, 20, 7,
5.2, 4, 1.1. Cells: every value alone; for every two axes all 16 combinations of their four
non-baseline values at both ends (f: 0.01, 0.5, 1, 2; steps: 40, 5.2, 4, 1.1); the triple corners
(both extremes) of (k_n, e, μ), (k_n, P0, V), (W, V, f), (k_n, e, steps); the packing cells
(steps 10, 5, 3, 2.5, 2, 1.5, 1.1 × e 1, 0.8 × k_n 200 … 2e5).

Each cell ends as exactly one of: **stable** (finished, overlaps under the 0.2 d guard, the
balance residual E − E0 − W + D within the energy guard's bound of 0.5 of
max(|W|, D, |E0|); its value is in the table), **refused** (rejected up front; column `limit` is
the parameter the message names, with the fix), **unstable** (a guard stopped it: step, particle
and reason in the table; `energy_residual_relative` is then the books where it stopped: > 0
energy created by the integration, < 0 energy lost that the books do not count). Anything else
is a **defect** (a non-finite value in a finished row, a residual past the bound or an overlap past
the guard that nothing flagged, a guard stop without step or particle, any other exception, a cell
past its 120 s wall bound); there must be none.

The energy guard is the package's (`granfault.guard`, in `System.run`/`steps`/`run_many`): with
energy books kept, every 100 steps, |residual| > 0.5 · scale stops the run with
`InstabilityError(reason="energy")` naming the step, the grain with the largest kinetic energy,
the residual and the fix. Why the residual and 0.5: a stable run's residual is first order in dt
and small (see the worst stable cells below), an unstable one grows exponentially; kinetic energy
is no criterion (a released compressed packing multiplies it tenfold legitimately, a drive pumps
any amount in); books off by half of all the energy the run ever had or received leave it without
meaningful energetics.

What the matrix found (the cells are deterministic: a rerun gives the same statuses):

- **Heavy damping at an accepted dt blows up.** e = 0.001 and 0.05 with `steps` = 5.2 (both
  up-front limits pass: ≥ 5 steps per contact and γ_n·dt = 1.1, 0.83 < 2) create energy; the energy
  guard stops them at step 53 (residual +1.0 of the scale). Outside the matrix: e = 0.05 is
  stable at 7 steps (γ_n·dt = 0.62), unstable at 6 (0.72); e = 0.001 is unstable down to 7 steps
  (0.82) and stable at the automatic dt (0.57). The engine's dashpot limit γ_n·dt < 2 is that of
  one contact; a grain with z contacts is damped at about z·(m_eff/m)·γ_n, so a dense packing
  (z ≈ 6) needs γ_n·dt ≲ 0.7. The refusal belongs in the engine's dt check (`validate.rs`).
- **The books miss a sink with μ ≫ 1.** Several fault cells with μ = 100 finish with residuals
  down to −0.40 (stable, listed below) and three, with e ≥ 0.99, pass −0.5 (stopped, "lost without
  being booked"). The residual does not shrink with dt (e = 1, μ = 100: −0.78, −0.95, −0.70 of the
  scale at t = 1 with 10, 20, 40 steps per contact), so it is not integration error; binary oblique
  collisions at μ = 100 conserve energy to 2e-4, so the unbooked loss is in the long-lived contacts
  of the dense gouge (tangential-spring bookkeeping, engine side).
- **A vibration at f_max with e = 1** loses 0.52 of the scale unbooked (10 steps per period: the
  prescribed plate's work is booked to first order in its period).
- Under-resolved packings (`min_contact_steps=1`): with e = 1, 3 and 2.5 steps per contact are
  stopped by the energy guard (k_n = 200 at 3 steps finishes at +0.22); with e = 0.8 they finish
  with residuals up to +0.42; 2 steps and fewer are stopped by the overlap guard within 12 steps.
  None is silent. At the engine's default minimum of 5 steps the stiffest elastic packing
  (k_n = 2e5, e = 1) already gains +0.41 of its energy in 3 time units: a longer run is stopped.
"""


def page(table: pl.DataFrame, *, meta: dict[str, Any] | None = None) -> str:
    """The whole ``docs/stability.md``: the fixed introduction, the summary, the guard's stops
    among the fault cells, and the full table (collapsed)."""
    fault_stops = table.filter((pl.col("status") == "unstable") & (pl.col("scene") == "fault")).select(
        "label", "guard_reason", "guard_step", "guard_particle", "steps_per_contact", "energy_residual_relative")
    parts = [INTRO, "## Summary", "", render(table, meta=meta, full=False), "",
             "### Fault cells the guard stopped", "", to_markdown(fault_stops, floatfmt=".3g"), "",
             "## The table", "", render_table(table)]
    return "\n".join(parts) + "\n"


def render_table(table: pl.DataFrame) -> str:
    """The full table as a collapsed Markdown section."""
    short = table.select(
        "label", "status", "dt", "steps_per_contact", "energy_residual_relative", "max_overlap",
        "guard_step", "guard_particle", "wall",
        pl.col("reason").map_elements(_short, return_dtype=pl.String))
    return "\n".join(["<details><summary>All " + str(table.height) + " cells (also in the Parquet)</summary>",
                      "", to_markdown(short, floatfmt=".3g"), "", "</details>"])


def defects(table: pl.DataFrame) -> pl.DataFrame:
    """The rows that are neither stable, refused nor unstable."""
    return table.filter(~pl.col("status").is_in(list(STATUSES[:3])))


def axis_values() -> dict[str, Sequence[float]]:
    """The axes and their values, for the run metadata."""
    return {k: list(v) for k, v in AXES.items()}
