"""Phase diagrams φ(f, A) of the block models (the review's Fig. 3).

The grid runs in the Rust core in parallel (rayon, GIL released, Ctrl-C checked between chunks of
frequencies); each point is an independent run from rest, so the table is identical for any
thread count.

Table schema (``kind = "block_phase_diagram"``), one row per (f, A), frequency-major:

=================  ======================================================================
model              "A", "B" or "C"
freq, amp          f (cycles per unit time), A (length)
dt                 time step used, min(dt_max, 1/(f · steps_per_period))
phi                φ = ⟨(ẋ' − V_d)²⟩_{t_a}/V_d²
t_avg              averaging time t_a
mean_v_ratio       ⟨ẋ'⟩/V_d
flight_fraction    fraction of t_a with δ ≤ 0
unloaded_fraction  fraction of t_a in contact with N ≤ 0
stuck_fraction     fraction of t_a with |ẋ'| < 0.1 V_d
n_liftoffs         lift-offs in t_a
n_resets           Coulomb resets in t_a
a_detach           g_eff/(2πf)² (review's detachment line)
a_unload           linear-response unloading line (see :mod:`granfault.block.theory`)
phase              "stick-slip" if phi ≥ PHI_STICK_SLIP else "sliding"
=================  ======================================================================
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from granfault import _core
from granfault.block.params import BlockParams
from granfault.block.theory import detachment_amplitude, unloading_amplitude
from granfault.errors import InvalidParameterError
from granfault.tables import write_parquet

__all__ = [
    "DEFAULT_AMPS",
    "DEFAULT_FREQS",
    "PHI_STICK_SLIP",
    "REENTRY_MARGIN",
    "STUCK_MIN",
    "PhaseDiagram",
    "PhaseProtocol",
    "compare_phases",
    "default_dt_max",
    "log_grid",
    "phase_diagram",
    "reentrance_frequency",
    "reentrant_amplitudes",
    "sliding_onset",
]

#: φ at or above which a point is called stick-slip (choice: a block that is stuck a fraction s
#: of the time already gives φ ≥ s, and the unvibrated stick-slip at the defaults has φ ≈ 6.5,
#: while sliding gives φ ≲ 0.1).
PHI_STICK_SLIP = 1.0

#: Fraction of t_a with |ẋ'| < 0.1 V_d from which a stick-slip point (φ ≥ PHI_STICK_SLIP) is said to
#: have stick phases (choice: the re-entrant stick-slip of A is stuck 16–36 % of the time, while a
#: block that the plate's tangential motion kicks at every touch-down has φ ≫ 1 but is stuck < 3 %).
STUCK_MIN = 0.1

#: Default grid: 25 × 25 log-spaced points spanning the detachment line over 6 decades.
DEFAULT_FREQS = (0.05, 50.0, 25)
DEFAULT_AMPS = (1e-5, 10.0, 25)


@dataclass(frozen=True)
class PhaseProtocol:
    """Averaging protocol of a phase diagram (defaults are choices).

    Attributes
    ----------
    t_transient : float
        Discarded start. Default 100 (4 stick-slip cycles at the default V_d).
    t_avg : float
        Averaging time t_a of φ. Default 400 (≈ 16 stick-slip cycles; ≥ 20 vibration periods
        for f ≥ 0.05).
    dt_max : float
        Largest time step. Default 2e-3 (100 steps per contact period 2π sqrt(m/k_n)).
    steps_per_period : float
        At least this many steps per vibration period. Default 40.
    threads : int
        Worker threads, 0 = all cores. Default 0.
    """

    t_transient: float = 100.0
    t_avg: float = 400.0
    dt_max: float = 2e-3
    steps_per_period: float = 40.0
    threads: int = 0

    def __post_init__(self):
        for name in ("t_avg", "dt_max"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise InvalidParameterError(f"invalid parameter `{name}` = {v!r}: must be finite and > 0")
        if not math.isfinite(self.t_transient) or self.t_transient < 0:
            raise InvalidParameterError(
                f"invalid parameter `t_transient` = {self.t_transient!r}: must be finite and >= 0")
        if not math.isfinite(self.steps_per_period) or self.steps_per_period < 4:
            raise InvalidParameterError(
                f"invalid parameter `steps_per_period` = {self.steps_per_period!r}: use >= 4")
        if int(self.threads) < 0:
            raise InvalidParameterError(f"invalid parameter `threads` = {self.threads!r}: must be >= 0")


@dataclass(frozen=True)
class PhaseDiagram:
    """A computed phase diagram: the table, its metadata, and the wall time of the grid."""

    table: pl.DataFrame
    metadata: dict
    wall_seconds: float

    def write(self, path) -> Path:
        """Write the table as Parquet with its metadata (:func:`granfault.tables.write_parquet`)."""
        return write_parquet(self.table, path, kind="block_phase_diagram", metadata=self.metadata)


def _grid(values, name: str) -> np.ndarray:
    arr = np.ascontiguousarray(values, dtype=float).ravel()
    if arr.size == 0:
        raise InvalidParameterError(f"invalid parameter `{name}`: give at least one value")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"invalid parameter `{name}`: all values must be finite")
    return arr


def default_dt_max(params: BlockParams) -> float:
    """Largest time step for the contact of ``params``: 2e-3 · sqrt(1000 m/k_n), i.e. ≈ 100 steps
    per contact period 2π sqrt(m/k_n) (2e-3 at the default k_n = 1000, 2e-4 at k_n = 1e5)."""
    return 2e-3 * math.sqrt(1000.0 * params.mass / params.k_n)


def log_grid(lo: float, hi: float, n: int, name: str) -> np.ndarray:
    """``n`` log-spaced values from ``lo`` to ``hi`` (both > 0)."""
    if not (lo > 0 and hi > lo and int(n) >= 1):
        raise InvalidParameterError(
            f"invalid parameter `{name}`: need 0 < min < max and n >= 1 (got {lo}, {hi}, {n})")
    return np.geomspace(lo, hi, int(n))


def _phase_column(params: dict, freq: float, amps: np.ndarray, protocol: dict, threads: int) -> dict:
    """Sweep task: one frequency's column of a phase diagram (the engine's columns as arrays)."""
    return _core.block_phase_diagram(
        params, np.array([freq]), amps, t_transient=protocol["t_transient"], t_avg=protocol["t_avg"],
        dt_max=protocol["dt_max"], steps_per_period=protocol["steps_per_period"], threads=threads)


def phase_diagram(params: BlockParams, freqs=None, amps=None, *, protocol: PhaseProtocol | None = None,
                  workers: int = 1, client=None, progress: bool = False) -> PhaseDiagram:
    """φ over the grid ``freqs × amps`` for the model and parameters of ``params``.

    ``params.freq`` and ``params.amp`` are ignored (each grid point sets them). ``freqs`` must be
    > 0 and ``amps`` ≥ 0; defaults: 25 log-spaced f in [0.05, 50] and A in [1e-5, 10].

    Each frequency's column is one task of :func:`granfault.sweep.sweep` (default: in this
    process, on ``protocol.threads`` engine threads; ``workers`` local processes or a Dask
    ``client``, one engine thread each); ``progress`` shows a line per column. Every point is
    independent, so every backend gives the same table bit for bit.
    """
    from granfault.sweep import sweep

    if not isinstance(params, BlockParams):
        raise InvalidParameterError("invalid parameter `params`: pass a BlockParams")
    protocol = protocol or PhaseProtocol()
    freqs = _grid(log_grid(*DEFAULT_FREQS, "freqs") if freqs is None else freqs, "freqs")
    amps = _grid(log_grid(*DEFAULT_AMPS, "amps") if amps is None else amps, "amps")
    if np.any(freqs <= 0):
        raise InvalidParameterError(f"invalid parameter `freqs`: every f must be > 0 (min {freqs.min()})")
    if np.any(amps < 0):
        raise InvalidParameterError(f"invalid parameter `amps`: every A must be >= 0 (min {amps.min()})")
    start = time.perf_counter()
    threads = int(protocol.threads) if workers == 1 and client is None else 1
    args = [(params.to_dict(), float(f), amps, protocol.__dict__, threads) for f in freqs]
    columns = sweep(_phase_column, args, workers=workers, client=client, progress=progress, label="frequencies")
    wall = time.perf_counter() - start
    df = pl.DataFrame({k: np.concatenate([np.asarray(c[k]) for c in columns]) for k in columns[0]})
    a_det = detachment_amplitude(df["freq"].to_numpy(), params.g_eff)
    a_unl = unloading_amplitude(df["freq"].to_numpy(), g_eff=params.g_eff, mass=params.mass,
                                k_n=params.k_n, gamma_n=params.gamma_n)
    df = df.with_columns(
        pl.lit(params.model).alias("model"),
        pl.Series("a_detach", a_det),
        pl.Series("a_unload", a_unl),
        pl.when(pl.col("phi") >= PHI_STICK_SLIP).then(pl.lit("stick-slip"))
        .otherwise(pl.lit("sliding")).alias("phase"),
    ).select(["model", "freq", "amp", "dt", "phi", "t_avg", "mean_v_ratio", "flight_fraction",
              "unloaded_fraction", "stuck_fraction", "n_liftoffs", "n_resets", "a_detach",
              "a_unload", "phase"])
    meta = {
        "params": params.to_dict(),
        "protocol": protocol.__dict__,
        "phi_stick_slip": PHI_STICK_SLIP,
        "n_freqs": int(freqs.size),
        "n_amps": int(amps.size),
        "wall_seconds": wall,
    }
    return PhaseDiagram(table=df, metadata=meta, wall_seconds=wall)


def sliding_onset(table: pl.DataFrame) -> pl.DataFrame:
    """Per frequency, the smallest amplitude of the grid classified sliding (null if none), with
    the detachment and unloading amplitudes beside it."""
    first = (table.filter(pl.col("phase") == "sliding").group_by("freq")
             .agg(pl.col("amp").min().alias("amp_sliding_onset")))
    lines = table.group_by("freq").agg(pl.col("a_detach").first(), pl.col("a_unload").first())
    return lines.join(first, on="freq", how="left").sort("freq")


#: A stick-slip point counts as re-entered only if its amplitude is at least this factor above
#: the detachment line (choice: excludes points that merely sit on the boundary, where φ
#: fluctuates between neighbouring grid cells).
REENTRY_MARGIN = 2.0


def reentrance_frequency(table: pl.DataFrame, *, margin: float = REENTRY_MARGIN) -> float | None:
    """The lowest grid frequency with a stick-slip point at A ≥ ``margin`` · g_eff/(2πf)², where
    detachment alone predicts sliding (None if there is none)."""
    above = table.filter((pl.col("phase") == "stick-slip") & (pl.col("amp") >= margin * pl.col("a_detach")))
    return None if above.height == 0 else float(above["freq"].to_numpy().min())


def reentrant_amplitudes(table: pl.DataFrame, *, margin: float = REENTRY_MARGIN) -> list[float]:
    """Amplitudes A at which the phase, with f increasing, goes stick-slip → sliding →
    stick-slip, the last stick-slip point lying at A ≥ ``margin`` · g_eff/(2πf)² (where
    detachment alone would predict sliding)."""
    out = []
    for (amp,), grp in table.group_by(["amp"], maintain_order=True):
        grp = grp.sort("freq")
        seq = grp["phase"].to_list()
        if seq[0] != "stick-slip" or "sliding" not in seq:
            continue
        i = seq.index("sliding")
        later = grp[i:].filter((pl.col("phase") == "stick-slip") & (pl.col("amp") >= margin * pl.col("a_detach")))
        if later.height > 0:
            out.append(float(amp))
    return sorted(out)


def compare_phases(first: pl.DataFrame, second: pl.DataFrame) -> pl.DataFrame:
    """Join two phase-diagram tables on (freq, amp) (grid values matched to 1e-9 relative) and
    return per point: freq, amp, a_detach, phi_1, phi_2, phase_1, phase_2, stuck_1, stuck_2
    (stuck fractions), and ``differs`` (the two phases differ)."""
    def keyed(t: pl.DataFrame, i: int) -> pl.DataFrame:
        return t.select(
            pl.col("freq").log10().round(9).alias("lf"), pl.col("amp").log10().round(9).alias("la"),
            pl.col("freq"), pl.col("amp"), pl.col("a_detach"),
            pl.col("phi").alias(f"phi_{i}"), pl.col("phase").alias(f"phase_{i}"),
            pl.col("stuck_fraction").alias(f"stuck_{i}"))
    joined = keyed(first, 1).join(keyed(second, 2).drop(["freq", "amp", "a_detach"]), on=["lf", "la"], how="inner")
    if joined.height == 0:
        raise InvalidParameterError("the two phase diagrams share no (f, A) grid point")
    return joined.drop(["lf", "la"]).with_columns(
        (pl.col("phase_1") != pl.col("phase_2")).alias("differs")).sort(["freq", "amp"])
