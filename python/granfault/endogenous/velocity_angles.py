"""Angles θ_i between grain velocities and the z axis, and their distribution P(θ) (review §4d,
Fig. 12). For an isotropic velocity field P(θ) = sin(θ)/2 per radian, drawn beside every
histogram."""

from __future__ import annotations

import math

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = ["angle_histogram", "velocity_angles"]


def velocity_angles(v: np.ndarray) -> np.ndarray:
    """θ_i in degrees, in [0°, 180°], between each velocity (…, 3) and the z axis; grains at rest
    are dropped."""
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 0
    return np.degrees(np.arccos(np.clip(v[moving, 2] / speed[moving], -1.0, 1.0)))


def angle_histogram(theta_deg: np.ndarray, *, bins: int = 18) -> pl.DataFrame:
    """P(θ) per radian on [0°, 180°] in ``bins`` equal bins (default 18, 10° each), with the
    isotropic baseline sin(θ)/2 averaged over each bin and the counting error √count.

    Columns: ``theta_deg`` (bin centre), ``p``, ``p_err``, ``isotropic``, ``count``.
    """
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
        raise InvalidParameterError(f"invalid parameter `bins`: an integer >= 1, got {bins!r}")
    theta = np.radians(np.asarray(theta_deg, dtype=float))
    edges = np.linspace(0.0, math.pi, bins + 1)
    counts, _ = np.histogram(theta, bins=edges)
    width = np.diff(edges)
    n = max(1, len(theta))
    centre = 0.5 * (edges[:-1] + edges[1:])
    iso = (np.cos(edges[:-1]) - np.cos(edges[1:])) / 2 / width  # exact bin average of sin/2
    return pl.DataFrame({"theta_deg": np.degrees(centre), "p": counts / (n * width),
                         "p_err": np.sqrt(counts) / (n * width), "isotropic": iso, "count": counts})
