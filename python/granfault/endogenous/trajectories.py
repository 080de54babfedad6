"""Trajectories of neighbouring grains in V = 0 replicas (review §4d, Fig. 11).

:func:`choose_grains` picks a backbone grain near the middle of the gouge, its nearest backbone
neighbours and the nearest rattler (the review shows three backbone grains and one rattler);
:func:`trajectories` tabulates their positions over a record made with ``positions=True``
(:func:`granfault.endogenous.protocol.sample_velocities`); :func:`orbits` gives every grain's orbit axes
(:mod:`granfault.endogenous.orbits`).

Columns of the table: ``lead`` (t_s − t), ``grain`` (index), ``role`` (``backbone`` or
``rattler`` at that branch time, adopted criterion), ``t_rel`` = t' − t, ``x``, ``y``, ``z``
(unwrapped, d), and ``dx``, ``dy``, ``dz``: the displacement from the grain's position at t,
high-pass filtered (:func:`high_pass`) to remove the creep of the V = 0 replica, which is
10⁻⁴–10⁻² d over a window, against oscillations of ~10⁻⁵ d.

The filter (**choice**): each displacement component minus its least-squares cubic in time over
the window (the smooth, accelerating creep; without it the record's ends would not meet and
their step would leak into every frequency), then its Fourier components below
``omega_c`` = :data:`HIGH_PASS` = 0.25π set to zero (period 8 time units: a fifth of ω_AF ≈
1.2–1.3π, below the plate's shear mode at 0.5–0.7π, so both pass unchanged). The filter rings
at the record's ends, and a V = 0 replica relaxes fastest just after it branches: the first and
last :data:`EDGE` = 2π/``omega_c`` = 8 time units (one period of the cut-off) of the filtered
record are dropped, and everything here — the table, the orbits, their frequencies and band
amplitudes — is of the central part (24 time units of the default 40-unit window).
"""

from __future__ import annotations

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = ["AF_BAND", "EDGE", "HIGH_PASS", "band_rms", "choose_grains", "dominant_frequency", "filtered_displacements",
           "high_pass", "orbits", "trajectories"]

#: Cut-off of :func:`high_pass`, rad per time unit (see the module doc).
HIGH_PASS = 0.25 * np.pi
#: Time dropped at each end of a filtered record (see the module doc), time units.
EDGE = 2 * np.pi / HIGH_PASS
#: Band of the orbits' motion at ω_AF (1.0π–1.5π: Eq. 4.1 and the plate's ringing give 1.2–1.3π).
AF_BAND = (1.0 * np.pi, 1.5 * np.pi)


def choose_grains(positions: np.ndarray, backbone: np.ndarray, *, lx: float, ly: float,
                  n_backbone: int = 3) -> list[int]:
    """The backbone grain nearest to the centre of the gouge, its ``n_backbone`` nearest backbone
    neighbours (minimum image in x and y) and the rattler nearest to it (if any)."""
    r = np.asarray(positions, dtype=float)
    bb = np.asarray(backbone, dtype=bool)
    if bb.sum() < n_backbone + 1:
        raise InvalidParameterError(f"invalid parameter `backbone`: fewer than {n_backbone + 1} backbone grains")
    box = np.array([lx, ly])

    def dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = a - b
        d[..., :2] -= box * np.round(d[..., :2] / box)
        return np.linalg.norm(d, axis=-1)

    centre = np.array([lx / 2, ly / 2, 0.5 * (r[:, 2].min() + r[:, 2].max())])
    idx = np.flatnonzero(bb)
    c = int(idx[np.argmin(dist(r[idx], centre))])
    order = idx[np.argsort(dist(r[idx], r[c]))]
    chosen = [int(g) for g in order[: n_backbone + 1]]
    rat = np.flatnonzero(~bb)
    if len(rat):
        chosen.append(int(rat[np.argmin(dist(r[rat], r[c]))]))
    return chosen


def high_pass(d: np.ndarray, t: np.ndarray, *, omega_c: float = HIGH_PASS) -> np.ndarray:
    """``d`` (n, ...) sampled at the equally spaced ``t`` (n,), minus its least-squares cubic in
    time along axis 0, with the Fourier components below ``omega_c`` (rad per time unit) removed."""
    d = np.asarray(d, dtype=float)
    t = np.asarray(t, dtype=float)
    if d.shape[0] != len(t) or len(t) < 5:
        raise InvalidParameterError(f"invalid parameter `d`: expected n >= 5 samples matching t, got {d.shape}")
    flat = d.reshape(len(t), -1)
    s = (t - t.mean()) / max(float(np.ptp(t)), 1e-300)    # scaled time: a well-conditioned fit
    basis = np.vander(s, 4)
    r = flat - basis @ np.linalg.lstsq(basis, flat, rcond=None)[0]
    spec = np.fft.rfft(r.reshape(d.shape), axis=0)
    omega = 2 * np.pi * np.fft.rfftfreq(len(t), d=float(t[1] - t[0]))
    spec[omega < omega_c] = 0.0
    return np.fft.irfft(spec, n=len(t), axis=0)


