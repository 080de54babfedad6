"""Theory of the vibrated systems of the review, §3b–c (Eqs. 3.8–3.11), and the lift-off
threshold of one grain on a soft contact.

Frequencies f are in cycles per unit time; ω = 2πf is angular. Units: m = d = 1.

* :func:`f1_detachment` — Eq. (3.11): 2πf1 = sqrt(g/A), the frequency at which the plate's peak
  acceleration A(2πf)² reaches g (Γ = 1).
* :func:`capozza_f1` — Eq. (3.9) (Capozza et al.): the detachment frequency with viscous damping
  η for a layer of mass M_p under a top plate (M = M_p + M_top) loaded by F_N. **Reading:** as
  printed, Eq. (3.9) reduces for η → 0 to sqrt(F_N/(M A)), which Eq. (3.11) (F_N = M g) writes
  as 2πf1; so the right-hand side of Eq. (3.9) is an angular frequency, and ``capozza_f1``
  returns it divided by 2π (docs/model.md §7 notes the same).
* :func:`capozza_f2` — Eq. (3.10): f2 = sqrt(2π F_N/(M A)), read in the same way as an angular
  frequency (so that f2/f1 = sqrt(2π) for η = 0); divided by 2π on return. The review gives no
  way to decide the reading; ``angular=False`` returns the printed value as it stands.
* :func:`f2_over_f1_dissipation` — the energy-balance argument of §3c: Ė_dis ~ (1 − e²) f E_in
  against an f-independent Ė_in gives f2 ∝ (1 − e²)⁻¹; :func:`fit_f2_dissipation` fits
  f2/f1 = a + b/(1 − e²) to measured points.
* :func:`liftoff_gamma` — a grain on a plate through a linear spring–dashpot contact (k_n, e)
  is a driven damped oscillator; the contact opens (overlap reaches 0) once
  Γ ≥ Γ_c = |1 − (ω/ω₀)² + i γ_n ω/ω₀²| with ω₀² = k_n/m, slightly below 1 for ω ≪ ω₀.
"""

from __future__ import annotations

import math

import numpy as np

from granfault.contact import gamma_n
from granfault.errors import InvalidParameterError

__all__ = [
    "capozza_f1", "capozza_f2", "dissipation_factor", "f1_detachment",
    "f2_over_f1_dissipation", "fit_f2_dissipation", "gamma", "liftoff_gamma",
]


