"""Slip catalogue: slip events detected from the motion of the top plate of a granular fault.

The criterion (a choice; docs/model.md §3 gives none)
-------------------------------------------------
The spring pulls the top plate with F = k_d (V t - x), so the shear stress falls exactly while
the plate moves faster than the drive, ``plate_vx > V``. A slip is therefore defined on
``plate_vx`` with two thresholds (hysteresis):

1. A *run* is a maximal stretch of consecutive samples with ``plate_vx > v_off``.
2. A run is a slip if somewhere inside it ``plate_vx > v_on`` (``v_on >= v_off``). Runs that
   never reach ``v_on`` (slow creep, noise) are ignored.
3. Each slip is bracketed by the quiet sample just before its run and the one just after it:
   ``t_start``/``t_end`` are the times of those samples, so times are resolved to the recording
   interval and the size, stress drop and frictions are all read at the same two samples.
4. Slips whose quiet gap ``t_start(next) - t_end(previous)`` is shorter than ``merge_gap`` are
   merged into one (the velocity of a slip can dip below ``v_off`` for a moment).
5. Slips with ``duration < min_duration`` or ``size < min_size`` are dropped (after merging).
6. A slip with ``size >= large_size`` is of kind ``"large"``, otherwise ``"micro"``.
7. A slip whose run touches the first or the last sample of the record is kept with
   ``complete = False``: its start or end lies outside the record, so its size, duration and
   stress drop are only lower bounds. Statistics should use complete events only.

Defaults (all choices) and why:

- ``v_on = drive_velocity``: the plate outruns the drive, i.e. the stress is dropping.
- ``v_off = 0.5 * drive_velocity``: the event extends down to half the drive velocity on both
  sides, well above the stick-phase noise (stick means ``plate_vx`` well below V) while catching
  almost all of the displacement of the slip.
- ``merge_gap = 2.0`` (time units sqrt(m/k_d)): longer than one period of the fault's acoustic
  oscillation (2 pi / omega_AF ~ 1.4 in the review, omega_AF = 1.4 pi) so that a slip whose
  velocity oscillates counts once, and far shorter than the ~300 time units between the
  microslips quoted in the review (t = 0, 321, 576, 890).
- ``min_duration = 0`` and ``min_size = 0``: keep everything the thresholds find; the
  Gutenberg–Richter fit chooses its own lower cutoff. Raise them when the stick-phase noise of
  ``plate_vx`` reaches ``v_on``.
- ``large_size = 0.5`` d: the review's microslips are < 0.1 d and its large slips are ~1–20 d;
  half a grain diameter sits in the empty gap between them.

Schema of the catalogue (one row per slip, in time order)
---------------------------------------------------------
``event`` Int64 (0, 1, ...), ``t_start``, ``t_end``, ``duration`` (time units), ``size``
(plate displacement along x, d), ``stress_drop`` (shear stress before minus after, units of
k_d/d; positive when the slip released stress), ``peak_velocity`` (max ``plate_vx``, d per time
unit), ``friction_before``, ``friction_after`` (sigma/P at ``t_start`` and ``t_end``), all
Float64; ``kind`` String (``"large"``/``"micro"``); ``complete`` Boolean.

A catalogue built part by part (long runs)
------------------------------------------
:func:`settled_slips` catalogues a series that arrives in parts (``granfault run fault`` at each
checkpoint) with :func:`detect_slips` itself: it returns the slips no later sample can change and
the row from which the series must be kept (the carry-over: the open slip, and the quiet stretch
within which a later slip could still merge with the last one). Detection restarts only at a
quiet sample at least ``merge_gap`` after the sample that closed the last slip, where nothing
before it can grow into or merge with anything after it, so the parts' slips, concatenated, are
exactly ``detect_slips`` of the whole series, wherever the parts begin and end. The carry-over
is as long as the open slip plus ``merge_gap`` (a stick phase whose noise keeps reaching ``v_on``
within ``merge_gap`` is one open slip to the detector, and is carried over whole).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import polars as pl

from granfault import checks
from granfault.errors import InvalidParameterError
from granfault.tables import require_columns

__all__ = [
    "DEFAULT_DRIVE_VELOCITY",
    "DEFAULT_LARGE_SIZE",
    "DEFAULT_MERGE_GAP",
    "REQUIRED_COLUMNS",
    "SLIP_SCHEMA",
    "SlipCriterion",
    "detect_slips",
    "empty_catalogue",
    "inter_event_times",
    "settled_slips",
    "slip_criterion",
]

#: Drive velocity V of the baseline fault (docs/model.md §3), d per time unit.
DEFAULT_DRIVE_VELOCITY = 0.01
#: Shortest quiet gap that separates two slips (choice, see the module docstring), time units.
DEFAULT_MERGE_GAP = 2.0
#: Size from which a slip is "large" (choice, see the module docstring), d.
DEFAULT_LARGE_SIZE = 0.5

#: Columns of the time series that :func:`detect_slips` reads.
REQUIRED_COLUMNS = ("t", "plate_x", "plate_vx", "shear_stress", "friction")

SLIP_SCHEMA = {
    "event": pl.Int64,
    "t_start": pl.Float64,
    "t_end": pl.Float64,
    "duration": pl.Float64,
    "size": pl.Float64,
    "stress_drop": pl.Float64,
    "peak_velocity": pl.Float64,
    "friction_before": pl.Float64,
    "friction_after": pl.Float64,
    "kind": pl.String,
    "complete": pl.Boolean,
}


@dataclass(frozen=True)
class SlipCriterion:
    """The resolved, validated slip criterion; ``as_dict()`` is ready for Parquet metadata.

    Velocities in d per time unit, times in sqrt(m/k_d), sizes in d. See the module docstring
    for the meaning of each field and the reason for each default.
    """

    drive_velocity: float
    v_on: float
    v_off: float
    merge_gap: float
    min_duration: float
    min_size: float
    large_size: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def slip_criterion(*, drive_velocity: float = DEFAULT_DRIVE_VELOCITY,
                   v_on: float | None = None, v_off: float | None = None,
                   merge_gap: float = DEFAULT_MERGE_GAP, min_duration: float = 0.0,
                   min_size: float = 0.0,
                   large_size: float = DEFAULT_LARGE_SIZE) -> SlipCriterion:
    """Resolve the defaults of the slip criterion and check the values.

    ``v_on`` defaults to ``drive_velocity`` and ``v_off`` to ``0.5 * drive_velocity``; the
    other arguments are as in :func:`detect_slips`. Raises :class:`InvalidParameterError`
    naming the parameter for a non-finite or negative value, or for ``v_off > v_on``.
    """
    v_on = drive_velocity if v_on is None else v_on
    v_off = 0.5 * drive_velocity if v_off is None else v_off
    crit = SlipCriterion(float(drive_velocity), float(v_on), float(v_off), float(merge_gap),
                         float(min_duration), float(min_size), float(large_size))
    for name, value in crit.as_dict().items():
        if not np.isfinite(value) or value < 0:
            raise InvalidParameterError(
                f"slip criterion: {name} = {value!r}; it must be finite and >= 0")
    for name in ("drive_velocity", "v_on", "large_size"):
        if getattr(crit, name) == 0:
            raise InvalidParameterError(f"slip criterion: {name} must be > 0, got 0")
    if crit.v_off > crit.v_on:
        raise InvalidParameterError(
            f"slip criterion: v_off = {crit.v_off} exceeds v_on = {crit.v_on}; the release "
            "threshold must not be above the onset threshold (lower v_off or raise v_on)")
    return crit


def empty_catalogue() -> pl.DataFrame:
    """A slip catalogue with no rows and the documented schema."""
    return pl.DataFrame(schema=SLIP_SCHEMA)


def _columns(ts: pl.DataFrame) -> dict[str, np.ndarray]:
    """The required columns as float64 arrays, after checking presence, finiteness and t."""
    require_columns(ts, REQUIRED_COLUMNS, "detect_slips",
                    f"it needs {list(REQUIRED_COLUMNS)} (record them, or rename yours to these names)")
    cols = {c: ts.get_column(c).cast(pl.Float64).to_numpy() for c in REQUIRED_COLUMNS}
    for name, values in cols.items():
        if not np.all(np.isfinite(values)):
            raise InvalidParameterError(
                f"detect_slips: column {name!r} holds NaN, inf or null values; drop or "
                "repair those rows first")
    if np.any(np.diff(cols["t"]) <= 0):
        raise InvalidParameterError(
            "detect_slips: column 't' must be strictly increasing; sort the series and "
            "drop duplicated times")
    return cols


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last index of every maximal run of True in ``mask``."""
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.diff(padded)
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1


