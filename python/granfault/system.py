"""Systems of grains and rigid bodies: the general entry point to the engine.

A :class:`System` holds grains (spheres that move freely) and rigid :class:`Body` objects
(glued spheres: plates, probes), in a box periodic along x and y. Units: grain mass m = 1,
diameter d = 1, time sqrt(m/k_d) = 1.

Example
-------
Two grains colliding head on::

    >>> import numpy as np, granfault as gf
    >>> sim = gf.System(np.array([[5, 5, 5.0], [5, 5, 6.2]]), lx=10, ly=10,
    ...                 velocities=np.array([[0, 0, 1.0], [0, 0, -1.0]]))
    >>> sim.run(until=1.0)           # absolute time: whole steps until t >= 1.0
    >>> round(abs(sim.velocities()[0, 2]), 2)   # restitution ~0.8 at 10 steps per contact
    0.83
"""

from __future__ import annotations

import abc
import copy
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import polars as pl

from granfault import _core, checks, guard
from granfault.contact import Contact
from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.laws import Fixed, Free, Law, Vibration, law_from_dict
from granfault.state import BodyState, ContactScale, ContactStats, EnergyBooks

__all__ = ["AXES", "SCHEMES", "Axis", "Body", "CoarseTimeStepWarning", "Scene", "System", "run_many"]

#: The integration schemes (see :class:`System`).
SCHEMES = ("verlet", "onset")

#: The degrees of freedom of a body (translations and the rotation about z).
AXES = ("x", "y", "z", "rotation")
Axis = Literal["x", "y", "z", "rotation"]
S = TypeVar("S", bound="System")
SceneT = TypeVar("SceneT", bound="Scene")


class CoarseTimeStepWarning(UserWarning):
    """dt resolves a contact with fewer than ~10 steps: results are accurate to a few percent."""


@dataclass
class Body:
    """A rigid body of glued spheres.

    positions : (n, 3) sphere centres in world coordinates.
    radii : sphere radius, scalar or (n,) (default 0.5).
    mass : total mass (default None → the sum of sphere masses at grain density, m = 1 per d = 1 sphere).
    inertia_z : moment of inertia about z (default None → point masses; only used if the rotation is free).
    x, y, z, rotation : the law of each degree of freedom (default :class:`Fixed`). The rotation is
        about the z axis through the centroid (e.g. a vane).
    contact : the body's own grain–body contact class (:class:`~granfault.contact.Contact`;
        default None: the system's ``grain_body``), e.g. a probe with another restitution than
        the plates. Its k_n enters the time-step checks.
    """

    positions: np.ndarray
    radii: float | np.ndarray = 0.5
    mass: float | None = None
    inertia_z: float | None = None
    x: Law = field(default_factory=Fixed)
    y: Law = field(default_factory=Fixed)
    z: Law = field(default_factory=Fixed)
    rotation: Law = field(default_factory=Fixed)
    contact: Contact | None = None

    def to_dict(self, index: int) -> dict[str, Any]:
        pos = np.asarray(self.positions, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) == 0:
            raise InvalidTypeError(f"invalid argument `bodies[{index}].positions`: expected shape (n, 3) with n >= 1")
        centroid = pos.mean(axis=0)
        if self.contact is not None and not isinstance(self.contact, Contact):
            raise InvalidTypeError(f"invalid argument `bodies[{index}].contact`: expected a Contact or None")
        d: dict[str, Any] = {"positions": pos, "radii": self.radii, "mass": self.mass, "inertia_z": self.inertia_z,
                             "contact": None if self.contact is None else self.contact.to_dict()}
        for k, ax in enumerate(AXES):
            law = getattr(self, ax)
            if not isinstance(law, (Fixed, Vibration, Free)):
                raise InvalidTypeError(
                    f"invalid argument `bodies[{index}].{ax}`: expected Fixed(), Vibration(...) or Free(...)")
            spec = law.to_dict()
            start = 0.0 if ax == "rotation" else float(centroid[k])
            if spec["kind"] == "prescribed" and spec["base"] is None:
                spec["base"] = start
            if spec["kind"] == "free" and spec["spring"] is not None and spec["spring"]["anchor"] is None:
                spec["spring"]["anchor"] = start
            d[ax] = spec
        return d


