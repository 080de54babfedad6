"""Orientation of grain orbits (review §4d: backbone grains move on ellipse-like orbits).

For each grain, the displacement record d(t') (high-passed, see
:mod:`granfault.endogenous.trajectories`) minus its least-squares straight line (the slow creep
of a V = 0 replica, **choice**) is reduced to its 3 × 3 covariance. Its eigenvectors are the
orbit's axes: the largest is the major axis, ``theta_deg`` its angle with z in [0°, 90°] (an
axis has no sign), ``x_theta_deg`` its angle with x in [0°, 90°], ``normal_theta_deg`` the
angle of the smallest (the normal of the orbit's plane) with z (0° for an orbit in the x–y
plane), ``amplitude`` = sqrt of the largest eigenvalue (rms displacement along it, d),
``flatness`` = sqrt(λ2/λ1) (0 for a line, 1 for a circle: the ellipticity) and ``planarity`` =
sqrt(λ3/λ1) (0 for an orbit in a plane).

An isotropic distribution of axes gives P(θ) = sin θ per radian on [0, π/2]: the baseline
drawn beside the histograms.
"""

from __future__ import annotations

import math

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = ["axis_histogram", "orbit_axes"]


def orbit_axes(disp: np.ndarray, t: np.ndarray) -> pl.DataFrame:
    """Orbit axes of every grain of a displacement record ``disp`` (n, N, 3) at times ``t`` (n,).

    Returns one row per grain: ``grain``, ``theta_deg``, ``x_theta_deg``, ``normal_theta_deg``,
    ``amplitude``, ``flatness``, ``planarity`` (see the module doc).
    """
    d = np.asarray(disp, dtype=float)
    t = np.asarray(t, dtype=float)
    if d.ndim != 3 or d.shape[2] != 3 or d.shape[0] != len(t) or len(t) < 3:
        raise InvalidParameterError(f"invalid parameter `disp`: expected (n >= 3, N, 3) matching t, got {d.shape}")
    # remove each grain's straight-line drift (least squares in time)
    tc = t - t.mean()
    slope = np.einsum("k,kgc->gc", tc, d - d.mean(axis=0)) / np.dot(tc, tc)
    r = d - d.mean(axis=0) - tc[:, None, None] * slope[None]
    cov = np.einsum("kga,kgb->gab", r, r) / len(t)
    w, v = np.linalg.eigh(cov)  # ascending eigenvalues
    w = np.clip(w, 0.0, None)
    def angle(cos: np.ndarray) -> np.ndarray:  # of an axis (no sign) with a coordinate axis, degrees
        return np.degrees(np.arccos(np.clip(np.abs(cos), 0.0, 1.0)))

    big = np.where(w[:, 2] > 0, w[:, 2], 1.0)
    # v[:, i, k]: component i of eigenvector k (k = 2 the major axis, k = 0 the plane's normal)
    return pl.DataFrame({"grain": np.arange(d.shape[1]), "theta_deg": angle(v[:, 2, 2]),
                         "x_theta_deg": angle(v[:, 0, 2]), "normal_theta_deg": angle(v[:, 2, 0]),
                         "amplitude": np.sqrt(w[:, 2]),
                         "flatness": np.sqrt(w[:, 1] / big), "planarity": np.sqrt(w[:, 0] / big)})


def axis_histogram(theta_deg: np.ndarray, *, bins: int = 9) -> pl.DataFrame:
    """P(θ) per radian of axis angles on [0°, 90°] with the isotropic baseline sin θ and counting
    errors."""
    theta = np.radians(np.asarray(theta_deg, dtype=float))
    edges = np.linspace(0.0, math.pi / 2, bins + 1)
    counts, _ = np.histogram(theta, bins=edges)
    width = np.diff(edges)
    n = max(1, len(theta))
    iso = (np.cos(edges[:-1]) - np.cos(edges[1:])) / width  # bin average of sin θ
    return pl.DataFrame({"theta_deg": np.degrees(0.5 * (edges[:-1] + edges[1:])), "p": counts / (n * width),
                         "p_err": np.sqrt(counts) / (n * width), "isotropic": iso, "count": counts})