def _slip_runs(vx: np.ndarray, crit: SlipCriterion) -> tuple[np.ndarray, np.ndarray]:
    """First and last index of every run of ``vx > v_off`` that reaches ``v_on`` (the slips
    before merging)."""
    first, last = _runs(vx > crit.v_off)
    n_on = np.concatenate(([0], np.cumsum(vx > crit.v_on)))  # n_on[i] = count in vx[:i]
    keep = n_on[last + 1] > n_on[first]
    return first[keep], last[keep]


def _slip_brackets(vx: np.ndarray, t: np.ndarray, crit: SlipCriterion
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bracketing sample indices (start, end) and completeness of every slip, merged."""
    n = len(vx)
    first, last = _slip_runs(vx, crit)
    starts = np.maximum(first - 1, 0)
    ends = np.minimum(last + 1, n - 1)
    complete = (first > 0) & (last < n - 1)
    merged_s: list[Any] = []
    merged_e: list[Any] = []
    merged_c: list[Any] = []
    for s, e, c in zip(starts, ends, complete):
        if merged_s and t[s] - t[merged_e[-1]] < crit.merge_gap:
            merged_e[-1] = e
            merged_c[-1] = merged_c[-1] and c
        else:
            merged_s.append(s)
            merged_e.append(e)
            merged_c.append(c)
    return (np.array(merged_s, dtype=np.int64), np.array(merged_e, dtype=np.int64),
            np.array(merged_c, dtype=bool))


def detect_slips(ts: pl.DataFrame, *, drive_velocity: float = DEFAULT_DRIVE_VELOCITY,
                 v_on: float | None = None, v_off: float | None = None,
                 merge_gap: float = DEFAULT_MERGE_GAP, min_duration: float = 0.0,
                 min_size: float = 0.0,
                 large_size: float = DEFAULT_LARGE_SIZE) -> pl.DataFrame:
    """Catalogue the slip events of a fault time series; one row per slip.

    Parameters
    ----------
    ts : polars.DataFrame
        The fault time series; reads ``t``, ``plate_x``, ``plate_vx``, ``shear_stress`` and
        ``friction`` (any sampling, ``t`` strictly increasing).
    drive_velocity : float, default 0.01
        Drive velocity V of the spring, d per time unit; sets the default thresholds.
    v_on : float, optional
        Onset threshold on ``plate_vx``, d per time unit; default ``drive_velocity``.
    v_off : float, optional
        Release threshold on ``plate_vx`` (``<= v_on``); default ``0.5 * drive_velocity``.
    merge_gap : float, default 2.0
        Slips separated by a quiet gap shorter than this (time units) are merged.
    min_duration : float, default 0
        Slips shorter than this (time units) are dropped.
    min_size : float, default 0
        Slips smaller than this (d) are dropped.
    large_size : float, default 0.5
        Slips of at least this size (d) are ``"large"``, the others ``"micro"``.

    Returns the catalogue with the schema of the module docstring (empty, with that schema,
    when the series is empty or has no slip). The criterion and the reason for each default
    are in the module docstring. Raises :class:`InvalidParameterError` for a missing column,
    non-finite data, a non-increasing ``t`` or a bad threshold.

    Example: a series sampled every 0.5 with ``plate_vx`` = 0.5 for 100 < t < 120 and 0
    elsewhere gives one large slip of size ~10 with ``t_start`` = 100 and ``t_end`` = 120 (the
    quiet samples around the motion).
    """
    crit = slip_criterion(drive_velocity=drive_velocity, v_on=v_on, v_off=v_off,
                          merge_gap=merge_gap, min_duration=min_duration, min_size=min_size,
                          large_size=large_size)
    cols = _columns(ts)
    if len(cols["t"]) == 0:
        return empty_catalogue()
    t, x, vx = cols["t"], cols["plate_x"], cols["plate_vx"]
    s, e, complete = _slip_brackets(vx, t, crit)
    if len(s) == 0:
        return empty_catalogue()
    sigma, mu = cols["shear_stress"], cols["friction"]
    size = x[e] - x[s]
    duration = t[e] - t[s]
    cat = pl.DataFrame({
        "event": np.arange(len(s), dtype=np.int64),
        "t_start": t[s],
        "t_end": t[e],
        "duration": duration,
        "size": size,
        "stress_drop": sigma[s] - sigma[e],
        "peak_velocity": np.array([vx[a:b + 1].max() for a, b in zip(s, e)]),
        "friction_before": mu[s],
        "friction_after": mu[e],
        "kind": np.where(size >= crit.large_size, "large", "micro"),
        "complete": complete,
    }, schema=SLIP_SCHEMA)
    cat = cat.filter((pl.col("duration") >= crit.min_duration)
                     & (pl.col("size") >= crit.min_size))
    return cat.with_columns(pl.int_range(pl.len(), dtype=pl.Int64).alias("event"))


def inter_event_times(slips: pl.DataFrame, *, large_size: float | None = None) -> np.ndarray:
    """Times between the starts of consecutive complete slips, sqrt(m/k_d), in time order.

    Reads ``t_start``, ``size`` and ``complete`` of a catalogue (from :func:`detect_slips`).
    Only complete slips count: the record's ends cut the incomplete ones, and the first of them
    starts at the record's first sample, not at its true onset. With ``large_size`` (d) only the
    complete slips of size >= large_size count (the recurrence times of the large slips).
    Fewer than two such slips give an empty array.

    Example: complete slips starting at t = 0, 300 and 700, of sizes 0.1, 5 and 6, give
    ``[300, 400]``, and with ``large_size=0.5`` give ``[400]``.
    """
    require_columns(slips, ("t_start", "size", "complete"), "inter_event_times",
                    "pass the catalogue returned by detect_slips")
    keep = pl.col("complete") if large_size is None else pl.col("complete") & (pl.col("size") >= large_size)
    return np.diff(np.sort(slips.filter(keep).get_column("t_start").to_numpy()))
def _restart_row(t: np.ndarray, vx: np.ndarray, crit: SlipCriterion) -> int:
    """The last row from which detection can start afresh: quiet (``vx <= v_off``, so no run
    crosses it) and at least ``merge_gap`` after the quiet sample that closed the last slip run
    before it (so no slip before it can merge with one after it); 0 if no row qualifies. Runs
    that ended without reaching ``v_on`` never become slips and do not hold detection back."""
    n = len(vx)
    _, last = _slip_runs(vx, crit)
    ends = last[last + 1 < n] + 1
    closes = np.full(n, -1)
    closes[ends] = ends
    closed = np.maximum.accumulate(closes)  # the row that closed the last slip run up to row i, or -1
    ok = (vx <= crit.v_off) & ((closed < 0) | (t - t[np.maximum(closed, 0)] >= crit.merge_gap))
    rows = np.flatnonzero(ok)
    return int(rows[-1]) if len(rows) else 0


def settled_slips(ts: pl.DataFrame, criterion: SlipCriterion | None = None, *, first_event: int = 0,
                  final: bool = False) -> tuple[pl.DataFrame, int]:
    """The slips of a series no later sample can change, for a catalogue built part by part.

    Parameters
    ----------
    ts : polars.DataFrame
        The series so far: the start of the record, or the rows from the ``cut`` of the previous
        call on (the carry-over) followed by the rows recorded since; columns as in
        :func:`detect_slips`.
    criterion : SlipCriterion, optional
        From :func:`slip_criterion`; default ``slip_criterion()`` (the defaults of
        :func:`detect_slips`).
    first_event : int, default 0
        Number of the first slip returned: the count of slips the previous calls returned.
    final : bool, default False
        The record ends with ``ts`` (the run ended or stopped): every slip of ``ts`` is
        returned, an open last one with ``complete`` False, and ``cut = ts.height``.

    Returns ``(slips, cut)``: the slips of ``detect_slips(ts, **criterion.as_dict())`` that start
    before row ``cut``, with ``event`` numbered from ``first_event``, and ``cut``, the row of
    ``ts`` the next call's series must start at (``ts[cut:]`` + the new rows). Over successive
    calls (the last one ``final``) the slips concatenate to ``detect_slips`` of the whole series,
    wherever it was split (see the module docstring). Raises as :func:`detect_slips`.

    Example: a series whose plate is still moving at its last sample returns no slip for that
    motion and a ``cut`` before it; called again with ``ts[cut:]`` and the samples that follow,
    it returns the slip once, whole.
    """
    checks.integer("first_event", first_event, ge=0)
    crit = slip_criterion() if criterion is None else criterion
    cat = detect_slips(ts, **crit.as_dict())
    if final:
        cut = ts.height
    else:
        cols = ts.select("t", "plate_vx").cast(pl.Float64)
        cut = _restart_row(cols["t"].to_numpy(), cols["plate_vx"].to_numpy(), crit)
        cat = cat.filter(pl.col("t_start") < cols["t"][cut]) if ts.height else cat
    return cat.with_columns(pl.col("event") + first_event), cut
