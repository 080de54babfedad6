"""Closed-form lines drawn on the phase diagrams.

* Detachment line (review, model A): A = g/(2πf)² — the plate's peak acceleration equals g.
* Unloading line of the spring–dashpot contact (our derivation, linear response): a block resting
  on the plate through k_n, γ_n, driven by Z_p = A sin ωt, carries the normal force
  N(t) = m g + m z̈(t) (Eq. 3.2) with z̈ = −ω² z and z = Z_p (k_n + iγ_n ω)/(k_n − m ω² + iγ_n ω), so N first
  reaches 0 at
      A_u(ω) = g |k_n − m ω² + iγ_n ω| / (ω² |k_n + iγ_n ω|).
  For ω ≪ sqrt(k_n/m) this is the detachment line; above ω = sqrt(2 k_n/m) it lies above it
  (the plate moves too fast for the block to follow and cannot pull away from it), which is
  where friction comes back at high frequency.
* Restitution of the linear spring–dashpot (gravity neglected during the contact, which ends
  at δ = 0): e = exp(−π ζ/sqrt(1 − ζ²)) with ζ = γ_n/(2 sqrt(m k_n)). At fixed e, γ_n ∝ sqrt(k_n).

Scaling. With γ_n ∝ sqrt(k_n) the normal dynamics of model A depends on f and A only through
f/f0, f0 = sqrt(k_n/m)/(2π), and A k_n/(m g): the detachment line is A k_n/(m g) = (f0/f)² and
the unloading line is a function of f/f0 times m g/k_n. Only the tangential side (drive, k_t,
the stick-slip cycle) is not rescaled. A feature of the contact therefore moves with f0 ∝ sqrt(k_n).
"""

from __future__ import annotations

import numpy as np

__all__ = ["detachment_amplitude", "gamma_n_for_restitution", "recovery_frequency", "restitution",
           "unloading_amplitude"]


def detachment_amplitude(freq, g_eff: float = 1.0):
    """A = g_eff/(2πf)² (units of length; ``freq`` in cycles per unit time)."""
    w = 2.0 * np.pi * np.asarray(freq, dtype=float)
    return g_eff / w**2


def unloading_amplitude(freq, *, g_eff: float = 1.0, mass: float = 1.0, k_n: float = 1000.0,
                        gamma_n: float = 10.0):
    """A_u(f) at which the linear-response normal force first reaches 0 (see module doc)."""
    w = 2.0 * np.pi * np.asarray(freq, dtype=float)
    num = np.abs(k_n - mass * w**2 + 1j * gamma_n * w)
    den = np.abs(k_n + 1j * gamma_n * w)
    return g_eff * num / (w**2 * den)


def recovery_frequency(*, mass: float = 1.0, k_n: float = 1000.0) -> float:
    """f at which A_u crosses the detachment line: 2πf = sqrt(2 k_n/m)."""
    return float(np.sqrt(2.0 * k_n / mass) / (2.0 * np.pi))


def restitution(*, k_n: float, gamma_n: float, mass: float = 1.0) -> float:
    """Normal restitution e = exp(−π ζ/sqrt(1 − ζ²)), ζ = γ_n/(2 sqrt(m k_n)); 0 for ζ ≥ 1."""
    zeta = gamma_n / (2.0 * np.sqrt(mass * k_n))
    if zeta >= 1.0:
        return 0.0
    return float(np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2)))


def gamma_n_for_restitution(e: float, *, k_n: float, mass: float = 1.0) -> float:
    """γ_n giving restitution 0 < e ≤ 1 at stiffness k_n: γ_n = 2 sqrt(m k_n) ζ,
    ζ = −ln e/sqrt(π² + ln² e)."""
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution must be in (0, 1], got {e!r}")
    lg = np.log(e)
    return float(2.0 * np.sqrt(mass * k_n) * (-lg) / np.sqrt(np.pi**2 + lg**2))
