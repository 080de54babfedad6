"""What a :class:`~granfault.system.System` reports about itself, as frozen dataclasses.

:class:`BodyState` (:meth:`System.body`), :class:`ContactStats` (:meth:`System.stats`),
:class:`EnergyBooks` (:meth:`System.energy_books`) and :class:`ContactScale`
(:meth:`System.contact_scales`). Each has ``from_dict`` (the engine's form) and
:func:`dataclasses.asdict` gives a JSON-friendly dict back. Units: lengths in d, times in
sqrt(m/k_d), masses in m, forces in m d/time².
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

__all__ = ["BodyState", "ContactScale", "ContactStats", "EnergyBooks"]

Vec3 = tuple[float, float, float]


def _vec(v: Any) -> Vec3:
    x, y, z = (float(c) for c in v)
    return (x, y, z)


@dataclass(frozen=True)
class BodyState:
    """State of one rigid body at the current step.

    pos, vel : centre-of-mass position (d) and velocity (d/time).
    angle, omega : rotation about z (rad) and its rate (rad/time).
    mass, inertia_z : total mass (m) and moment of inertia about z (m d²).
    n_spheres, first_sphere : how many spheres the body has and the index of its first one.
    contact_force, contact_torque_z : what the contacts exert at the last force evaluation.
    external_force : the applied force (laws' constants, springs, pulses) now.
    contact : the body's own contact class (kn, kt, restitution, gamma_t, mu) or None (the
        system's grain_body).
    """

    pos: Vec3
    vel: Vec3
    angle: float
    omega: float
    mass: float
    inertia_z: float
    n_spheres: int
    first_sphere: int
    contact_force: Vec3
    contact_torque_z: float
    external_force: Vec3
    contact: dict[str, float] | None = None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> BodyState:
        """From the engine's dict (``_core.Simulation.body``)."""
        return cls(pos=_vec(d["pos"]), vel=_vec(d["vel"]), angle=float(d["angle"]), omega=float(d["omega"]),
                   mass=float(d["mass"]), inertia_z=float(d["inertia_z"]), n_spheres=int(d["n_spheres"]),
                   first_sphere=int(d["first_sphere"]), contact_force=_vec(d["contact_force"]),
                   contact_torque_z=float(d["contact_torque_z"]), external_force=_vec(d["external_force"]),
                   contact=None if d.get("contact") is None else dict(d["contact"]))


@dataclass(frozen=True)
class ContactStats:
    """Contacts at the last force evaluation: grain–grain and grain–body pairs touching, how
    many slide (|F_t| at μ|F_n|), and the largest overlap (fraction of a diameter)."""

    contacts_gg: int
    contacts_gb: int
    sliding: int
    max_overlap: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ContactStats:
        """From the engine's dict (``_core.Simulation.stats``)."""
        return cls(contacts_gg=int(d["contacts_gg"]), contacts_gb=int(d["contacts_gb"]), sliding=int(d["sliding"]),
                   max_overlap=float(d["max_overlap"]))


@dataclass(frozen=True)
class EnergyBooks:
    """The energy balance: ``energy`` (kinetic + elastic + gravitational), ``work_in`` (by applied
    forces and prescribed motions), ``dissipated``, ``residual`` = E − E(0) − W + D and ``scale``
    = max(|W|, D, |E(0)|). The residual is first order in dt; NaN unless ``track_energy``."""

    energy: float
    work_in: float
    dissipated: float
    residual: float
    scale: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EnergyBooks:
        """From the engine's dict (``_core.Simulation.energy_books``)."""
        return cls(**{f.name: float(d[f.name]) for f in fields(cls)})


@dataclass(frozen=True)
class ContactScale:
    """Time scales of one contact class (``class``: grain_grain, grain_body ...): effective mass
    ``meff``, contact duration ``t_c``, undamped ``t_0`` = π sqrt(m_eff/k_n), damping ``gamma_n``
    (per unit mass) and ``steps_per_contact`` = t_0/dt. For a Hertzian class all are at its
    impact speed ``v_ref``: t_0 from the spring linearised at the largest overlap δ_max, and
    ``gamma_n`` the dashpot's rate there, γ_n sqrt(R* δ_max)."""

    contact_class: str
    meff: float
    t_c: float
    t_0: float
    gamma_n: float
    steps_per_contact: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ContactScale:
        """From the engine's dict (``_core.Simulation.contact_scales``; its ``class`` key is
        ``contact_class`` here)."""
        return cls(contact_class=str(d["class"]), meff=float(d["meff"]), t_c=float(d["t_c"]), t_0=float(d["t_0"]),
                   gamma_n=float(d["gamma_n"]), steps_per_contact=float(d["steps_per_contact"]))
