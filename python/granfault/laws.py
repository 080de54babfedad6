"""Motion laws of a rigid body's degrees of freedom: :class:`Fixed`, :class:`Vibration`,
:class:`Free` (optionally with a :class:`Spring` drive).

Each law is a frozen dataclass; ``to_dict`` gives the form the engine takes. Units: lengths in
d, times in sqrt(m/k_d), forces in k_d·d.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["Fixed", "Free", "Law", "Spring", "Vibration"]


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
class Free:
    """The degree of freedom moves under the contact forces plus an applied force.

    force : constant applied force (or torque for ``rotation``), default 0.
    spring : optional :class:`Spring` drive.
    """

    force: float = 0.0
    spring: Spring | None = None

    def to_dict(self) -> dict[str, Any]:
        spring = None if self.spring is None else asdict(self.spring)
        return {"kind": "free", "constant": float(self.force), "spring": spring, "pulses": []}


#: Any law a degree of freedom can follow.
Law = Fixed | Vibration | Free