def _as_float_array(value: Any, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidTypeError(f"invalid argument `{name}`: expected numbers") from None


class System:
    """A system of grains and rigid bodies (see the module docstring for an example).

    Parameters
    ----------
    positions : (n, 3) array of grain centres (units of d); x and y are wrapped into the box.
    lx, ly : periodic box lengths along x and y (required).
    radius : grain radius, scalar or (n,) (default 0.5, i.e. d = 1).
    mass : grain mass, scalar or (n,) (default None → 8 r³, i.e. m = 1 for d = 1).
    velocities, omegas : (n, 3) initial velocities and angular velocities (default 0).
    bodies : sequence of :class:`Body` (stored after the grains, in this order).
    grain_grain : :class:`Contact` between grains (default review values).
    grain_body : :class:`Contact` between a grain and a body sphere (default: same as grain_grain).
    gravity : g ≥ 0 along −z, or a 3-vector (default 0: the fault has no gravity).
    dt : time step; None (default) picks a tenth of the shortest contact (π sqrt(m_eff/k_n)).
    skin : Verlet-list skin (default 0.15 d — a choice of speed; results do not depend on it).
    rotation : integrate grain spins (default True; irrelevant without friction).
    z_bounds : (z_min, z_max) grains must stay within, else the run stops (default: unbounded).
    z_relative_to : (a, b) body indices: the bounds then move with the bodies, as
        [z_a + z_min, z_b + z_max] with z_a, z_b the bodies' reference heights (default None).
    max_overlap : stop when an overlap exceeds this fraction of a diameter (default 0.2).
    track_energy : keep the energy books every step (work in, dissipation) so that
        :meth:`energy_books` gives the balance residual, the run's error indicator (default False).
    min_contact_steps : refuse dt resolving a contact with fewer steps (default 5).
    damping : viscous damping rate η of the grains (1/time, default 0): each grain feels −m η v,
        v its lab-frame velocity (Capozza et al.'s bath, review §3b). Bodies are not damped.
    seed : integer recorded with the system (scene builders draw from it).
    scheme : integration scheme, ``"verlet"`` (default: velocity Verlet, the dashpot at the
        half-step velocity, as LAMMPS) or ``"onset"`` (the same, with the impulse of the linear
        law's spring and dashpot integrated from the onset and to the end of each contact in the
        step where it begins or ends; Hooke law only; see docs/accuracy.md). Snapshots keep it.
    threads : worker threads (default 1; at most the cores are used, the threads spin between the
        sections of a step, so give each run its own cores); results are bitwise identical for
        any count.
    """

    def __init__(self, positions, *, lx: float, ly: float, radius=0.5, mass=None, velocities=None,
                 omegas=None, bodies: Sequence[Body] = (), grain_grain: Contact = Contact(),
                 grain_body: Contact | None = None, gravity: float | Sequence[float] = 0.0,
                 dt: float | None = None, skin: float = 0.15, rotation: bool = True,
                 z_bounds: tuple[float, float] | None = None, max_overlap: float = 0.2,
                 z_relative_to: tuple[int, int] | None = None, track_energy: bool = False,
                 min_contact_steps: float = 5.0, damping: float = 0.0, seed: int = 0, threads: int = 1,
                 scheme: str = "verlet"):
        pos = _as_float_array(positions, "positions")
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise InvalidTypeError(f"invalid argument `positions`: expected shape (n, 3), got {pos.shape}")
        checks.finite_array("positions", pos)
        n = len(pos)
        radii = (np.broadcast_to(_as_float_array(radius, "radius"), (n,)).copy() if np.ndim(radius) == 0
                 else _as_float_array(radius, "radius"))
        checks.finite_array("radius", radii)
        masses = 8.0 * radii**3 if mass is None else (
            np.full(n, float(mass)) if np.ndim(mass) == 0 else _as_float_array(mass, "mass"))
        checks.finite_array("mass", masses)
        for name, arr in (("velocities", velocities), ("omegas", omegas)):
            if arr is not None:
                checks.finite_array(name, _as_float_array(arr, name))
        if isinstance(gravity, (int, float)):
            if gravity < 0 or not np.isfinite(gravity):
                raise InvalidParameterError(
                    f"invalid parameter `gravity`: g must be >= 0 (it points along -z), got {gravity}")
            gvec = [0.0, 0.0, -float(gravity)]
        else:
            gvec = list(_as_float_array(gravity, "gravity"))
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidParameterError(f"invalid parameter `seed`: expected an integer >= 0, got {seed!r}")
        if not isinstance(threads, (int, np.integer)) or threads < 1:
            raise InvalidParameterError(f"invalid parameter `threads`: expected an integer >= 1, got {threads!r}")
        zmin, zmax = (-np.inf, np.inf) if z_bounds is None else map(float, z_bounds)
        if z_bounds is not None and n:
            lo, hi = zmin, zmax
            if z_relative_to is not None:  # the bounds move with the bodies' reference heights (centroids)
                a, b = (checks.index("z_relative_to", k, len(bodies), "body", "bodies") for k in z_relative_to)
                lo += float(np.asarray(bodies[a].positions, dtype=float)[:, 2].mean())
                hi += float(np.asarray(bodies[b].positions, dtype=float)[:, 2].mean())
            out = np.flatnonzero((pos[:, 2] < lo) | (pos[:, 2] > hi))
            if out.size:
                k = int(out[0])
                raise InvalidParameterError(
                    f"invalid parameter `positions`: grain {k} starts at z = {pos[k, 2]:.6g}, outside z_bounds "
                    f"[{lo:.6g}, {hi:.6g}] ({out.size} grains outside); move the grains in or widen z_bounds")
        config = {
            "lx": float(lx), "ly": float(ly), "gravity": gvec,
            "grain_grain": grain_grain.to_dict(),
            "grain_body": (grain_body or grain_grain).to_dict(),
            "dt": dt, "skin": skin, "rotation": bool(rotation), "z_min": zmin, "z_max": zmax,
            "z_relative_to": z_relative_to, "max_overlap": max_overlap, "track_energy": bool(track_energy),
            "min_contact_steps": min_contact_steps, "damping": float(damping), "seed": int(seed),
            "scheme": scheme,
        }
        bodies_d = [b.to_dict(k) for k, b in enumerate(bodies)]
        self._sim = _core.Simulation.build(config, pos, radii, masses, velocities=velocities, omegas=omegas,
                                           bodies=bodies_d, threads=int(threads))
        for msg in self._sim.dt_warnings():
            warnings.warn(msg, CoarseTimeStepWarning, stacklevel=2)

    # -- construction from the native handle -------------------------------------------
    @classmethod
    def _wrap(cls: type[S], sim: _core.Simulation) -> S:
        obj = cls.__new__(cls)
        obj._sim = sim
        return obj

    # -- running ------------------------------------------------------------------------
    def run(self, *, until: float) -> int:
        """Advance to the absolute time ``until`` in whole steps (stops at the first t ≥ until).

        Example: at t = 0 with dt = 5e-3, ``run(until=1.0)`` takes 200 steps; calling it again
        takes none. Returns the number of steps taken. Releases the GIL; Ctrl-C stops it
        cleanly between chunks with the state valid (raises :class:`granfault.Interrupted`).
        With energy books, the energy guard checks them every 100 steps (:mod:`granfault.guard`).
        """
        until = checks.number("until", until, fix="an absolute time")
        limit = self.energy_guard
        if limit is None or not self._sim.config()["track_energy"]:
            return self._sim.run(until)
        n = guard.steps_until(self._sim.time, self._sim.dt, until)
        self._guarded_steps(n, limit)
        return n

    def steps(self, n: int) -> None:
        """Advance exactly ``n`` time steps (with the energy guard, as :meth:`run`)."""
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise InvalidParameterError(f"invalid parameter `n`: expected an integer >= 0, got {n!r}")
        limit = self.energy_guard
        if limit is None or not self._sim.config()["track_energy"]:
            self._sim.steps(int(n))
        else:
            self._guarded_steps(int(n), limit)

    #: Bound of the energy guard on |residual| / energy scale (None: off); see :mod:`granfault.guard`.
    energy_guard: float | None = guard.ENERGY_RESIDUAL_LIMIT

    def _guarded_steps(self, n: int, limit: float) -> None:
        left = n
        while left > 0:
            k = min(left, guard.CHECK_EVERY)
            self._sim.steps(k)
            left -= k
            guard.check_energy(self, limit)

    # -- properties ---------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (units of sqrt(m/k_d))."""
        return self._sim.time

    @property
    def step(self) -> int:
        """Steps taken since the system was built."""
        return self._sim.step

    @property
    def dt(self) -> float:
        """Time step; assigning checks it against the contact-time limit."""
        return self._sim.dt

    @dt.setter
    def dt(self, value: float) -> None:
        self._sim.dt = value

    @property
    def scheme(self) -> str:
        """Integration scheme (``"verlet"`` or ``"onset"``); assigning switches it from the next
        step on (the state holds nothing scheme-specific: the forces of the current step stay
        those the old scheme computed)."""
        return self._sim.scheme

    @scheme.setter
    def scheme(self, value: str) -> None:
        self._sim.scheme = value

    @property
    def n_particles(self) -> int:
        """Number of grains (free spheres)."""
        return self._sim.n_grains

    @property
    def n_spheres(self) -> int:
        """Grains plus body spheres."""
        return self._sim.n_spheres

    @property
    def n_bodies(self) -> int:
        return self._sim.n_bodies

    @property
    def threads(self) -> int:
        """Worker threads; results do not depend on it."""
        return self._sim.threads

    @threads.setter
    def threads(self, n: int) -> None:
        self._sim.threads = n

    @property
    def instruction_set(self) -> dict[str, Any]:
        """The force pass's instruction set: ``isa`` (``base``, ``avx2``), ``how`` it was
        chosen (``measured``: the fastest on this system over the first 400 steps, timed
        in alternating blocks; ``measuring``: that trial is still running; ``forced``: by
        :meth:`use_instruction_set` or the environment variable ``GRANFAULT_ISA``; ``only``:
        the CPU runs one) and ``trial_ns_per_particle_step`` (each candidate's fastest trial
        block). Results never depend on it: every version gives the same bits."""
        return self._sim.instruction_set()

    def use_instruction_set(self, name: str) -> None:
        """Run the force pass with ``name`` (one of :func:`granfault.instruction_sets`) from now
        on, or with ``"auto"`` measure again on the next steps. Changes no result."""
        self._sim.set_instruction_set(name)

    @property
    def has_history(self) -> bool:
        """Whether tangential springs exist (False for a frictionless system: none allocated)."""
        return self._sim.has_history

    @property
    def config(self) -> dict[str, Any]:
        """The configuration (box, contact laws, dt, guards, seed) as a dict."""
        return self._sim.config()

    # -- arrays ---------------------------------------------------------------------------
    def positions(self, *, grains_only: bool = True, unwrapped: bool = False) -> np.ndarray:
        """(n, 3) positions; ``unwrapped=True`` adds the periodic images (grains only)."""
        if unwrapped:
            return self._sim.unwrapped_positions()
        return self._sim.positions(grains_only)

    def velocities(self, *, grains_only: bool = True) -> np.ndarray:
        return self._sim.velocities(grains_only)

    def omegas(self, *, grains_only: bool = True) -> np.ndarray:
        return self._sim.omegas(grains_only)

    def forces(self, *, grains_only: bool = True) -> np.ndarray:
        """Total force on each sphere at the last evaluation (contacts + gravity)."""
        return self._sim.forces(grains_only)

    def torques(self, *, grains_only: bool = True) -> np.ndarray:
        return self._sim.torques(grains_only)

    def radii(self, *, grains_only: bool = True) -> np.ndarray:
        return self._sim.radii(grains_only)

    def masses(self, *, grains_only: bool = True) -> np.ndarray:
        return self._sim.masses(grains_only)

    def sphere_bodies(self) -> np.ndarray:
        """Body index of each sphere (−1 for grains), as int64."""
        return self._sim.sphere_bodies().astype(np.int64)

    def contacts(self) -> pl.DataFrame:
        """Touching pairs, one row each: ``i``, ``j`` (Int64 sphere indices, i < j), ``overlap``
        (d) and the force on i, ``fx``, ``fy``, ``fz``."""
        c = self._sim.contacts()
        f = c["force"].reshape(-1, 3)
        return pl.DataFrame({"i": c["i"].astype(np.int64), "j": c["j"].astype(np.int64), "overlap": c["overlap"],
                             "fx": f[:, 0], "fy": f[:, 1], "fz": f[:, 2]})

    def set_velocities(self, velocities, *, omegas=None) -> None:
        """Overwrite grain velocities (and spins), e.g. to quench a packing; entries must be finite."""
        checks.finite_array("velocities", _as_float_array(velocities, "velocities"))
        if omegas is not None:
            checks.finite_array("omegas", _as_float_array(omegas, "omegas"))
        self._sim.set_velocities(velocities, omegas)

    # -- energies and stats -------------------------------------------------------------
    def kinetic_energy(self) -> float:
        """Σ ½ m v² over grains."""
        return self._sim.kinetic_energy()

    def rotational_energy(self) -> float:
        """Σ ½ I ω² over grains (solid spheres, I = m d²/10)."""
        return self._sim.rotational_energy()

    def elastic_energy(self) -> float:
        """Σ ½ k_n δ² + ½ k_t |ξ|² over touching pairs."""
        return self._sim.elastic_energy()

    def energy_books(self) -> EnergyBooks:
        """The energy balance (:class:`~granfault.state.EnergyBooks`: energy, work_in, dissipated,
        residual, scale); the residual is NaN unless ``track_energy``."""
        return EnergyBooks.from_dict(self._sim.energy_books())

    def momentum(self) -> np.ndarray:
        return np.array(self._sim.momentum())

    def angular_momentum(self) -> np.ndarray:
        return np.array(self._sim.angular_momentum())

    def stats(self) -> ContactStats:
        """Contacts at the last force evaluation (:class:`~granfault.state.ContactStats`:
        contacts_gg, contacts_gb, sliding, max_overlap)."""
        return ContactStats.from_dict(self._sim.stats())

    def contact_scales(self) -> list[ContactScale]:
        """Per contact class (:class:`~granfault.state.ContactScale`): m_eff, t_c,
        t_0 = π sqrt(m_eff/k_n), γ_n and steps per contact."""
        return [ContactScale.from_dict(d) for d in self._sim.contact_scales()]

    def dt_warnings(self) -> list[str]:
        """Warnings when dt resolves a contact with fewer than 10 steps."""
        return self._sim.dt_warnings()

    # -- bodies -------------------------------------------------------------------------
    def _body_axis(self, b: Any, axis: Any = "x") -> tuple[int, Axis]:
        """``b`` checked as a body index and ``axis`` as one of :data:`AXES`."""
        b = checks.index("b", b, self.n_bodies, "body", "bodies")
        if axis not in AXES:
            raise InvalidParameterError(f"invalid parameter `axis`: expected one of {list(AXES)}, got {axis!r}")
        return b, axis

    def body(self, b: int) -> BodyState:
        """State of body ``b`` (:class:`~granfault.state.BodyState`: pos, vel, angle, omega, mass,
        contact_force, external_force ...)."""
        b, _ = self._body_axis(b)
        return BodyState.from_dict(self._sim.body(b))

    def law(self, b: int, axis: Axis) -> Law:
        """The law moving ``axis`` (x, y, z, rotation) of body ``b``: a :class:`~granfault.laws.Fixed`,
        :class:`~granfault.laws.Vibration` or :class:`~granfault.laws.Free` with every field set
        (base, spring anchor and t_ref, pulses), so ``set_law(b, axis, law(b, axis))`` changes nothing."""
        b, axis = self._body_axis(b, axis)
        return law_from_dict(self._sim.law(b, axis))

    def set_law(self, b: int, axis: Axis, law: Law) -> None:
        """Replace a law from the current time on (a :class:`~granfault.laws.Fixed`,
        :class:`~granfault.laws.Vibration` or :class:`~granfault.laws.Free`). A vibration's
        ``base`` of None is the coordinate now; a spring's ``anchor`` of None is the coordinate
        now, with ``t_ref`` = now."""
        if not isinstance(law, (Fixed, Vibration, Free)):
            raise InvalidTypeError(
                f"invalid argument `law`: expected Fixed(), Vibration(...) or Free(...), got {law!r}")
        b, axis = self._body_axis(b, axis)
        spec = law.to_dict()
        state = self.body(b)
        here = state.angle if axis == "rotation" else state.pos["xyz".index(axis)]
        if spec["kind"] == "prescribed" and spec["base"] is None:
            spec["base"] = here
        if spec["kind"] == "free" and spec["spring"] is not None and spec["spring"]["anchor"] is None:
            spec["spring"]["anchor"] = here
            spec["spring"]["t_ref"] = self.time
        self._sim.set_law(b, axis, spec)

    def add_pulse(self, b: int, axis: Axis, amplitude: float, *, t_start: float, duration: float,
                  omega: float | None = None) -> None:
        """Add a force pulse to the free ``axis`` of body ``b``: ``amplitude`` (force units)
        from ``t_start`` for ``duration`` (time units), a raised cosine
        ``amplitude (1 - cos ω (t - t_start)) / 2`` of angular frequency ``omega``, or a square
        pulse for None. Raises :class:`InvalidParameterError` if the axis is not free."""
        b, axis = self._body_axis(b, axis)  # the engine checks the pulse's numbers
        self._sim.add_pulse(b, axis, float(amplitude), float(t_start), float(duration),
                            None if omega is None else float(omega))

    def set_spring_velocity(self, b: int, axis: Axis, velocity: float) -> None:
        """Change the drive velocity (length/time) of the spring on ``axis`` of body ``b`` from
        now on; the spring's far end continues from where it is now."""
        b, axis = self._body_axis(b, axis)
        self._sim.set_spring_velocity(b, axis, float(velocity))

    # -- recording ----------------------------------------------------------------------
    def record(self, names: Sequence[str] | None, *, every: int = 1) -> None:
        """Sample scalar quantities every ``every`` steps (None stops recording).

        Names: ``time``, ``step``, ``body<b>.<x|y|z>``, ``body<b>.v<x|y|z>``, ``body<b>.f<x|y|z>``
        (contact force), ``body<b>.ext_<x|y|z>`` (applied), ``body<b>.spring_<x|y|z>``,
        ``body<b>.angle``, ``body<b>.omega``, ``ke_trans``, ``ke_rot``, ``contacts_gg``,
        ``contacts_gb``, ``sliding``, ``max_overlap``, ``elastic``, ``builds``; with
        ``track_energy``: ``energy``, ``work_in``, ``dissipated``, ``energy_residual``.
        """
        every = checks.integer("every", every, ge=1)
        if names is not None and (isinstance(names, str) or not all(isinstance(x, str) for x in names)):
            raise InvalidTypeError(f"invalid parameter `names`: expected a list of quantity names, got {names!r}")
        self._sim.set_recorder(every, None if names is None else list(names))
        self._recorder = None if names is None else (every, list(names))

    def recorded(self, *, clear: bool = False) -> pl.DataFrame:
        """What the recorder holds, one Float64 column per recorded name, one row per sample;
        ``clear=True`` empties the recorder. Samples carried over by pickling come first."""
        now = pl.DataFrame(self._sim.recorded(clear))
        held = self.__dict__.get("_held")
        if held is None:
            return now
        if clear:
            del self.__dict__["_held"]
        return pl.concat([held, now]) if now.height else held

    def _restart_recorder(self) -> None:
        """Set the engine's recorder again from the settings kept on the Python side (after a restore)."""
        rec = self.__dict__.get("_recorder")
        if rec is not None:
            self._sim.set_recorder(int(rec[0]), list(rec[1]))

    # -- copies and files ---------------------------------------------------------------
    def clone(self: S) -> S:
        """An exact copy: unperturbed, it continues bit for bit like the original."""
        new = copy.copy(self)
        new._sim = self._sim.clone()
        return new

    def __copy__(self):
        obj = self.__class__.__new__(self.__class__)
        obj.__dict__.update(self.__dict__)
        return obj

    def to_bytes(self) -> bytes:
        """The full state (contact history included) as versioned, checksummed bytes.

        Only the engine's state: the recorder's settings and samples are not kept (pickling keeps
        them; scenes keep their parameters and recorder settings, see :meth:`Scene.to_bytes`)."""
        return self._sim.to_bytes()

    @classmethod
    def from_bytes(cls: type[S], data: bytes, *, threads: int = 1) -> S:
        """Restore a state written by :meth:`to_bytes` (or a scene's :meth:`Scene.to_bytes`, whose
        engine state it takes); raises :class:`granfault.SnapshotError` for corrupted, truncated
        or foreign bytes. No recorder is set."""
        return cls._from_engine_bytes(data, threads)

    @classmethod
    def _from_engine_bytes(cls: type[S], data: bytes, threads: int) -> S:
        """An object of ``cls`` around the engine state of ``data`` (nothing else set)."""
        return cls._wrap(_core.Simulation.from_bytes(_split_envelope(bytes(data))[1], threads))

    def _file_bytes(self) -> bytes:
        return self.to_bytes()

    def save(self, path: str | os.PathLike) -> Path:
        """Write the object to ``path`` (atomically): :meth:`to_bytes` for a System (no recorder);
        a scene also keeps its recorded samples (see :meth:`Scene.to_bytes`)."""
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_bytes(self._file_bytes())
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls: type[S], path: str | os.PathLike, *, threads: int = 1) -> S:
        """Read what :meth:`save` wrote (see :meth:`from_bytes`)."""
        return cls.from_bytes(Path(path).read_bytes(), threads=threads)

    def __reduce__(self):
        return (_restore, (self.__class__, self._sim.to_bytes(), self._extra_state()))

    def _extra_state(self) -> dict[str, Any]:
        """Python-side attributes that pickling keeps, with the samples the recorder holds
        (scenes extend this)."""
        extra = {k: v for k, v in self.__dict__.items() if k != "_sim"}
        if self._sim.n_recorded():
            extra["_held"] = self.recorded(clear=False)
        return extra

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(grains={self.n_particles}, bodies={self.n_bodies}, "
                f"t={self.time:.6g}, step={self.step}, dt={self.dt:.4g})")


