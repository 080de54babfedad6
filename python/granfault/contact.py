"""The contact law: its parameters (:class:`Contact`) and closed forms (docs/model.md §1), in Python
for analysis and checks.

For a binary collision of effective mass m_eff on a spring k_n with dashpot m_eff γ_n:
e = exp(−γ_n t_c / 2) and t_c = π / sqrt(k_n/m_eff − γ_n²/4). The engine derives γ_n from e the
same way (``granfault_core::contact``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["LAWS", "Contact", "contact_time", "gamma_n", "hertz_confined_speed", "hertz_contact_time", "hertz_gamma_n",
           "hertz_restitution", "restitution_for"]


#: The contact laws (``Contact.law``): Hooke–Silbert and Hertz–Mindlin.
LAWS = ("hooke", "hertz")


@dataclass(frozen=True)
class Contact:
    """Parameters of the Hooke–Silbert contact law for one contact class.

    kn : normal stiffness k_n (default 2000, review §2a).
    kt : tangential stiffness k_t (default None → 2/7 k_n, LAMMPS's default — a choice).
    restitution : normal restitution e in (0, 1] (default 0.8); γ_n is derived from it per
        contact so a binary collision has exactly this e (a choice; see docs/model.md §1).
    gamma_t : tangential damping γ_t (default 0, review §2a).
    mu : Coulomb friction coefficient μ (default 0.2). μ = 0 removes the tangential history.
    law : "hooke" (default: Hooke–Silbert, LAMMPS ``gran/hooke/history``) or "hertz"
        (Hertz–Mindlin, LAMMPS ``gran/hertz/history``: every term scaled by sqrt(δ R*),
        R* = R_i R_j/(R_i + R_j), and γ_n one per class). A system has one law: give every
        class the same.
    v_ref : Hertz only: the impact speed (d per unit time, default 1) at which a binary
        collision has restitution e and the contact time the time-step checks use; a Hertzian
        e falls slowly with the speed (∝ v^(1/5) in its damping) and t_c goes as v^(−1/5).
    """

    kn: float = 2000.0
    kt: float | None = None
    restitution: float = 0.8
    gamma_t: float = 0.0
    mu: float = 0.2
    law: str = "hooke"
    v_ref: float = 1.0

    def to_dict(self) -> dict[str, float | str]:
        d = asdict(self)
        if d["kt"] is None:
            d["kt"] = 2.0 / 7.0 * self.kn
        return d


def gamma_n(kn: float, meff: float, restitution: float) -> float:
    """γ_n (1/time, per unit mass) giving restitution e at stiffness k_n and effective mass m_eff:
    −2 ln e · ω₀ / sqrt(π² + ln² e), ω₀ = sqrt(k_n/m_eff).

    Every closed form here takes (kn, meff, <e or γ_n>) in this order.

    Example::

        >>> round(gamma_n(2000.0, 0.5, 0.8), 4)
        8.9619
    """
    if not 0 < restitution <= 1:
        from granfault.errors import InvalidParameterError
        raise InvalidParameterError(f"invalid parameter `restitution`: must lie in (0, 1], got {restitution}")
    lg = math.log(restitution)
    return -2.0 * lg * math.sqrt(kn / meff) / math.sqrt(math.pi**2 + lg * lg)


def contact_time(kn: float, meff: float, restitution: float) -> float:
    """Contact duration t_c = π / sqrt(k_n/m_eff − γ_n²/4) (time units) with γ_n of :func:`gamma_n`."""
    g = gamma_n(kn, meff, restitution)
    return math.pi / math.sqrt(kn / meff - 0.25 * g * g)


def restitution_for(kn: float, meff: float, gamma: float) -> float:
    """The restitution a fixed γ_n (``gamma``, 1/time per unit mass) gives at stiffness k_n and
    effective mass m_eff."""
    wd = math.sqrt(kn / meff - 0.25 * gamma * gamma)
    return math.exp(-gamma * math.pi / wd / 2.0)


def hertz_confined_speed(kn: float, pressure: float, *, reff: float = 0.25, meff: float = 0.5) -> float:
    """The impact speed scale of a Hertzian contact confined by a pressure P0 (the ``v_ref`` a
    confined scene uses): the speed whose head-on collision reaches the static overlap
    δ0 = (P0 d²/(k_n sqrt(R*)))^(2/3) of a contact carrying P0 d², i.e.
    v = sqrt(4 k_n sqrt(R*) δ0^(5/2)/(5 m_eff)) from ½ m_eff v² = (2/5) k_n sqrt(R*) δ0^(5/2).
    Defaults: two grains of diameter 1 and mass 1 (R* = 1/4, m_eff = 1/2).

    Example::

        >>> round(hertz_confined_speed(2000.0, 1.0), 4)
        0.1265
    """
    delta0 = (pressure / (kn * math.sqrt(reff))) ** (2.0 / 3.0)
    return math.sqrt(4.0 * kn * math.sqrt(reff) * delta0**2.5 / (5.0 * meff))


def _t_star(kn: float, meff: float, reff: float, v: float) -> float:
    return (meff / (kn * math.sqrt(reff * v))) ** 0.4


def hertz_gamma_n(kn: float, meff: float, reff: float, restitution: float, v_ref: float) -> float:
    """γ_n (per unit mass, LAMMPS's ``gamman`` of ``gran/hertz/history``) giving a pair of
    effective mass ``meff`` and effective radius ``reff`` = R_i R_j/(R_i + R_j) the restitution
    e at the impact speed ``v_ref``: ζ(e)/(t* sqrt(R* v t*)), t* = (m/(k_n sqrt(R* v)))^(2/5)
    (docs/model.md §1; the engine's ``contact::hertz::gamma_n``, same numbers)."""
    from granfault import _core

    ts = _t_star(kn, meff, reff, v_ref)
    return _core.hertz_zeta(restitution) / (ts * math.sqrt(reff * v_ref * ts))


def hertz_restitution(kn: float, meff: float, reff: float, gamma: float, v: float) -> float:
    """The restitution of a Hertzian pair with a fixed γ_n (``gamma``, per unit mass) hitting at
    speed ``v``: e(ζ) with ζ = γ_n t* sqrt(R* v t*) (it falls slowly as v grows)."""
    from granfault import _core

    ts = _t_star(kn, meff, reff, v)
    return float(_core.hertz_collision(gamma * ts * math.sqrt(reff * v * ts))["restitution"])


def hertz_contact_time(kn: float, meff: float, reff: float, restitution: float, v_ref: float) -> float:
    """The contact time of that pair's collision at ``v_ref`` (t* times the dimensionless duration)."""
    from granfault import _core

    return float(_core.hertz_collision(_core.hertz_zeta(restitution))["duration"]) * _t_star(kn, meff, reff, v_ref)
