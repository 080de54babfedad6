"""Trajectories of neighbouring grains in V = 0 replicas (review §4d, Fig. 11).

:func:`choose_grains` picks a backbone grain near the middle of the gouge, its nearest backbone
neighbours and the nearest rattler (the review shows three backbone grains and one rattler);
:func:`trajectories` tabulates their positions over a record made with ``positions=True``
(:func:`granfault.endogenous.protocol.sample_velocities`); :func:`orbits` gives every grain's orbit axes
(:mod:`granfault.endogenous.orbits`).

Columns of the table: ``lead`` (t_s − t), ``grain`` (index), ``role`` (``backbone`` or
``rattler`` at that branch time, adopted criterion), ``t_rel`` = t' − t, ``x``, ``y``, ``z``
(unwrapped, d), and ``dx``, ``dy``, ``dz``: the displacement from the grain's position at t minus
the mean displacement of its height layer (**choice**: near a slip the V = 0 replica keeps
sliding, and the layer's collective slide would hide the grain's own oscillation).
"""

from __future__ import annotations

import numpy as np
import polars as pl

from granfault.endogenous.velocity_correlation import LAYER_THICKNESS
from granfault.errors import InvalidParameterError

__all__ = ["choose_grains", "layer_displacements", "orbits", "trajectories"]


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


def layer_displacements(rec) -> np.ndarray:
    """(n, N, 3) displacement of every grain from its position at t minus the mean displacement
    of its height layer (see module doc)."""
    if rec.positions is None:
        raise InvalidParameterError(
            "invalid parameter `rec`: the record has no positions; sample it with positions=True")
    layer = np.floor((rec.z0 - rec.z0.min()) / LAYER_THICKNESS).astype(np.int64)
    disp = rec.positions - rec.positions[0]
    rel = np.empty_like(disp)
    for lay in np.unique(layer):
        same = layer == lay
        rel[:, same] = disp[:, same] - disp[:, same].mean(axis=1, keepdims=True)
    return rel


def orbits(rec, *, lead: float, backbone: np.ndarray) -> pl.DataFrame:
    """Orbit axes of every grain over ``rec`` (:func:`granfault.endogenous.orbits.orbit_axes` of the
    layer-relative displacements), with ``lead`` and ``role``."""
    from granfault.endogenous.orbits import orbit_axes

    return orbit_axes(layer_displacements(rec), rec.t).with_columns(
        pl.lit(float(lead)).alias("lead"),
        pl.Series("role", np.where(np.asarray(backbone, dtype=bool), "backbone", "rattler")))


def trajectories(rec, grains: list[int], *, lead: float, backbone: np.ndarray) -> pl.DataFrame:
    """Positions and layer-relative displacements of ``grains`` over ``rec`` (see module doc)."""
    p = rec.positions
    disp = layer_displacements(rec)
    rows = []
    for g in grains:
        rel = disp[:, g]
        rows.append(pl.DataFrame({"t_rel": rec.t - rec.t0, "x": p[:, g, 0], "y": p[:, g, 1], "z": p[:, g, 2],
                                  "dx": rel[:, 0], "dy": rel[:, 1], "dz": rel[:, 2]}).with_columns(
            pl.lit(float(lead)).alias("lead"), pl.lit(int(g)).alias("grain"),
            pl.lit("backbone" if backbone[g] else "rattler").alias("role")))
    return pl.concat(rows)