def dominant_frequency(x: np.ndarray, t: np.ndarray, *, omega_c: float = HIGH_PASS) -> np.ndarray:
    """ω (rad per time unit) of the largest Fourier component above ``omega_c`` of each column
    of the high-passed ``x`` (n, ...) (Hann window; resolution 2π over the window)."""
    x = np.asarray(x, dtype=float)
    w = np.hanning(len(t)).reshape((-1,) + (1,) * (x.ndim - 1))
    amp = np.abs(np.fft.rfft(x * w, axis=0))
    omega = 2 * np.pi * np.fft.rfftfreq(len(t), d=float(t[1] - t[0]))
    amp[omega < omega_c] = -1.0
    return omega[np.argmax(amp, axis=0)]


def band_rms(x: np.ndarray, t: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """rms over the record of the part of each column of ``x`` (n, ...) whose Fourier components
    lie in ``band`` (rad per time unit), by Parseval on the rfft."""
    x = np.asarray(x, dtype=float)
    spec = np.fft.rfft(x, axis=0)
    omega = 2 * np.pi * np.fft.rfftfreq(len(t), d=float(t[1] - t[0]))
    inside = (omega >= band[0]) & (omega <= band[1])
    spec[~inside] = 0.0
    return np.sqrt(np.mean(np.fft.irfft(spec, n=len(t), axis=0) ** 2, axis=0))


def filtered_displacements(rec, grains: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(keep, d): the mask of the central samples of ``rec`` and the (n_kept, N, 3) high-passed
    displacements over them of every grain (or of ``grains``) from its position at the branch
    time (module doc)."""
    if rec.positions is None:
        raise InvalidParameterError(
            "invalid parameter `rec`: the record has no positions; sample it with positions=True")
    span = float(rec.t[-1] - rec.t[0])
    if span < 3 * EDGE:
        raise InvalidParameterError(f"invalid parameter `window`: trajectories need a window of at least "
                                    f"{3 * EDGE:g} time units (the filter drops {EDGE:g} at each end), got {span:g}")
    keep = (rec.t >= rec.t[0] + EDGE) & (rec.t <= rec.t[-1] - EDGE)
    pos = rec.positions if grains is None else rec.positions[:, grains]
    return keep, high_pass(pos - pos[0], rec.t)[keep]


def orbits(rec, *, lead: float, backbone: np.ndarray) -> pl.DataFrame:
    """Orbit axes of every grain over ``rec`` (:func:`granfault.endogenous.orbits.orbit_axes` of the
    high-passed displacements) with ``omega_x`` and ``omega_z``, the dominant frequencies of its
    x and z motion (:func:`dominant_frequency`), ``af_x``, ``af_y``, ``af_z`` the rms of its x, y,
    z displacement in :data:`AF_BAND` (:func:`band_rms`: how it moves at ω_AF), ``lead`` and
    ``role``."""
    from granfault.endogenous.orbits import orbit_axes

    keep, disp = filtered_displacements(rec)
    t = rec.t[keep]
    af = band_rms(disp, t, AF_BAND)
    return orbit_axes(disp, t).with_columns(
        pl.Series("omega_x", dominant_frequency(disp[:, :, 0], t)),
        pl.Series("omega_z", dominant_frequency(disp[:, :, 2], t)),
        *(pl.Series(f"af_{c}", af[:, k]) for k, c in enumerate("xyz")),
        pl.lit(float(lead)).alias("lead"),
        pl.Series("role", np.where(np.asarray(backbone, dtype=bool), "backbone", "rattler")))


def trajectories(rec, grains: list[int], *, lead: float, backbone: np.ndarray) -> pl.DataFrame:
    """Positions and high-passed displacements of ``grains`` over the central part of ``rec``
    (see module doc)."""
    keep, disp = filtered_displacements(rec, grains)
    t, p = rec.t[keep], rec.positions[keep]
    rows = []
    for j, g in enumerate(grains):
        rel = disp[:, j]
        rows.append(pl.DataFrame({"t_rel": t - rec.t0, "x": p[:, g, 0], "y": p[:, g, 1], "z": p[:, g, 2],
                                  "dx": rel[:, 0], "dy": rel[:, 1], "dz": rel[:, 2]}).with_columns(
            pl.lit(float(lead)).alias("lead"), pl.lit(int(g)).alias("grain"),
            pl.lit("backbone" if backbone[g] else "rattler").alias("role")))
    return pl.concat(rows)