def _pos(name: str, value: float, *, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidParameterError(f"invalid parameter `{name}`: must be {bound}, got {value}")
    return v


def gamma(amplitude: float, frequency: float, gravity: float) -> float:
    """Reduced peak acceleration Γ = A (2πf)²/g of the plate."""
    a = _pos("amplitude", amplitude, allow_zero=True)
    f = _pos("frequency", frequency)
    g = _pos("gravity", gravity)
    return a * (2 * math.pi * f) ** 2 / g


def f1_detachment(amplitude: float, gravity: float) -> float:
    """Eq. (3.11): f1 = sqrt(g/A)/(2π), in cycles per unit time (A > 0, g > 0)."""
    a = _pos("amplitude", amplitude)
    g = _pos("gravity", gravity)
    return math.sqrt(g / a) / (2 * math.pi)


def capozza_f1(*, normal_force: float, mass_total: float, mass_layer: float, amplitude: float,
               damping: float = 0.0, angular: bool = True) -> float:
    """Eq. (3.9): f1 = (η/2) (M_p/M + sqrt(M_p²/M² + 4 F_N/(M A η²))).

    With η = 0 this is sqrt(F_N/(M A)). ``angular=True`` (default, see the module docstring)
    reads the right-hand side as 2πf1 and returns f1 in cycles per unit time.
    """
    fn = _pos("normal_force", normal_force, allow_zero=True)
    m = _pos("mass_total", mass_total)
    mp = _pos("mass_layer", mass_layer, allow_zero=True)
    a = _pos("amplitude", amplitude)
    eta = _pos("damping", damping, allow_zero=True)
    if mp > m:
        raise InvalidParameterError(f"invalid parameter `mass_layer`: M_p = {mp} cannot exceed M = {m}")
    # (η/2)(r + sqrt(r² + 4 F_N/(M A η²))) written so that η → 0 is exact
    r = mp / m
    val = 0.5 * (eta * r + math.sqrt((eta * r) ** 2 + 4 * fn / (m * a)))
    return val / (2 * math.pi) if angular else val


def capozza_f2(*, normal_force: float, mass_total: float, amplitude: float, angular: bool = True) -> float:
    """Eq. (3.10): f2 = sqrt(2π F_N/(M A)); ``angular=True`` returns it divided by 2π."""
    fn = _pos("normal_force", normal_force, allow_zero=True)
    m = _pos("mass_total", mass_total)
    a = _pos("amplitude", amplitude)
    val = math.sqrt(2 * math.pi * fn / (m * a))
    return val / (2 * math.pi) if angular else val


def dissipation_factor(restitution) -> np.ndarray:
    """1/(1 − e²), the abscissa of the inset of the review's Fig. 6 (e in (0, 1))."""
    e = np.asarray(restitution, dtype=float)
    if np.any(~np.isfinite(e)) or np.any(e <= 0) or np.any(e >= 1):
        raise InvalidParameterError(f"invalid parameter `restitution`: e must lie in (0, 1), got {restitution}")
    return 1.0 / (1.0 - e**2)


def f2_over_f1_dissipation(restitution, slope: float, intercept: float = 0.0) -> np.ndarray:
    """The §3c scaling f2/f1 = intercept + slope/(1 − e²) (slope and intercept from a fit)."""
    return intercept + slope * dissipation_factor(restitution)


def fit_f2_dissipation(restitution, f2_over_f1, weights=None) -> dict[str, float]:
    """Least-squares fit of f2/f1 = a + b/(1 − e²); returns a, b, their standard errors and R².

    ``weights`` are 1/σ² of the f2/f1 values (default equal). Needs at least 3 points for errors.
    """
    x = dissipation_factor(restitution)
    y = np.asarray(f2_over_f1, dtype=float)
    if len(x) != len(y) or len(x) < 2:
        raise InvalidParameterError("invalid parameter `f2_over_f1`: need one value per restitution, at least 2")
    w = np.ones_like(y) if weights is None else np.asarray(weights, dtype=float)
    X = np.column_stack([np.ones_like(x), x])
    W = np.diag(w)
    cov = np.linalg.pinv(X.T @ W @ X)
    a, b = cov @ X.T @ W @ y
    res = y - (a + b * x)
    dof = len(x) - 2
    s2 = float(res @ W @ res / dof) if dof > 0 else float("nan")
    ss_tot = float(((y - y.mean()) ** 2).sum())
    return {"intercept": float(a), "slope": float(b),
            "intercept_err": float(math.sqrt(s2 * cov[0, 0])) if dof > 0 else float("nan"),
            "slope_err": float(math.sqrt(s2 * cov[1, 1])) if dof > 0 else float("nan"),
            "r2": 1.0 - float((res**2).sum()) / ss_tot if ss_tot > 0 else float("nan")}


def liftoff_gamma(frequency: float, *, kn: float = 2000.0, restitution: float = 0.8, mass: float = 1.0) -> float:
    """Γ_c at which a grain resting on a plate vibrating at f loses contact, for the linear
    spring–dashpot contact (which can pull while the overlap is positive, as LAMMPS's).

    The overlap obeys δ̈ + γ_n δ̇ + ω₀² δ = g + Z̈; in the steady state it oscillates about g/ω₀²
    with amplitude A ω²/|ω₀² − ω² + i γ_n ω|, so it first reaches 0 when
    Γ = A ω²/g ≥ |1 − ω²/ω₀² + i γ_n ω/ω₀²|. For ω ≪ ω₀ this is 1 − O(ω/ω₀) (rigid limit 1).
    """
    f = _pos("frequency", frequency)
    w0sq = _pos("kn", kn) / _pos("mass", mass)
    w = 2 * math.pi * f
    gam = gamma_n(kn, mass, restitution)
    return abs(complex(1.0 - w * w / w0sq, gam * w / w0sq))
