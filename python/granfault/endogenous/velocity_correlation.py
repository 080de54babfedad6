"""Velocity autocorrelation C(t, t') and its spectrum |Ĉ(t, ω)| (review §4c, Fig. 10).

- C(t, t_k) = Σ_i v_i(t)·v_i(t_k) / Σ_i v_i(t)·v_i(t)  (so C(t, t) = 1 exactly).
- |Ĉ(t, ω)| = |Σ_k w_k c_k e^{−iω(t_k − t)}| / Σ_k w_k with a Hann window w_k and c = C minus its
  least-squares quadratic trend (**choices**: the normalisation makes a constant 1 give 1 at
  ω = 0 and a unit cosine 1/2 at its frequency; the window removes the leakage of the finite
  record; the detrending removes the slow growth or decay of C, which otherwise dominates every
  frequency below ~0.3π).
- *References* (:data:`REFERENCES`, :func:`in_reference`): ``raw`` the grains' velocities as they
  are — the review's definition and the default; ``global`` minus the mean velocity of all
  grains at each sample; ``layer`` minus the mean velocity of the grain's 1-d height layer
  (:func:`relative_to_layers`). The two variants are reported beside the raw one, never instead of
  it: near a slip a V = 0 replica keeps sliding with a shear profile across the gouge, which the
  layer reference removes — and so does it remove any motion uniform within a layer, such as the
  vertical standing wave of Eq. 4.1 (:func:`layer_means` is exactly what it removes).
"""

from __future__ import annotations

import math

import numpy as np

from granfault.errors import InvalidParameterError

__all__ = [
    "LAYER_THICKNESS",
    "REFERENCES",
    "autocorrelation",
    "detrend",
    "in_reference",
    "layer_means",
    "relative_to_layers",
    "spectral_peak",
    "spectrum",
]

#: Thickness of the height layers of :func:`relative_to_layers`, in d (choice: one grain).
LAYER_THICKNESS = 1.0
#: Velocity references, the review's first (see the module doc).
REFERENCES = ("raw", "global", "layer")


def in_reference(v: np.ndarray, z: np.ndarray, reference: str) -> np.ndarray:
    """Velocities (n, N, 3) in ``reference`` (one of :data:`REFERENCES`; ``z`` (N,) the heights
    of the grains at the first sample, used by ``layer`` only)."""
    v = np.asarray(v, dtype=float)
    if reference == "raw":
        return v
    if reference == "global":
        return v - v.mean(axis=1, keepdims=True)
    if reference == "layer":
        return relative_to_layers(v, z)
    raise InvalidParameterError(f"invalid parameter `reference`: {reference!r}; choose one of {list(REFERENCES)}")


def relative_to_layers(v: np.ndarray, z: np.ndarray, *, thickness: float = LAYER_THICKNESS) -> np.ndarray:
    """Velocities (n, N, 3) minus, at each sample, the mean velocity of the grains of the same
    height layer (:func:`layer_means`). Layers are slabs of ``thickness`` (default 1 d) in the
    heights ``z`` (N,) of the grains at the first sample, counted from the lowest grain."""
    v = np.asarray(v, dtype=float)
    return v - layer_means(v, z, thickness=thickness)


def layer_means(v: np.ndarray, z: np.ndarray, *, thickness: float = LAYER_THICKNESS) -> np.ndarray:
    """(n, N, 3): at each sample, every grain's entry is the mean velocity of its height layer
    (the part :func:`relative_to_layers` removes; layers as there)."""
    v = np.asarray(v, dtype=float)
    z = np.asarray(z, dtype=float)
    if not (math.isfinite(thickness) and thickness > 0):
        raise InvalidParameterError(f"invalid parameter `thickness`: must be > 0, got {thickness}")
    if v.ndim != 3 or z.shape != (v.shape[1],):
        raise InvalidParameterError(f"invalid parameter `z`: expected shape ({v.shape[1]},), got {z.shape}")
    layer = np.floor((z - z.min()) / thickness).astype(np.int64)
    count = np.bincount(layer).astype(float)
    out = np.empty_like(v)
    for k in range(v.shape[0]):
        mean = np.stack([np.bincount(layer, weights=v[k, :, a], minlength=len(count)) for a in range(3)], 1)
        out[k] = (mean / np.maximum(count, 1.0)[:, None])[layer]
    return out


def autocorrelation(v: np.ndarray) -> np.ndarray:
    """C(t_0, t_k) = Σ_i v_i(t_0)·v_i(t_k) / Σ_i |v_i(t_0)|² for a (n, N, k) velocity record
    (k = 3 for full vectors, 1 for one component)."""
    v = np.asarray(v, dtype=float)
    if v.ndim != 3 or v.shape[0] < 1:
        raise InvalidParameterError(f"invalid parameter `v`: expected shape (n, N, k), got {v.shape}")
    norm = np.einsum("ij,ij->", v[0], v[0])
    if not norm > 0:
        raise InvalidParameterError("invalid parameter `v`: the grains are at rest at t, C is undefined")
    return np.einsum("ij,kij->k", v[0], v) / norm


def detrend(c: np.ndarray) -> np.ndarray:
    """``c`` minus its least-squares quadratic in the sample index (its mean if < 4 samples)."""
    c = np.asarray(c, dtype=float)
    if len(c) < 4:
        return c - c.mean()
    k = np.arange(len(c))
    return c - np.polyval(np.polyfit(k, c, 2), k)


def spectrum(c: np.ndarray, h: float, *, omegas: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """|Ĉ(ω)| of a correlation sampled every ``h`` time units (Hann window, normalised so that a
    constant 1 gives 1 at ω = 0).

    ``omegas`` (rad per time unit) defaults to the FFT frequencies of the record. Returns
    (omega, |Ĉ|). Detrend first (:func:`detrend`) to see oscillations on top of a slow change.
    """
    c = np.asarray(c, dtype=float)
    if not (math.isfinite(h) and h > 0):
        raise InvalidParameterError(f"invalid parameter `h`: the sampling interval must be > 0, got {h}")
    n = len(c)
    w = np.hanning(n) if n > 2 else np.ones(n)
    if omegas is None:
        omegas = 2 * math.pi * np.fft.rfftfreq(n, d=h)
    tk = np.arange(n) * h
    amp = np.abs(np.exp(-1j * np.outer(omegas, tk)) @ (w * c)) / w.sum()
    return np.asarray(omegas), amp


def spectral_peak(omega: np.ndarray, amp: np.ndarray, *, band: tuple[float, float]) -> float:
    """ω of the largest ``amp`` inside ``band`` (rad per time unit); NaN when the maximum sits on
    an edge of the band (the tail of a slower or faster part, not a peak)."""
    omega, amp = np.asarray(omega, float), np.asarray(amp, float)
    m = np.flatnonzero((omega >= band[0]) & (omega <= band[1]))
    if len(m) < 3:
        raise InvalidParameterError(f"invalid parameter `band`: fewer than 3 frequencies in {band}")
    k = int(np.argmax(amp[m]))
    return float(omega[m[k]]) if 0 < k < len(m) - 1 else float("nan")
