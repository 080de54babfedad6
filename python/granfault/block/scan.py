"""One-dimensional scans of the order parameter φ: against the drive velocity (claim B2) and
against f/f0 at several contact stiffnesses (what moves with sqrt(k_n)).

Every point is one run of :func:`granfault.block.phase.phase_diagram` on a one-point grid, so the
integrator, the protocol and φ are those of the phase diagrams.

Table schema of :func:`velocity_scan` (``kind = "block_velocity_scan"``), one row per
(V_d, vibration):

==============  ===========================================================================
model           "A", "B" or "C"
v_d             drive velocity V_d
freq, amp       vibration f, A (A = 0: no vibration; f is then irrelevant)
accel           A (2πf)²/g_eff, the plate's peak acceleration in units of g_eff
t_avg, dt       averaging time and time step used
phi             φ = ⟨(ẋ' − V_d)²⟩_{t_a}/V_d²
mean_v_ratio    ⟨ẋ'⟩/V_d
stuck_fraction  fraction of t_a with |ẋ'| < 0.1 V_d
flight_fraction fraction of t_a with δ ≤ 0
phase           "stick-slip" if φ ≥ PHI_STICK_SLIP else "sliding"
==============  ===========================================================================

Table schema of :func:`stiffness_scan` (``kind = "block_stiffness_scan"``), one row per
(k_n, A, f): model, k_n, gamma_n, restitution, f0 (= sqrt(k_n/m)/2π), freq, f_over_f0, amp,
amp_scaled (= A k_n/(m g_eff), the amplitude in units of the static overlap), a_detach,
above_line (A ≥ g_eff/(2πf)²), dt, phi, phase.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import polars as pl

from granfault.block.params import BlockParams
from granfault.block.phase import PhaseProtocol, default_dt_max, phase_diagram
from granfault.errors import InvalidParameterError
from granfault.tables import write_parquet

__all__ = ["DEFAULT_TRAVEL", "Scan", "stick_slip_above_line", "stiffness_scan", "velocity_protocol", "velocity_scan"]

#: Drive travel V_d t_a over the averaging window of a velocity scan, in length units. Default 10
#: (choice: 10 corrugation wavelengths 2π/k_x = 1 and 20 stick-slip advances 2 μ_s m g/k_d = 1
#: at the defaults, whatever V_d).
DEFAULT_TRAVEL = 10.0


@dataclass(frozen=True)
class Scan:
    """A computed scan: the table, its metadata and the wall time of all its runs."""

    table: pl.DataFrame
    metadata: dict
    kind: str
    wall_seconds: float

    def write(self, path) -> Path:
        """Write the table as Parquet with its metadata (:func:`granfault.tables.write_parquet`)."""
        return write_parquet(self.table, path, kind=self.kind, metadata=self.metadata)


def velocity_protocol(protocol: PhaseProtocol, v_d: float, travel: float = DEFAULT_TRAVEL) -> PhaseProtocol:
    """``protocol`` with its windows stretched to cover a fixed drive travel at speed ``v_d``:
    t_avg = max(protocol.t_avg, travel/V_d), t_transient = max(protocol.t_transient, travel/(4 V_d))."""
    return replace(protocol, t_avg=max(protocol.t_avg, travel / v_d),
                   t_transient=max(protocol.t_transient, 0.25 * travel / v_d))


def _one_point(params: BlockParams, freq: float, amp: float, protocol: PhaseProtocol) -> dict:
    row = phase_diagram(params, [freq], [amp], protocol=protocol).table.row(0, named=True)
    return {k: row[k] for k in ("dt", "t_avg", "phi", "mean_v_ratio", "stuck_fraction", "flight_fraction",
                                "a_detach", "phase")}


def velocity_scan(params: BlockParams, v_ds, vibrations=((1.0, 0.0),), *, protocol: PhaseProtocol | None = None,
                  travel: float = DEFAULT_TRAVEL) -> Scan:
    """φ against the drive velocity V_d (each of ``v_ds`` > 0) for each vibration (f, A) of
    ``vibrations`` (A = 0: none), with the windows of :func:`velocity_protocol`.

    Defaults: the phase-diagram protocol (t_transient ≥ 100, t_avg ≥ 400, dt ≤ 2e-3
    sqrt(1000 m/k_n)), one unvibrated curve, ``travel`` = 10.
    """
    v_ds = np.asarray(v_ds, dtype=float).ravel()
    if v_ds.size == 0 or not np.all(np.isfinite(v_ds)) or np.any(v_ds <= 0):
        raise InvalidParameterError("invalid parameter `v_ds`: give at least one finite V_d > 0")
    if not travel > 0:
        raise InvalidParameterError(f"invalid parameter `travel` = {travel!r}: must be > 0")
    base = protocol or PhaseProtocol(dt_max=default_dt_max(params))
    rows = []
    start = time.perf_counter()
    for freq, amp in vibrations:
        for v in v_ds:
            proto = velocity_protocol(base, float(v), travel)
            point = _one_point(params.replace(v_d=float(v)), float(freq), float(amp), proto)
            rows.append({"model": params.model, "v_d": float(v), "freq": float(freq), "amp": float(amp),
                         "accel": float(amp) * (2 * np.pi * freq) ** 2 / params.g_eff, **point})
    wall = time.perf_counter() - start
    table = pl.DataFrame(rows).drop("a_detach")
    meta = {"params": params.to_dict(), "protocol": base.__dict__, "travel": travel,
            "vibrations": [list(map(float, v)) for v in vibrations], "wall_seconds": wall}
    return Scan(table=table, metadata=meta, kind="block_velocity_scan", wall_seconds=wall)


def stiffness_scan(params: BlockParams, k_ns, amps_scaled, ratios, *, protocol: PhaseProtocol | None = None) -> Scan:
    """φ against f/f0 at amplitudes fixed in units of the static overlap, for each stiffness.

    For each k_n of ``k_ns`` the parameters are ``params.with_stiffness(k_n)`` (γ_n ∝ sqrt(k_n),
    same restitution), f = r · f0 for r in ``ratios`` with f0 = sqrt(k_n/m)/2π, and
    A = c · m g_eff/k_n for c in ``amps_scaled``. If the normal contact sets the phase, the
    curves of all k_n coincide (:mod:`granfault.block.theory`, "Scaling"). The protocol's dt_max
    is replaced by :func:`default_dt_max` of each stiffness.
    """
    base = protocol or PhaseProtocol()
    ratios = np.asarray(ratios, dtype=float)
    amps_scaled = np.asarray(amps_scaled, dtype=float)
    parts = []
    start = time.perf_counter()
    for k_n in k_ns:
        p = params.with_stiffness(float(k_n))
        f0 = p.contact_frequency
        load = p.mass * p.g_eff / p.k_n
        pd = phase_diagram(p, ratios * f0, amps_scaled * load,
                           protocol=replace(base, dt_max=default_dt_max(p)))
        parts.append(pd.table.with_columns(
            pl.lit(p.k_n).alias("k_n"), pl.lit(p.gamma_n).alias("gamma_n"),
            pl.lit(p.restitution).alias("restitution"), pl.lit(f0).alias("f0"),
            # the grid is frequency-major: the exact ratios and scales, not freq/f0 with its round-off
            pl.Series("f_over_f0", np.repeat(ratios, amps_scaled.size)),
            pl.Series("amp_scaled", np.tile(amps_scaled, ratios.size)),
            (pl.col("amp") >= pl.col("a_detach")).alias("above_line")))
    wall = time.perf_counter() - start
    table = pl.concat(parts).select(["model", "k_n", "gamma_n", "restitution", "f0", "freq", "f_over_f0", "amp",
                                     "amp_scaled", "a_detach", "above_line", "dt", "phi", "phase"])
    meta = {"params": params.to_dict(), "protocol": base.__dict__, "k_ns": [float(k) for k in k_ns],
            "amps_scaled": amps_scaled.tolist(), "ratios": ratios.tolist(), "wall_seconds": wall}
    return Scan(table=table, metadata=meta, kind="block_stiffness_scan", wall_seconds=wall)


def stick_slip_above_line(table: pl.DataFrame) -> pl.DataFrame:
    """Per (k_n, amp_scaled) of a :func:`stiffness_scan` table: how many of its points lie above
    the detachment line, how many of those stick-slip, and the f/f0 and f range of the latter
    (null if none) — the re-entrance the review's line does not predict."""
    above = table.filter(pl.col("above_line"))
    ss = pl.col("phase") == "stick-slip"
    return (above.group_by(["k_n", "amp_scaled"], maintain_order=True)
            .agg(pl.len().alias("n_above"), ss.sum().alias("n_stick_slip"),
                 pl.col("f_over_f0").filter(ss).min().alias("r_min"),
                 pl.col("f_over_f0").filter(ss).max().alias("r_max"),
                 pl.col("freq").filter(ss).min().alias("f_min"),
                 pl.col("freq").filter(ss).max().alias("f_max"))
            .sort(["amp_scaled", "k_n"]))
