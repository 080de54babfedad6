"""Motion laws of a rigid body's degrees of freedom: :class:`Fixed`, :class:`Vibration`,
:class:`Free` (optionally with a :class:`Spring` drive).

Each law is a frozen dataclass; ``to_dict`` gives the form the engine takes. Units: lengths in
d, times in sqrt(m/k_d), forces in k_d·d.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["Fixed", "Free", "Law", "Pulse", "Spring", "Vibration", "law_from_dict"]


@dataclass(frozen=True)
class Fixed:
    """The degree of freedom does not move."""

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "fixed"}


@dataclass(frozen=True)
class Vibration:
    """Prescribed motion q(t) = base + velocity·t + amplitude·sin(2π·frequency·t + phase).

    amplitude : A ≥ 0 (units of d); frequency : f ≥ 0 (cycles per unit time, not angular);
    base : None → the body's initial coordinate; velocity : constant drift (default 0).
    """

    amplitude: float = 0.0
    frequency: float = 0.0
    base: float | None = None
    phase: float = 0.0
    velocity: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "prescribed", **asdict(self)}


@dataclass(frozen=True)
class Spring:
    """Drive spring F = k (anchor + velocity·(t − t_ref) − q).

    k : stiffness (default 1 = k_d); velocity : speed of the far end (default 0);
    anchor : None → the body's initial coordinate; t_ref : default 0.
    """

    k: float = 1.0
    velocity: float = 0.0
    anchor: float | None = None
    t_ref: float = 0.0


@dataclass(frozen=True)
class Pulse:
    """A force pulse of ``amplitude`` (force units) from ``t_start`` for ``duration`` (time
    units): a raised cosine ``amplitude (1 - cos ω (t - t_start)) / 2`` of angular frequency
    ``omega``, or a square pulse for None (default)."""

    amplitude: float
    t_start: float
    duration: float
    omega: float | None = None


@dataclass(frozen=True)
class Free:
    """The degree of freedom moves under the contact forces plus an applied force.

    force : constant applied force (or torque for ``rotation``), default 0.
    spring : optional :class:`Spring` drive.
    pulses : force pulses added on top (:class:`Pulse`, default none; see ``System.add_pulse``).
    """

    force: float = 0.0
    spring: Spring | None = None
    pulses: tuple[Pulse, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        spring = None if self.spring is None else asdict(self.spring)
        return {"kind": "free", "constant": float(self.force), "spring": spring,
                "pulses": [asdict(p) for p in self.pulses]}


#: Any law a degree of freedom can follow.
Law = Fixed | Vibration | Free


def law_from_dict(d: dict[str, Any]) -> Law:
    """The law object of the engine's dict form (``kind`` fixed, prescribed or free), exact:
    ``System.set_law(b, axis, law_from_dict(d))`` reinstates the same law."""
    kind = d["kind"]
    if kind == "fixed":
        return Fixed()
    if kind == "prescribed":
        return Vibration(amplitude=d["amplitude"], frequency=d["frequency"], base=d["base"], phase=d["phase"],
                         velocity=d["velocity"])
    if kind == "free":
        s = d.get("spring")
        spring = None if s is None else Spring(k=s["k"], velocity=s["velocity"], anchor=s["anchor"], t_ref=s["t_ref"])
        pulses = tuple(Pulse(amplitude=q["amplitude"], t_start=q["t_start"], duration=q["duration"], omega=q["omega"])
                       for q in d.get("pulses") or ())
        return Free(force=d["constant"], spring=spring, pulses=pulses)
    from granfault.errors import InvalidParameterError

    raise InvalidParameterError(f"invalid parameter `kind`: {kind!r}; the engine knows fixed, prescribed and free")