def _restore(cls, data: bytes, extra: dict[str, Any]):
    obj = cls._wrap(_core.Simulation.from_bytes(data, 1))
    obj.__dict__.update(extra)
    obj._restart_recorder()
    return obj


#: Start of a scene's bytes (:meth:`Scene.to_bytes`): a JSON header, then the engine snapshot.
ENVELOPE_MAGIC = b"GFSCENE1"


def _split_envelope(data: bytes) -> tuple[dict[str, Any] | None, bytes, bytes]:
    """(header, engine snapshot, recorded series as Arrow IPC) of a scene's bytes; (None, data, b"")
    for a bare engine snapshot."""
    import json

    from granfault.errors import SnapshotError

    if not data.startswith(ENVELOPE_MAGIC):
        return None, data, b""
    try:
        n = int.from_bytes(data[8:16], "little")
        header = json.loads(data[16:16 + n])
        core_len = int(header["core_bytes"])
        core = data[16 + n:16 + n + core_len]
        series = data[16 + n + core_len:]
        if len(core) != core_len or not isinstance(header["params"], dict):
            raise ValueError("truncated")
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise SnapshotError(f"corrupted scene snapshot: its header is damaged ({exc})") from None
    return header, core, series


def instruction_sets() -> list[str]:
    """The instruction sets this CPU runs the force pass with, narrowest first (``base``,
    ``avx2``). Each system measures which is fastest for it on its first steps
    (:attr:`System.instruction_set`); every one gives the same bits."""
    return _core.instruction_sets()


