"""Frequency scans of the shaken bed (review §3c, Fig. 6) and detection of f1 and f2.

A scan is the product of frequencies (given as f/f1, f1 = sqrt(g/A)/2π from Eq. 3.11, or as f)
× amplitudes A × restitution pairs (e_g, e_b) × seeds. For each (e_g, e_b, seed) one bed is
prepared (settling does not depend on A or f); each point is a clone of it with the drive
started, run for ``transient`` and measured over ``window``. Each point is one task of
:func:`granfault.sweep.sweep` (shipped as ``System.to_bytes()`` plus its parameters, never a
live object), run in this process, in local worker processes or on a ``distributed`` client
(``pip install granfault[dask]``); every backend gives the same table bit for bit.

Table schema (one row per point, written by :func:`write_scan`)::

    f, A, e_g, e_b, seed      drive and bed (f in cycles per unit time)
    kn                        contact stiffness of the bed
    f1, f_over_f1, gamma      f1 = sqrt(g/A)/2π (Eq. 3.11), f/f1, Γ = A(2πf)²/g
    v, v_err                  probe velocity along x (cross) or angular velocity ω (vane) and
                              its error bar (standard error of 10 block means)
    v_max, v_over_vmax        the maximum of v over the curve (same A, e_g, e_b, seed-averaged) and v/v_max
    energy_input_rate         ⟨−F_plate V_plate⟩ (energy per unit time)
    dissipation_rate          P_in + P_probe − ΔE/T
    ke_per_grain              grain kinetic energy per grain at the end
    probe                     "cross" or "vane"

With several seeds the table holds seed-averaged rows (seed = −1, v_err from the spread of the
seeds combined with the block errors) beside the per-seed rows; ``curve`` labels (A, e_g, e_b).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError
from granfault.vibration.bed import BedParams, ShakenBed
from granfault.vibration.theory import f1_detachment

__all__ = [
    "CURVE_KEYS",
    "DEFAULT_TRANSIENT",
    "DEFAULT_WINDOW",
    "DETECT_LEVEL",
    "ONSET_LEVEL",
    "ScanSpec",
    "averaged",
    "detect_transitions",
    "finish_table",
    "scan_bed",
    "timed_scan",
    "transitions_table",
    "write_scan",
]

#: Level of v/v_max that defines f2 on a measured curve: the last fall through half the
#: maximum, i.e. the highest f beyond which v stays below v_max/2 (a choice: the midpoint of
#: the recovery; taking the last crossing ignores dips of a noisy plateau).
DETECT_LEVEL = 0.5
#: Level of v/v_max that defines the measured f1: the first rise through 20 % of the maximum
#: from the low-f side (a choice made for the frictional, lidded bed: below f1 its probe creeps
#: at 0.01–0.09 v_max, set by F and the soft contacts, and across f1 v/v_max jumps from
#: 0.05–0.15 at 0.85 f1 to 0.2–0.8 at f1 in all 8 curves of the review scan, so 0.2 marks the
#: jump, not the creep; the frictionless bed's 3 %, above a floor at 1e-3, would now measure the
#: creep).
ONSET_LEVEL = 0.2
#: Default transient before a window, in units of time (a choice: > 10 periods at f ≥ f1 and
#: several relaxation times of the bed).
DEFAULT_TRANSIENT = 30.0
#: Default measurement window (a choice: ~5 d of probe travel at v ≈ 0.02 d per unit time).
DEFAULT_WINDOW = 200.0
#: Columns that identify one curve v(f) of a scan.
CURVE_KEYS = ["A", "e_g", "e_b", "kn"]


@dataclass(frozen=True)
class ScanSpec:
    """What to scan. ``ratios`` are f/f1 (f1 from Eq. 3.11 for each A); give ``frequencies``
    instead to scan absolute f. ``pairs`` are (e_g, e_b): ``BedParams.restitution`` and
    ``restitution_bottom``. Times in units of sqrt(m/k_d)."""

    ratios: tuple[float, ...] | None = (0.6, 0.8, 1.0, 1.2, 1.5, 2.0, 3.0, 4.0, 5.5, 7.0, 9.0, 12.0)
    frequencies: tuple[float, ...] | None = None
    amplitudes: tuple[float, ...] = (0.05,)
    pairs: tuple[tuple[float, float], ...] = ((0.8, 0.8),)
    seeds: tuple[int, ...] = (0,)
    transient: float = DEFAULT_TRANSIENT
    window: float = DEFAULT_WINDOW

    def validate(self) -> None:
        if (self.ratios is None) == (self.frequencies is None):
            raise InvalidParameterError("invalid parameter `ratios`/`frequencies`: give exactly one of them")
        vals = self.ratios if self.ratios is not None else self.frequencies
        if not vals or any(not (math.isfinite(v) and v > 0) for v in vals):
            name = "ratios" if self.ratios is not None else "frequencies"
            raise InvalidParameterError(f"invalid parameter `{name}`: f must be > 0 (cycles per unit time), got {vals}")
        if not self.amplitudes or any(not (math.isfinite(a) and a > 0) for a in self.amplitudes):
            raise InvalidParameterError(
                f"invalid parameter `amplitudes`: a scan needs amplitudes A > 0, got {self.amplitudes}")
        for eg, eb in self.pairs:
            if not (0 < eg <= 1 and 0 < eb <= 1):
                raise InvalidParameterError(f"invalid parameter `pairs`: (e_g, e_b) must lie in (0, 1], got {(eg, eb)}")
        if not (self.transient >= 0 and self.window > 0):
            raise InvalidParameterError("invalid parameter `window`: need transient >= 0 and window > 0")


def _points(base: BedParams, spec: ScanSpec) -> list[dict[str, Any]]:
    pts = []
    for eg, eb in spec.pairs:
        for seed in spec.seeds:
            for a in spec.amplitudes:
                f1 = f1_detachment(a, base.gravity)
                fs = [r * f1 for r in spec.ratios] if spec.ratios is not None else list(spec.frequencies or ())
                for f in fs:
                    pts.append({"e_g": eg, "e_b": eb, "seed": seed, "A": a, "f": f, "f1": f1})
    return pts


def _row(pt: dict[str, Any], m: dict[str, Any], base: BedParams) -> dict[str, Any]:
    return {**pt, "kn": base.kn, "f_over_f1": pt["f"] / pt["f1"],
            "gamma": pt["A"] * (2 * math.pi * pt["f"]) ** 2 / base.gravity if base.gravity > 0 else math.inf,
            "v": m["rate"], "v_err": m["rate_err"], "energy_input_rate": m["energy_input_rate"],
            "dissipation_rate": m["dissipation_rate"], "probe_power": m["probe_power"],
            "ke_per_grain": m["ke_per_grain"], "probe": base.probe or "none", "status": "ok"}


def _failed_row(pt: dict[str, Any], base: BedParams, why: str) -> dict[str, Any]:
    row = _row(pt, {"rate": None, "rate_err": None, "energy_input_rate": None, "dissipation_rate": None,
                    "probe_power": None, "ke_per_grain": None}, base)
    row["status"] = why
    return row


def _measure_point(data: bytes, params: dict[str, Any], preparation: dict[str, Any], transient: float,
                   window: float) -> dict[str, Any]:
    """Sweep task: restore a started bed from bytes and measure it (no live objects shipped).

    Returns :meth:`ShakenBed.measure`'s dict with ``status`` "ok", or only the ``status``
    ("unstable: <reason> at step <n>") when the point goes unstable: one violent point costs
    only itself.
    """
    from granfault.errors import InstabilityError

    bed = ShakenBed.from_bytes(data)
    bed.params = BedParams(**params)
    bed.preparation = preparation
    try:
        return {**bed.measure(transient=transient, window=window), "status": "ok"}
    except InstabilityError as exc:
        return {"status": f"unstable: {exc.reason} at step {exc.step}"}


def scan_bed(base: BedParams, spec: ScanSpec, *, workers: int = 1, client: Any = None,
             progress: bool = False) -> pl.DataFrame:
    """Run a scan (see the module docstring) and return its table with v_max and v/v_max.

    base : the bed (its amplitude, frequency, restitution (e_g), restitution_bottom (e_b) and seed are
        overridden by the scan).
    workers, client : where the points run (:func:`granfault.sweep.sweep`: default one after the
        other in this process; ``workers`` local processes; or a ``distributed.Client``); the
        table is bitwise the same.
    progress : progress line over the points (stderr, default False).
    """
    from granfault.sweep import sweep

    spec.validate()
    base.validate()
    pts = _points(base, spec)
    beds: dict[tuple[float, float, int], ShakenBed] = {}
    for pt in pts:
        key = (pt["e_g"], pt["e_b"], pt["seed"])
        if key not in beds:
            beds[key] = ShakenBed.from_params(replace(base, restitution=key[0], restitution_bottom=key[1], seed=key[2]))
    argsets, steps = [], []
    for pt in pts:
        bed = beds[(pt["e_g"], pt["e_b"], pt["seed"])].clone().start(amplitude=pt["A"], frequency=pt["f"])
        argsets.append((bed.to_bytes(), asdict(bed.params), bed.preparation, spec.transient, spec.window))
        steps.append(1.0 / bed.dt)  # a point's cost: its steps (a fast vibration lowers dt)
    results = sweep(_measure_point, argsets, workers=workers, client=client, progress=progress, weights=steps)
    rows = [_row(pt, m, base) if m["status"] == "ok" else _failed_row(pt, base, m["status"])
            for pt, m in zip(pts, results)]
    return finish_table(pl.DataFrame(rows))


def finish_table(df: pl.DataFrame) -> pl.DataFrame:
    """Add seed averages (seed = −1) when there are several seeds, the curve label, v_max and
    v/v_max (per curve, over the seed-averaged rows when present, else over the single seed)."""
    keys = CURVE_KEYS
    nseeds = df.get_column("seed").n_unique()
    if nseeds > 1:
        avg = (df.group_by(keys + ["f", "f1", "f_over_f1", "gamma", "probe"], maintain_order=True)
               .agg(pl.col("v").mean().alias("v_mean"),
                    (pl.col("v").std(ddof=1) / pl.col("v").count().sqrt()).alias("v_sem"),
                    ((pl.col("v_err") ** 2).sum().sqrt() / pl.col("v_err").count()).alias("v_blk"),
                    pl.when((pl.col("status") == "ok").all()).then(pl.lit("ok"))
                    .otherwise(pl.lit("partial")).alias("status"),
                    pl.col("energy_input_rate").mean(), pl.col("dissipation_rate").mean(),
                    pl.col("probe_power").mean(), pl.col("ke_per_grain").mean())
               .with_columns(pl.col("v_mean").alias("v"),
                             pl.max_horizontal("v_sem", "v_blk").alias("v_err"), pl.lit(-1).alias("seed"))
               .drop("v_mean", "v_sem", "v_blk"))
        df = pl.concat([df, avg.select(df.columns)], how="vertical_relaxed")
    ref = df.filter(pl.col("seed") == -1) if nseeds > 1 else df
    vmax = ref.group_by(keys).agg(pl.col("v").max().alias("v_max"))
    df = df.join(vmax, on=keys, how="left").with_columns((pl.col("v") / pl.col("v_max")).alias("v_over_vmax"))
    df = df.with_columns(pl.format("A={} e_g={} e_b={} kn={}", "A", "e_g", "e_b", "kn").alias("curve"))
    return df.sort(keys + ["seed", "f"])


def averaged(df: pl.DataFrame) -> pl.DataFrame:
    """The rows to plot, per curve: its seed averages when several seeds ran, else its rows."""
    keys = [k for k in CURVE_KEYS if k in df.columns] + (["probe"] if "probe" in df.columns else [])
    has_avg = pl.col("seed").eq(-1).any().over(keys)
    return df.filter(pl.when(has_avg).then(pl.col("seed") == -1).otherwise(pl.lit(True)))


def detect_transitions(f, v, *, level: float = DETECT_LEVEL, onset: float = ONSET_LEVEL) -> dict[str, float]:
    """f1 and f2 of one curve v(f): f1 is where v/v_max first rises through ``onset`` coming
    from the lowest f (the unjamming), f2 where v/v_max falls through ``level`` for the last
    time (beyond it v stays below level·v_max: the recovery); both interpolated linearly in f.
    Also ``f_half_rise``, the last
    rise through ``level`` below the peak. NaN when the curve does not cross (e.g. no recovery
    in range). These are **choices** of rule (ONSET_LEVEL, DETECT_LEVEL); the review fixes none.
    """
    f = np.asarray(f, dtype=float)
    v = np.asarray(v, dtype=float)
    keep = np.isfinite(v) & np.isfinite(f)  # failed (unstable) points are left out
    f, v = f[keep], v[keep]
    order = np.argsort(f)
    f, v = f[order], v[order]
    if len(f) < 3 or v.max() <= 0:
        return {"f1": math.nan, "f2": math.nan, "f_peak": math.nan, "f_half_rise": math.nan}
    k = int(np.argmax(v))
    y = v / v[k]
    f1 = f2 = fh = math.nan
    for i in range(1, k + 1):
        if y[i - 1] < onset <= y[i]:
            f1 = f[i - 1] + (onset - y[i - 1]) * (f[i] - f[i - 1]) / (y[i] - y[i - 1])
            break
    for i in range(k, 0, -1):
        if y[i - 1] < level <= y[i]:
            fh = f[i - 1] + (level - y[i - 1]) * (f[i] - f[i - 1]) / (y[i] - y[i - 1])
            break
    for i in range(len(f) - 2, k - 1, -1):
        if y[i] >= level > y[i + 1]:
            f2 = f[i] + (y[i] - level) * (f[i + 1] - f[i]) / (y[i] - y[i + 1])
            break
    return {"f1": float(f1), "f2": float(f2), "f_peak": float(f[k]), "f_half_rise": float(fh)}


def _seed_spread(df: pl.DataFrame, key: tuple[Any, ...], level: float) -> dict[str, float]:
    """f1 and f2 detected on each seed's own curve of the curve ``key``: their mean, standard
    error over the seeds where the curve crosses, and that count (NaN with one seed)."""
    per = df.filter(pl.col("seed") >= 0)
    for k, v in zip(CURVE_KEYS, key):
        per = per.filter(pl.col(k) == v)
    # one detection per seed's curve, both transitions from it
    found = [detect_transitions(g.get_column("f").to_numpy(), g.get_column("v").to_numpy(), level=level)
             for g in per.sort("seed").partition_by("seed", maintain_order=True)]
    out: dict[str, float] = {}
    for name in ("f1", "f2"):
        x = np.array([d[name] for d in found if math.isfinite(d[name])])
        out[f"{name}_seed_mean"] = float(x.mean()) if len(found) > 1 and len(x) else math.nan
        spread = len(found) > 1 and len(x) > 1
        out[f"{name}_seed_sem"] = float(x.std(ddof=1) / math.sqrt(len(x))) if spread else math.nan
        out[f"{name}_seed_n"] = float(len(x))
    return out


def transitions_table(df: pl.DataFrame, *, level: float = DETECT_LEVEL) -> pl.DataFrame:
    """Per curve (A, e_g, e_b, k_n): f1, f2 measured on the (seed-averaged) curve, the theory f1
    (Eq. 3.11) and the ratios; with several seeds also f1, f2 on each seed's curve (mean, s.e.
    and how many seeds cross: ``*_seed_mean``, ``*_seed_sem``, ``*_seed_n``)."""
    rows = []
    src = averaged(df)
    for key, g in src.group_by(CURVE_KEYS, maintain_order=True):
        a, eg, eb, kn = key
        d = detect_transitions(g.get_column("f").to_numpy(), g.get_column("v").to_numpy(), level=level)
        f1t = float(g.get_column("f1")[0])
        rows.append({"A": a, "e_g": eg, "e_b": eb, "kn": kn, "f1_theory": f1t, "f1_measured": d["f1"],
                     "f2_measured": d["f2"], "f_peak": d["f_peak"], "f_half_rise": d["f_half_rise"],
                     "v_max": float(np.max(g.get_column("v").to_numpy())),
                     "f1_measured_over_theory": d["f1"] / f1t, "f2_over_f1": d["f2"] / f1t,
                     "f2_over_f1_measured": d["f2"] / d["f1"], **_seed_spread(df, key, level)})
    return pl.DataFrame(rows).sort(CURVE_KEYS)


def write_scan(df: pl.DataFrame, path, *, base: BedParams, spec: ScanSpec, wall_seconds: float,
               backend: str, extra: dict[str, Any] | None = None):
    """Write a scan table (schema: the module docstring) with its run metadata."""
    from granfault.tables import write_parquet

    meta = {"scene": "shaken_bed", "base": asdict(base), "spec": asdict(spec), "wall_seconds": wall_seconds,
            "backend": backend, "detect_level": DETECT_LEVEL, "onset_level": ONSET_LEVEL, **(extra or {})}
    return write_parquet(df, path, kind="vibration_scan", metadata=meta)


def timed_scan(base: BedParams, spec: ScanSpec, **kw: Any) -> tuple[pl.DataFrame, float]:
    """:func:`scan_bed` and its wall time in seconds."""
    t0 = time.perf_counter()
    df = scan_bed(base, spec, **kw)
    return df, time.perf_counter() - t0
