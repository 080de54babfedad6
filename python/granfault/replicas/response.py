"""Analysis of replica response tables: Π(t), the time advance Δt_a(ω), ω_max vs ω_AF, χ_α(t).

Input tables are those of :mod:`granfault.replicas.scan` (schemas ``RESPONSE_SCHEMA`` and
``SUSCEPTIBILITY_SCHEMA`` there). Pure numpy/polars.

Time advance (review §4c): Δt_a is defined by Δx(t_s − Δt_a) = f · Δx_slip(t_s), f = 0.2.
**Choices** made here:

- Δx_slip(t_s) is the size of the target slip in the catalogue (``slip_size``: plate
  displacement between the quiet samples bracketing the slip, see
  :mod:`granfault.fault.slips`).
- Δx is signed (a slip moves the plate to +x; a perturbation that pushes it back does not
  anticipate the slip).
- On the grid of leads L = t_s − t, Δt_a is the *largest* lead at which Δx ≥ f·Δx_slip (the
  earliest branch time from which the perturbation anticipates the slip), refined by linear
  interpolation of Δx(L) towards the next larger lead on the grid (where Δx is below the
  threshold). If no lead reaches the threshold, Δt_a = 0. If the largest lead of the grid
  reaches it, Δt_a is that lead and ``censored`` is True (the grid is too short).

ω_max (Fig. 9 bottom): the ω of the largest Δt_a for a kind; when several ω share the largest
value (a plateau on the grid), ω_max is their geometric mean (a choice).

AF frequency, Eq. 4.1: ω_AF = (π/W) sqrt(k_n / (6 ρ d)). **Choice:** ρ = 6/π, the mass density of
the grains (m = 1 per sphere of diameter d = 1), and W the nominal gouge width
``FaultParams.width``. This gives ω_AF = 1.32π for W = 10, k_n = 2000, within 6–12 % of the
review's 1.4π–1.5π (which correspond to ρ ≈ 1.70 and 1.48); the scaling ω_AF ∝ sqrt(k_n)/W
does not depend on ρ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = [
    "ADVANCE_FRACTION",
    "GROUP",
    "RHO_GRAIN",
    "chi_table",
    "omega_af_eq41",
    "omega_max",
    "omega_max_vs_af",
    "peak_frequency",
    "pi_table",
    "time_advance",
]

#: Mass density of the grains, m/(π d³/6) with m = d = 1: the ρ used in Eq. 4.1 (a choice).
RHO_GRAIN = 6.0 / math.pi
#: Fraction f of the slip size in the definition of the time advance (review §4c).
ADVANCE_FRACTION = 0.2

GROUP = ["kind", "alpha", "omega", "tau", "t_obs"]


def omega_af_eq41(*, width: float, kn: float, rho: float = RHO_GRAIN, d: float = 1.0) -> float:
    """ω_AF = (π/W) sqrt(k_n/(6 ρ d)) (review Eq. 4.1); ρ default 6/π (see the module doc)."""
    for name, v in (("width", width), ("kn", kn), ("rho", rho), ("d", d)):
        if not (math.isfinite(v) and v > 0):
            raise InvalidParameterError(f"invalid parameter `{name}`: must be > 0, got {v}")
    return math.pi / width * math.sqrt(kn / (6.0 * rho * d))


def peak_frequency(omega: np.ndarray, power: np.ndarray, *, band: tuple[float, float] = (0.3, 60.0)) -> float:
    """The ω of the largest ``power`` within ``band`` (rad per time unit), refined by a parabola
    through the peak and its neighbours."""
    omega, power = np.asarray(omega, float), np.asarray(power, float)
    m = np.flatnonzero((omega >= band[0]) & (omega <= band[1]))
    if len(m) == 0:
        raise InvalidParameterError(f"invalid parameter `band`: no frequency in {band}")
    k = m[np.argmax(power[m])]
    if 0 < k < len(power) - 1:
        y0, y1, y2 = power[k - 1], power[k], power[k + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            shift = min(0.5, max(-0.5, 0.5 * (y0 - y2) / den))
            return float(omega[k] + shift * (omega[k + 1] - omega[k]))
    return float(omega[k])


def pi_table(table: pl.DataFrame) -> pl.DataFrame:
    """Π(t) / Σ(t) curves: the response table sorted by kind, α, ω, τ and lead."""
    return table.sort(GROUP + ["lead"])


def _advance(leads: np.ndarray, dx: np.ndarray, threshold: float) -> tuple[float, bool]:
    order = np.argsort(leads)
    L, y = leads[order], dx[order]
    above = np.flatnonzero(y >= threshold)
    if len(above) == 0:
        return 0.0, False
    k = above[-1]
    if k == len(L) - 1:
        return float(L[k]), True
    # interpolate between (L[k], y[k] >= thr) and (L[k+1], y[k+1] < thr)
    frac = (y[k] - threshold) / (y[k] - y[k + 1])
    return float(L[k] + frac * (L[k + 1] - L[k])), False


def time_advance(table: pl.DataFrame, *, fraction: float = ADVANCE_FRACTION,
                 slip_size: float | None = None) -> pl.DataFrame:
    """Δt_a for every (kind, α, ω, τ, t_obs) of a response table (see the module docstring).

    ``slip_size`` overrides the table's ``slip_size`` column. Returns columns kind, alpha, omega,
    tau, t_obs, dt_a, censored, threshold, n_leads, max_dx.
    """
    if not (0 < fraction <= 1):
        raise InvalidParameterError(f"invalid parameter `fraction`: must be in (0, 1], got {fraction}")
    size = slip_size
    if size is None:
        sizes = table["slip_size"].unique().to_list()
        if len(sizes) != 1 or not math.isfinite(sizes[0]):
            raise InvalidParameterError(
                "invalid parameter `slip_size`: the table holds no single finite slip size (several slips or "
                "none given to the scan); pass slip_size or filter one slip")
        size = sizes[0]
    thr = fraction * size
    rows = []
    for key, g in table.group_by(GROUP, maintain_order=True):
        dta, cens = _advance(g["lead"].to_numpy(), g["dx"].to_numpy(), thr)
        rows.append(dict(zip(GROUP, key), dt_a=dta, censored=cens, threshold=thr, n_leads=g.height,
                         max_dx=float(np.max(g["dx"].to_numpy()))))
    return pl.DataFrame(rows).sort(GROUP)


def omega_max(advance: pl.DataFrame) -> pl.DataFrame:
    """ω_max per (kind, α, τ, t_obs): the ω of the largest Δt_a (ties: geometric mean)."""
    rows = []
    for key, g in advance.group_by(["kind", "alpha", "tau", "t_obs"], maintain_order=True):
        d = g["dt_a"].to_numpy()
        w = g["omega"].to_numpy()
        best = d.max()
        if best <= 0:
            wm = math.nan
        else:
            wm = float(np.exp(np.mean(np.log(w[d == best]))))
        rows.append(dict(zip(["kind", "alpha", "tau", "t_obs"], key), omega_max=wm, dt_a_max=float(best),
                         n_at_max=int((d == best).sum())))
    return pl.DataFrame(rows).sort(["kind", "alpha", "tau", "t_obs"])


def omega_max_vs_af(tables: Sequence[tuple[pl.DataFrame, dict[str, Any]]], *, rho: float = RHO_GRAIN,
                    fraction: float = ADVANCE_FRACTION) -> pl.DataFrame:
    """ω_max against ω_AF (Eq. 4.1 with ``rho``) for scans of several faults (Fig. 9 bottom).

    Each item is ``(table, metadata)`` as :func:`granfault.tables.read_parquet` returns; W and
    k_n come from ``metadata["params"]``, the measured ω_AF (if the scan measured it) from
    ``metadata["omega_af_measured"]``.
    """
    rows = []
    for df, meta in tables:
        p = meta.get("params", {})
        if "width" not in p or "kn" not in p:
            raise InvalidParameterError("invalid parameter `tables`: a table's metadata lacks params.width/kn")
        wm = omega_max(time_advance(df, fraction=fraction))
        for r in wm.iter_rows(named=True):
            rows.append({"width": float(p["width"]), "kn": float(p["kn"]),
                         "omega_af_eq41": omega_af_eq41(width=p["width"], kn=p["kn"], rho=rho),
                         "omega_af_measured": float(meta.get("omega_af_measured", math.nan)), **r})
    return pl.DataFrame(rows)


def chi_table(table: pl.DataFrame) -> pl.DataFrame:
    """χ_α(t) curves: the susceptibility table sorted by slip, α and lead."""
    return table.sort(["slip", "alpha", "lead"])