def run_many(systems: Sequence[System], *, until: float, threads: int = 1, chunk: float = 10.0) -> None:
    """Advance several systems (e.g. replicas) to the absolute time ``until`` in parallel.

    The GIL is released; each system's bits are exactly what ``system.run(until=until)`` would
    give, whatever ``threads``. Ctrl-C is checked every ``chunk`` time units.
    """
    if len({id(s._sim) for s in systems}) != len(systems):
        raise InvalidParameterError("invalid parameter `systems`: the same system appears twice")
    _core.run_many([s._sim for s in systems], until, threads, chunk)
    for s in systems:  # the energy guard after the fact: flagged at the end, never silent
        guard.check_energy(s, s.energy_guard)


def _params_from_dict(cls: type, d: dict[str, Any]) -> Any:
    """A parameter dataclass from its ``asdict`` form (lists back to tuples where the field's
    default is a tuple)."""
    from granfault.errors import SnapshotError

    kw = dict(d)
    for f in fields(cls):
        if isinstance(f.default, tuple) and isinstance(kw.get(f.name), list):
            kw[f.name] = tuple(kw[f.name])
    try:
        return cls(**kw)
    except TypeError as exc:
        raise SnapshotError(f"the snapshot's parameters do not fit {cls.__name__}: {exc}") from None


