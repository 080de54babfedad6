"""Parameters of the single-block models A, B, C (review §3a, Eqs. 3.1–3.7).

Units: block mass m = 1, drive stiffness k_d = 1, so the time unit is sqrt(m/k_d) and the
undamped drive period is 2π. The review gives no parameter values (its source, GLPC12 =
Giacco, Lippiello, Pica Ciamarra, PRE 2012, is not reproduced here), so **every default is a
choice**; each field says why. The same defaults live in the Rust core
(``BlockParams::defaults``); a test checks the two agree.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

from granfault.errors import InvalidParameterError

__all__ = ["MODELS", "PLATE_TANGENTIAL", "BlockParams"]

MODELS = ("A", "B", "C")

#: Readings of the plate's tangential motion (``BlockParams.plate_tangential``): the printed
#: equations, the friction history only, the friction history and γ_t.
PLATE_TANGENTIAL = ("off", "friction", "friction+drag")


#: Largest magnitude of a block parameter (units m = k_d = 1): beyond it products such as V_d² overflow.
MAX_MAGNITUDE = 1e12


def _check(name: str, value: float, *, positive: bool) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise InvalidParameterError(f"invalid parameter `{name}` = {value!r}: must be a finite number")
    if abs(value) > MAX_MAGNITUDE:
        raise InvalidParameterError(f"invalid parameter `{name}` = {value!r}: must be at most {MAX_MAGNITUDE:g} "
                                    "in magnitude (the model's products of parameters would overflow)")
    if positive and value <= 0:
        raise InvalidParameterError(f"invalid parameter `{name}` = {value!r}: must be > 0")
    if not positive and value < 0:
        raise InvalidParameterError(f"invalid parameter `{name}` = {value!r}: must be >= 0")


@dataclass(frozen=True)
class BlockParams:
    """Physical parameters of one block (all defaults are documented choices).

    Equations (tangent frame; for model A the lab frame, α = 0), with δ = Z_p' − z',
    Θ = Θ(δ), α = arctan(∂Z_p/∂x) = arctan(A_x k_x cos(k_x x')):

    * model A (Eqs. 3.2–3.3), flat plate Z_p = A sin(2πft):
      m z̈ = k_n (Z_p − z) Θ − γ_n (ż − Ż_p) Θ − m g,
      m ẍ = −k_d (x − V_d t) − γ_t ẋ − k_t F;
    * model B (Eqs. 3.4–3.5):
      m z̈' = k_n (Z_p' − z') Θ − γ_n (ż' − Ż_p') Θ + k_d (x' − V_d t) sin α − m g cos α,
      m ẍ' = −k_d (x' − V_d t) cos α − γ_t ẋ' − k_t F − m g sin α;
    * model C (Eqs. 3.6–3.7): as B with the load P_l normal to the surface in place of gravity,
      m z̈' = … + k_d (x' − V_d t) sin α − P_l,  m ẍ' = −k_d (x' − V_d t) cos α − γ_t ẋ' − k_t F.

    F = ∫ ẋ' dt since the contact began, F = 0 out of contact and whenever |k_t F| ≥ μ_s N, with
    N = k_n δ + γ_n δ̇ the instantaneous normal contact force (choice). In the tangent frame
    Z_p' = A sin(2πft) cos α is the normal part of the plate's vibration (the corrugation is the
    frame's own shape); see ``granfault-core/src/block/model.rs`` for how the frame is resolved.

    Attributes
    ----------
    model : {"A", "B", "C"}
        Which variant. Default "A".
    mass : float
        Block mass m. Default 1 (unit of mass).
    k_d : float
        Drive spring. Default 1 (unit of stiffness).
    v_d : float
        Drive velocity V_d. Default 0.02 (choice): below v* = μ_s m g/sqrt(m k_t) = 0.05, the
        speed under which the tangential spring catches the block, so the unvibrated block
        stick-slips; one cycle lasts ≈ μ_s m g/(k_d V_d) ≈ 25.
    k_n : float
        Normal contact stiffness. Default 1000 (choice): static overlap mg/k_n = 1e-3, contact
        frequency sqrt(k_n/m) ≈ 31.6 ≫ drive frequency 1.
    gamma_n : float
        Normal dashpot γ_n. Default 10 (choice): restitution e ≈ 0.60.
    k_t : float
        Tangential (Cundall) spring. Default 100 (choice): 100 k_d, 0.1 k_n.
    gamma_t : float
        Tangential viscous constant, acting on ẋ' at all times as Eqs. 3.3/3.5/3.7 are written.
        Default 0.5 (choice): drive damping ratio γ_t/(2 sqrt(m k_d)) = 0.25.
    mu_s : float
        Static friction coefficient of the reset rule. Default 0.5 (choice).
    g : float
        Gravity (models A, B). Default 1 (choice: m g = k_d × 1).
    p_l : float
        Normal confining force of model C. Default 1 = m g (choice: same load as A).
    amp : float
        Vibration amplitude A ≥ 0. Default 0.
    freq : float
        Vibration frequency f > 0 (cycles per unit time). Default 1.
    amp_x : float or None
        Corrugation amplitude A_x; must be 0 for model A. Default None → 0 for A and 0.05 for
        B, C (choice: with k_x = 2π the Prandtl–Tomlinson number m g A_x k_x²/k_d ≈ 2 > 1, so in
        model B gravity along the slope alone traps the block between bumps; slope ≈ 17°).
    k_x : float
        Corrugation wave number. Default 2π (choice: wavelength 1).
    plate_tangential : {"off", "friction", "friction+drag"}
        Alternative readings of Eqs. 3.4–3.7 (default "off": the printed equations). The rigid
        plate moves vertically at Ż = 2πf A cos(2πft); the printed equations keep its normal
        part Ż cos α and drop its part along the tilted surface, Ż sin α. With "friction" the
        shear spring sees the velocity relative to the surface, Ḟ = u = ẋ' − Ż sin α, and the
        dashpot stays −γ_t ẋ' (as printed it acts in flight too: a drag against the lab). With
        "friction+drag" the dashpot is −γ_t u as well, γ_t read as a contact element like γ_n —
        the same as writing x' in the frame translating with the plate, where the block feels
        the pseudo-force −m Z̈ sin α. No effect where sin α = 0 (model A, A_x = 0) or A = 0.
        Derivation in ``granfault-core/src/block/model.rs``.

    Use :meth:`with_stiffness` to change k_n at fixed restitution (γ_n ∝ sqrt(m k_n)).
    """

    model: str = "A"
    mass: float = 1.0
    k_d: float = 1.0
    v_d: float = 0.02
    k_n: float = 1000.0
    gamma_n: float = 10.0
    k_t: float = 100.0
    gamma_t: float = 0.5
    mu_s: float = 0.5
    g: float = 1.0
    p_l: float = 1.0
    amp: float = 0.0
    freq: float = 1.0
    amp_x: float | None = field(default=None)
    k_x: float = 2.0 * math.pi
    plate_tangential: str = "off"

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or self.model.upper() not in MODELS:
            raise InvalidParameterError(
                f"invalid parameter `model` = {self.model!r}: use one of 'A', 'B', 'C'")
        object.__setattr__(self, "model", self.model.upper())
        if self.amp_x is None:
            object.__setattr__(self, "amp_x", 0.0 if self.model == "A" else 0.05)
        for name in ("mass", "k_d", "v_d", "k_n", "k_t", "freq", "k_x"):
            _check(name, getattr(self, name), positive=True)
        for name in ("gamma_n", "gamma_t", "mu_s", "g", "p_l", "amp", "amp_x"):
            _check(name, getattr(self, name), positive=False)
        if self.plate_tangential not in PLATE_TANGENTIAL:
            raise InvalidParameterError(
                f"invalid parameter `plate_tangential` = {self.plate_tangential!r}: use one of {PLATE_TANGENTIAL}")
        if self.v_d < 1e-12:
            # φ is normalised by V_d²: below ~1e-154 that underflows to 0 and φ becomes NaN
            raise InvalidParameterError(
                f"invalid parameter `v_d` = {self.v_d!r}: the drive speed must be >= 1e-12 (φ is normalised "
                "by V_d²)")
        if self.model == "A" and self.amp_x != 0:
            raise InvalidParameterError(
                f"invalid parameter `amp_x` = {self.amp_x!r}: model A is the flat plate; "
                "set amp_x = 0 or use model B/C")
        if self.model != "C" and self.g <= 0:
            raise InvalidParameterError(
                f"invalid parameter `g` = {self.g!r}: models A and B need gravity > 0 to press "
                "the block on the plate")
        if self.model == "C" and self.p_l <= 0:
            raise InvalidParameterError(
                f"invalid parameter `p_l` = {self.p_l!r}: model C needs a confining force > 0")

    def replace(self, **changes) -> BlockParams:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def with_stiffness(self, k_n: float) -> BlockParams:
        """A copy with the normal stiffness ``k_n`` and γ_n scaled by sqrt(k_n/self.k_n), which
        keeps the damping ratio γ_n/(2 sqrt(m k_n)) and so the restitution
        (:attr:`restitution`) unchanged. At the defaults (k_n = 1000, γ_n = 10, e ≈ 0.605):
        k_n = 1e4 → γ_n = 31.6, k_n = 1e5 → γ_n = 100."""
        _check("k_n", k_n, positive=True)
        return self.replace(k_n=float(k_n), gamma_n=self.gamma_n * math.sqrt(k_n / self.k_n))

    @property
    def restitution(self) -> float:
        """Normal restitution e of the block on a fixed plate (gravity neglected during the
        contact): e = exp(−π ζ/sqrt(1 − ζ²)), ζ = γ_n/(2 sqrt(m k_n)); 0 if ζ ≥ 1."""
        from granfault.block.theory import restitution

        return restitution(k_n=self.k_n, gamma_n=self.gamma_n, mass=self.mass)

    @property
    def contact_frequency(self) -> float:
        """f0 = sqrt(k_n/m)/(2π), the undamped frequency of the block on its contact spring
        (cycles per unit time; 5.03 at the defaults)."""
        return math.sqrt(self.k_n / self.mass) / (2.0 * math.pi)

    def to_dict(self) -> dict:
        """All fields as a plain dict (what the native module takes, and the table metadata)."""
        return asdict(self)

    @property
    def g_eff(self) -> float:
        """Acceleration pressing the block on the plate: g (A, B) or P_l/m (C)."""
        return self.p_l / self.mass if self.model == "C" else self.g

    @property
    def v_star(self) -> float:
        """v* = μ_s m g_eff / sqrt(m k_t): the drive speed below which the unvibrated block
        stick-slips (its kinetic energy ½ m V_d² is below the elastic energy
        ½ (μ_s N)²/k_t at which the tangential spring resets)."""
        return self.mu_s * self.mass * self.g_eff / math.sqrt(self.mass * self.k_t)