class Scene(System, abc.ABC):
    """A system built by a preparation protocol from a frozen parameter dataclass.

    Subclasses set ``Params`` (the dataclass) and implement ``_prepare(params, threads)``, which
    must set ``self.params`` and ``self._sim``. ``Scene(**kwargs)`` and
    ``Scene.from_params(params)`` both prepare; unknown keywords are named in the error.
    """

    Params: type
    params: Any

    def __init__(self, *, threads: int = 1, **kwargs: Any):
        known = {f.name for f in fields(self.Params)}
        unknown = set(kwargs) - known
        if unknown:
            raise InvalidParameterError(
                f"invalid parameter(s) {sorted(unknown)} for {type(self).__name__}; known: {sorted(known)}")
        self._prepare(self.Params(**kwargs), threads)

    @classmethod
    def from_params(cls: type[SceneT], params: Any, *, threads: int = 1) -> SceneT:
        """Prepare the scene from a parameter object."""
        obj = cls.__new__(cls)
        obj._prepare(params, threads)
        return obj

    def to_bytes(self, *, series: bool = False) -> bytes:
        """The engine state plus the scene's parameters, its JSON-able attributes (preparation
        record ...) and recorder settings; with ``series=True`` (what :meth:`save` and pickling
        use) also the recorded samples. :meth:`from_bytes` gives the whole scene back, recording
        on; :meth:`System.from_bytes` reads the engine state alone."""
        import io
        import json
        from dataclasses import asdict

        from granfault.tables import _jsonable

        extra = self._extra_state()
        frames = extra.pop("_series", None)
        held = extra.pop("_held", None)
        attrs = {}
        for k, v in extra.items():
            if k == "params":
                continue
            try:
                attrs[k] = json.loads(json.dumps(_jsonable(v), allow_nan=False))
            except (TypeError, ValueError):  # not JSON: not kept (documented per scene)
                continue
        tail = b""
        if series:
            df = pl.concat(frames) if frames else held
            if df is not None and df.height:
                buf = io.BytesIO()
                df.write_ipc(buf)
                tail = buf.getvalue()
        core = self._sim.to_bytes()
        header = json.dumps({"class": type(self).__name__, "params": _jsonable(asdict(self.params)),
                             "attrs": attrs, "core_bytes": len(core), "series_is": "frames" if frames is not None
                             else "held"}).encode()
        return ENVELOPE_MAGIC + len(header).to_bytes(8, "little") + header + core + tail

    def _file_bytes(self) -> bytes:
        return self.to_bytes(series=True)

    @classmethod
    def from_bytes(cls: type[SceneT], data: bytes, *, threads: int = 1) -> SceneT:
        """The scene written by :meth:`to_bytes` (parameters, attributes, recorder and, if saved,
        the recorded samples). Bare engine bytes (:meth:`System.to_bytes`) hold no parameters:
        they raise :class:`granfault.SnapshotError` naming the fix."""
        import io

        from granfault.errors import SnapshotError

        header, core, tail = _split_envelope(bytes(data))
        if header is None:
            raise SnapshotError(f"these bytes are a bare engine state without the {cls.__name__}'s parameters; "
                                f"read them with System.from_bytes, or {cls.__name__}.restore(data, params, "
                                f"preparation) where the scene offers it")
        if header.get("class") != cls.__name__:
            raise SnapshotError(f"these bytes hold a {header.get('class')!r}, not a {cls.__name__}")
        obj = cls._wrap(_core.Simulation.from_bytes(core, threads))
        obj.params = _params_from_dict(cls.Params, header["params"])
        obj.__dict__.update(header.get("attrs", {}))
        df = pl.read_ipc(io.BytesIO(tail)) if tail else None
        if header.get("series_is") == "frames":
            obj.__dict__["_series"] = [df] if df is not None else []
        elif df is not None:
            obj.__dict__["_held"] = df
        obj._restart_recorder()
        return obj

    @abc.abstractmethod
    def _prepare(self, params: Any, threads: int) -> None:
        """Run the preparation protocol of ``params`` on ``threads`` threads: set ``self.params``
        and ``self._sim`` (each scene implements it)."""
