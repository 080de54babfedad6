"""The shaken bed with a probe (review §3c, Fig. 6; docs/model.md §7).

Grains rest under gravity g (along −z) on a rough bottom plate that vibrates as
Z(t) = A sin(2πf t) once the bed is prepared; the box is periodic in x and y and closed by a
flat lid, as the review's simulation "enclosed between two plates" (§3c). A rigid probe of
glued grains sits inside the bed:

* ``probe="cross"`` (the review's simulation): a cross in the y–z plane (one arm along y, one
  along z) free to translate along x under a constant force F; it is held in y and z and does not
  turn (**choice**: the probe is kept in the bed at a fixed height, so it never touches the plate —
  bodies do not interact with each other in the engine).
* ``probe="vane"`` (the experiment, Fig. 5): a flat blade in the x–z plane turning about the
  vertical axis through its centre under a constant torque τ; it does not translate.
* ``probe=None``: the bed alone.

The lid (**choice**: held at a fixed gap, so its mass does not enter): a flat square lattice of
touching spheres placed so that the grains fill a fraction ``packing_fraction`` (default 0.50,
inside the experiment's 0.49–0.52) of the volume between the top of the plate's rough layer
and the lid's lowest sphere surface. The bed settles denser (0.55 to its highest grain) under gravity, so at rest
the lid does not touch it: gravity confines the bed, the lid bounds its expansion when shaken.

Contact classes (three, the engine's per-body classes): ``e_g`` between grains, ``e_b`` between
a grain and the bottom plate (the review's "grain and bottom plate"), and ``restitution_probe``
between a grain and the probe or the lid (default None: e_g, the probe being "a rigid
cross-shaped subset of grains"). Friction μ = 0.2 for all classes (MODEL.md §2a: the review's
grains are frictional).

Preparation (reproducible from the seed): grains on a loose jittered lattice above the plate,
leaving room around the probe; they fall and settle with the plate and the probe held fixed for
``settle_time``, with their velocities quenched every ``quench_interval`` during the first
half (**choice**, to reach a packed, nearly static bed quickly). The drive then starts:
:meth:`ShakenBed.start` switches the plate to the vibration and the probe to its force or torque,
with the vibration phase set so that Z(t) = A sin(2πf (t − t_start)) from the current position.

Measurements (:meth:`ShakenBed.measure`): after a transient, the mean probe velocity along x
(or angular velocity) over a window, from the displacement (exact), its error bar from block
averages, the energy input rate of the plate  P_in = ⟨−F_plate·V_plate⟩, the work rate of the
probe drive and the dissipation rate D = P_in + P_probe − ΔE/T with E the total mechanical
energy of the grains and the probe (kinetic, elastic and gravitational).

Units: grain mass m = 1, diameter d = 1, time sqrt(m/k_d); with the default g = 1 the
gravitational time sqrt(d/g) is 1 too.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from granfault.contact import LAWS, Contact
from granfault.errors import InvalidParameterError
from granfault.laws import Fixed, Free, Law, Vibration
from granfault.system import Body, Scene, System

__all__ = [
    "DEFAULT_BLOCKS",
    "PLATE",
    "PROBE",
    "STEPS_PER_PERIOD",
    "BedParams",
    "ShakenBed",
    "cross_offsets",
    "flat_lattice",
    "resolve_vibration",
    "rough_plate",
    "single_grain_on_plate",
    "vane_inertia",
    "vane_offsets",
]

PLATE, PROBE = 0, 1
#: Default number of blocks for the error bar of a window mean (a choice: 10 blocks).
DEFAULT_BLOCKS = 10
#: Fewest time steps per vibration period :meth:`ShakenBed.start` allows (a choice: twice the
#: engine's minimum of 10, so that the plate's motion is sampled finely at any f).
STEPS_PER_PERIOD = 20


def resolve_vibration(sim: System, frequency: float) -> None:
    """Lower ``sim``'s time step to a :data:`STEPS_PER_PERIOD`-th of the period of a vibration
    at ``frequency`` (cycles per unit time) when the period holds fewer steps; else leave it."""
    if sim.dt * frequency * STEPS_PER_PERIOD > 1.0:
        sim.dt = 1.0 / (frequency * STEPS_PER_PERIOD)


@dataclass(frozen=True)
class BedParams:
    """Parameters of a shaken bed; every default is a **choice** (the review gives none, §3c).

    lx, ly : periodic box (default 6 × 6 d: small enough for a scan on 2 cores, large enough
        for a probe of span 3 d with two grain layers around it).
    n_grains : grains (default 170: a settled bed 4.5 d deep, at packing fraction 0.55 measured
        to its highest grain, over the rough plate: the cross (centre 2.5 d up, span 3 d) has
        1 d of grains under its lowest sphere and 0.5 d above its top).
    gravity : g along −z (default 1: the gravitational time sqrt(d/g) is 1, and the weight
        of the bed, ~5 m g per column, loads a contact by δ/d ≈ 5 g/k_n ≈ 2.5e-3).
    kn : normal stiffness (default 2000, the review's §2a value).
    restitution : grain–grain restitution e_g (default 0.8, §2a).
    restitution_bottom : grain–bottom-plate restitution e_b (default 0.8, §2a). The scan tables
        keep the review's names, columns ``e_g`` and ``e_b``.
    restitution_probe : grain–probe and grain–lid restitution (default None: e_g).
    mu : friction coefficient, the same for every class (default 0.2, MODEL.md §2a).
    law : "hooke" (default) or "hertz" (Hertz–Mindlin, docs/model.md §1).
    v_ref : Hertz only: the impact speed at which the restitutions hold and the contact time
        is checked (default None: sqrt(2 g d), a grain dropped by one diameter, 1 without
        gravity; a fast vibration lowers dt anyway, see :meth:`ShakenBed.start`).
    amplitude, frequency : the plate's vibration A (d) and f (cycles per unit time) used by
        :meth:`ShakenBed.start` (default A = 0.5, f = 0: no vibration).
    probe : "cross", "vane" or None (default "cross").
    probe_height : height of the probe centre above the top of the plate's rough layer
        (default 2.5 d: mid-bed; the cross's lowest sphere surface is 1 d above the plate).
    probe_arm : half-span of the cross arms or of the vane blade, in d (default 1: a cross of
        5 spheres with span 3 d; a vane blade 3 d wide).
    vane_rows : rows of spheres of the vane blade along z (default 2, i.e. 2 d tall).
    force : constant force F on the cross along +x (default 20 m g, a choice: at rest the cross
        yields between 50 and 60 m g (seeds 0–2); at A = 0.05 (seeds 0, 1) it creeps under 20 m g
        at 0.003–0.01 d per unit time at 0.7 f1 and runs at 0.1–0.13 at 1.4 f1, a jump of more
        than a decade across f1, while 30 m g already runs at 0.03 at 0.7 f1).
    torque : constant torque τ on the vane about +z (default 15 m g d, chosen the same way: at
        rest it yields between 50 and 80 m g d; 0.007 rad per unit time at 0.7 f1, 0.07–0.09 at
        1.4 f1).
    packing_fraction : the fraction of the volume between the plate's rough surface (its highest
        sphere top) and the lid's lowest sphere surface that the grains fill; it places the fixed
        lid (default 0.50; None: no lid, gravity alone confines the bed). The grains nestling in
        the rough layer's valleys make the true fraction a little lower (a choice of reference).
    settle_time : preparation length with the plate fixed (default 60: grains dropped from up
        to ~10 d fall in ~4.5 and come to rest well within it).
    quench_interval : velocities zeroed every this time during the first half of the settling
        (default 5 — a choice to speed up settling).
    preload_time : after settling, the probe's force (or torque) acts with the plate still
        fixed for this long (default 20), so its initial elastic creep (~0.1–0.4 d) is over
        before the vibration starts (a choice).
    dt : time step (default None: a tenth of the shortest contact, 5e-3 for k_n = 2000).
    seed : random seed of the preparation.
    """

    lx: float = 6.0
    ly: float = 6.0
    n_grains: int = 170
    gravity: float = 1.0
    kn: float = 2000.0
    restitution: float = 0.8
    restitution_bottom: float = 0.8
    restitution_probe: float | None = None
    mu: float = 0.2
    law: str = "hooke"
    v_ref: float | None = None
    amplitude: float = 0.5
    frequency: float = 0.0
    probe: str | None = "cross"
    probe_height: float = 2.5
    probe_arm: float = 1.0
    vane_rows: int = 2
    force: float = 20.0
    torque: float = 15.0
    packing_fraction: float | None = 0.50
    settle_time: float = 60.0
    quench_interval: float = 5.0
    preload_time: float = 20.0
    dt: float | None = None
    seed: int = 0

    def validate(self) -> None:
        def need(cond: bool, name: str, msg: str) -> None:
            if not cond:
                raise InvalidParameterError(f"invalid parameter `{name}`: {msg}, got {getattr(self, name)!r}")

        for name in ("lx", "ly", "gravity", "kn", "restitution", "restitution_bottom", "mu", "amplitude", "frequency",
                     "probe_height",
                     "probe_arm", "force", "torque", "settle_time", "quench_interval", "preload_time"):
            v = getattr(self, name)
            need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v), name,
                 "must be a finite number")
        need(self.lx >= 2.0, "lx", "the box must be at least 2 d long")
        need(self.ly >= 2.0, "ly", "the box must be at least 2 d long")
        need(isinstance(self.n_grains, int) and self.n_grains >= 1, "n_grains", "must be an integer >= 1")
        need(self.gravity >= 0, "gravity", "g must be >= 0 (it points along -z); use 0 for no gravity")
        need(self.kn > 0, "kn", "must be > 0")
        need(0 < self.restitution <= 1, "restitution", "the grain-grain restitution e_g must lie in (0, 1]")
        need(0 < self.restitution_bottom <= 1, "restitution_bottom",
             "the grain-body restitution e_b must lie in (0, 1]")
        need(self.mu >= 0, "mu", "must be >= 0")
        need(self.amplitude >= 0, "amplitude", "the vibration amplitude A must be >= 0 (use 0 for no vibration)")
        need(self.frequency >= 0, "frequency", "the vibration frequency f must be >= 0 (cycles per unit time)")
        need(self.probe in ("cross", "vane", None), "probe", 'choose "cross", "vane" or None')
        need(self.probe_arm >= 0, "probe_arm", "must be >= 0")
        need(isinstance(self.vane_rows, int) and self.vane_rows >= 1, "vane_rows", "must be an integer >= 1")
        need(self.settle_time > 0, "settle_time", "must be > 0")
        need(self.quench_interval > 0, "quench_interval", "must be > 0")
        need(self.preload_time >= 0, "preload_time", "must be >= 0")
        need(self.law in LAWS, "law", f"the contact law: one of {LAWS}")
        need(self.v_ref is None or (isinstance(self.v_ref, (int, float)) and math.isfinite(self.v_ref)
                                    and self.v_ref > 0), "v_ref", "must be None or a speed > 0")
        need(self.restitution_probe is None or (isinstance(self.restitution_probe, (int, float))
                                                and 0 < self.restitution_probe <= 1),
             "restitution_probe", "the grain-probe restitution must be None (e_g) or lie in (0, 1]")
        need(self.packing_fraction is None or (isinstance(self.packing_fraction, (int, float))
                                               and 0 < self.packing_fraction < 0.64),
             "packing_fraction", "must be None (no lid) or lie in (0, 0.64) (random close packing)")
        need(self.dt is None or (math.isfinite(self.dt) and self.dt > 0), "dt", "must be None or > 0")
        need(isinstance(self.seed, int) and self.seed >= 0, "seed", "must be an integer >= 0")
        if self.probe == "cross":
            need(2 * self.probe_arm + 1.0 <= self.ly - 1.0, "probe_arm",
                 "the cross's y arm must leave at least 1 d to its periodic image (2·arm + 2 <= ly)")
        if self.probe == "vane":
            need(2 * self.probe_arm + 1.0 <= min(self.lx, self.ly) - 1.0, "probe_arm",
                 "the turning vane must leave at least 1 d to its periodic images (2·arm + 2 <= min(lx, ly))")

    @property
    def area(self) -> float:
        return self.lx * self.ly

    @property
    def e_probe(self) -> float:
        """The grain–probe (and grain–lid) restitution in use."""
        return self.restitution if self.restitution_probe is None else self.restitution_probe

    def contacts(self) -> tuple[Contact, Contact, Contact]:
        """The three contact classes: grain–grain, grain–plate, grain–probe/lid."""
        fall = math.sqrt(2.0 * self.gravity) if self.gravity > 0 else 1.0
        v_ref = self.v_ref if self.v_ref is not None else fall

        def cls(e: float) -> Contact:
            return Contact(kn=self.kn, restitution=e, mu=self.mu, law=self.law, v_ref=v_ref)

        return cls(self.restitution), cls(self.restitution_bottom), cls(self.e_probe)


def cross_offsets(arm: float) -> np.ndarray:
    """Sphere centres of the cross (relative to its centre): one arm along y, one along z.

    Spheres sit 1 d apart (touching) from −arm to +arm on each axis; the centre is shared.
    """
    k = np.arange(-math.floor(arm), math.floor(arm) + 1, dtype=float)
    k = k[k != 0]
    pts = [np.zeros(3)] + [np.array([0.0, s, 0.0]) for s in k] + [np.array([0.0, 0.0, s]) for s in k]
    return np.array(pts)


def vane_offsets(arm: float, rows: int) -> np.ndarray:
    """Sphere centres of the vane blade (relative to its centre): along x, ``rows`` rows in z."""
    k = np.arange(-math.floor(arm), math.floor(arm) + 1, dtype=float)
    zs = np.arange(rows, dtype=float) - (rows - 1) / 2.0
    return np.array([[x, 0.0, z] for z in zs for x in k])


def vane_inertia(offsets: np.ndarray, mass_per_sphere: float = 1.0, radius: float = 0.5) -> float:
    """I_z of the vane: Σ m (x² + y²) + the spheres' own 2/5 m r² (solid spheres)."""
    r2 = offsets[:, 0] ** 2 + offsets[:, 1] ** 2
    return float(mass_per_sphere * (r2.sum() + len(offsets) * 0.4 * radius**2))


def flat_lattice(lx: float, ly: float, z: float, spacing: float = 1.0) -> np.ndarray:
    """A square lattice of spheres at height z, spacing ≤ ``spacing`` fitting the periodic box."""
    nx, ny = math.ceil(lx / spacing), math.ceil(ly / spacing)
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * lx / nx, (np.arange(ny) + 0.5) * ly / ny, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(nx * ny, z)])


def rough_plate(lx: float, ly: float, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """The bottom plate: the fault's rough layer (Lx·Ly spheres at random (x, y), each raised by
    δz ∈ [0, d/2]) on a closing square backing lattice d/2 below (see :mod:`granfault.fault.scene`).

    Returns the sphere positions and the top of the rough layer's sphere surfaces.
    """
    from granfault.fault.scene import FaultParams, _plate

    pos, _ = _plate(FaultParams(lx=lx, ly=ly), rng, 0.0, +1.0)
    return pos, float(pos[:, 2].max()) + 0.5


def _fill(p: BedParams, rng: np.random.Generator, z0: float, exclude: np.ndarray) -> np.ndarray:
    """n grains on a loose jittered lattice from z0 up, skipping sites within 1.1 d of ``exclude``."""
    spacing = 1.15
    nx, ny = max(1, int(p.lx / spacing)), max(1, int(p.ly / spacing))
    sx, sy = p.lx / nx, p.ly / ny
    out: list[np.ndarray] = []
    iz = 0
    while len(out) < p.n_grains:
        for iy in range(ny):
            for ix in range(nx):
                site = np.array([(ix + 0.5) * sx, (iy + 0.5) * sy, z0 + iz * spacing])
                if len(exclude):
                    dd = exclude - site
                    dd[:, 0] -= p.lx * np.round(dd[:, 0] / p.lx)
                    dd[:, 1] -= p.ly * np.round(dd[:, 1] / p.ly)
                    if (np.linalg.norm(dd, axis=1) < 1.1).any():
                        continue
                out.append(site)
                if len(out) == p.n_grains:
                    break
            if len(out) == p.n_grains:
                break
        iz += 1
    pos = np.array(out)
    return pos + rng.uniform(-0.05, 0.05, pos.shape)


class ShakenBed(Scene):
    """A prepared shaken bed (see the module docstring). Build with keywords of :class:`BedParams`
    or :meth:`from_params`; preparation (settling) runs in the constructor.

    Example::

        bed = granfault.ShakenBed(amplitude=0.5, frequency=0.4, seed=1)
        bed.start()                          # plate vibrates, probe pulled
        m = bed.measure(transient=30, window=120)
        m["v"], m["v_err"], m["energy_input_rate"], m["dissipation_rate"]
    """

    params: BedParams
    preparation: dict[str, Any]

    Params = BedParams

    # -- geometry -----------------------------------------------------------------------
    @staticmethod
    def probe_positions(p: BedParams, plate_top: float) -> np.ndarray:
        """World positions of the probe spheres for a plate whose rough layer tops at plate_top."""
        centre = np.array([p.lx / 2.0, p.ly / 2.0, plate_top + p.probe_height])
        if p.probe == "cross":
            return centre + cross_offsets(p.probe_arm)
        if p.probe == "vane":
            return centre + vane_offsets(p.probe_arm, p.vane_rows)
        return np.empty((0, 3))

    def _prepare(self, params: BedParams, threads: int) -> None:
        params.validate()
        self.params = p = params
        rng = np.random.default_rng(p.seed)
        plate, plate_top = rough_plate(p.lx, p.ly, rng)
        probe = self.probe_positions(p, plate_top)
        if len(probe):
            low = probe[:, 2].min() - 0.5
            if low < plate_top + 0.5:
                raise InvalidParameterError(
                    f"invalid parameter `probe_height`: the probe's lowest sphere surface (z = {low:.3f}) must "
                    f"stay at least 0.5 d above the plate's rough surface (z = {plate_top:.3f}); raise probe_height "
                    f"to >= {p.probe_height + plate_top + 0.5 - low:.3f} or shorten probe_arm/vane_rows")
        grains = _fill(p, rng, plate_top + 0.6, probe)
        lid = None
        self._plate_top = plate_top
        contact_gg, contact_gb, contact_probe = p.contacts()
        bodies = [Body(plate, mass=float(len(plate)))]
        if len(probe):
            bodies.append(Body(probe, mass=float(len(probe)), contact=contact_probe,
                               inertia_z=vane_inertia(probe - probe.mean(axis=0)) if p.probe == "vane" else None))
        sim = System(grains, lx=p.lx, ly=p.ly, bodies=bodies, grain_grain=contact_gg, grain_body=contact_gb,
                     gravity=p.gravity, dt=p.dt, seed=p.seed, threads=threads)
        t_quench = 0.5 * p.settle_time
        while sim.time < t_quench - 1e-9:
            sim.run(until=min(t_quench, sim.time + p.quench_interval))
            sim.set_velocities(np.zeros((sim.n_particles, 3)))
        sim.run(until=p.settle_time)
        pos, vel = sim.positions(), sim.velocities()
        bed_top = float(pos[:, 2].max()) + 0.5
        # the default cross is only just covered (its top within round-off of the bed's): refuse
        # a probe that sticks out by more than half a grain
        if len(probe) and probe[:, 2].max() + 0.5 > bed_top + 0.5:
            raise InvalidParameterError(
                f"invalid parameter `probe_height`: the probe's top (z = {probe[:, 2].max() + 0.5:.3f}) sticks out "
                f"of the settled bed (top z = {bed_top:.3f}) by more than half a grain; lower probe_height or add "
                "grains (n_grains)")
        if p.packing_fraction is not None:
            lid_bottom = plate_top + p.n_grains * math.pi / 6.0 / (p.area * p.packing_fraction)
            if lid_bottom < bed_top:
                raise InvalidParameterError(
                    f"invalid parameter `packing_fraction`: {p.packing_fraction} puts the lid (z = {lid_bottom:.3f}) "
                    f"inside the settled bed (top z = {bed_top:.3f}); lower it below "
                    f"{p.n_grains * math.pi / 6.0 / (p.area * (bed_top - plate_top)):.3f} or use None (no lid)")
            lid = flat_lattice(p.lx, p.ly, lid_bottom + 0.5)
            bodies.append(Body(lid, mass=float(len(lid)), contact=contact_probe))
        # rebuild at t = 0 from the settled packing (the lid, if any, is placed now)
        zlo = float(plate[:, 2].min()) - 1.0
        zhi = float(lid[:, 2].max()) + 0.5 if lid is not None else math.inf
        final = System(pos, lx=p.lx, ly=p.ly, velocities=vel, bodies=bodies, grain_grain=contact_gg,
                       grain_body=contact_gb, gravity=p.gravity, dt=p.dt, seed=p.seed, threads=threads,
                       z_bounds=(zlo, zhi))
        self._sim = final._sim
        self.preparation = {
            "n_grains": self.n_particles, "n_plate_spheres": len(plate), "n_probe_spheres": len(probe),
            "plate_top": plate_top, "bed_top": bed_top, "bed_depth": bed_top - plate_top,
            "settle_kinetic_energy": sim.kinetic_energy(), "lid_z": None if lid is None else float(lid[0, 2]),
            "packing_fraction": self.n_particles * math.pi / 6.0 / (p.area * (bed_top - plate_top)),
            "box_packing_fraction": p.packing_fraction,
        }
        self._started: float | None = None
        if self.has_probe and p.preload_time > 0:
            self._drive_probe(p)
            self.run(until=self.time + p.preload_time)
            self.preparation["preload_displacement"] = self.probe_coordinate() - (
                p.lx / 2.0 if p.probe == "cross" else 0.0)

    # -- drive ---------------------------------------------------------------------------
    @property
    def has_probe(self) -> bool:
        return self.params.probe is not None

    @property
    def lid_index(self) -> int | None:
        """Body index of the lid (None without a lid)."""
        if self.params.packing_fraction is None:
            return None
        return 2 if self.has_probe else 1

    def start(self, *, amplitude: float | None = None, frequency: float | None = None,
              force: float | None = None, torque: float | None = None) -> ShakenBed:
        """Start the drive now: the plate vibrates as Z = base + A sin(2πf (t − t_now)) and the
        probe feels its force (cross) or torque (vane). Values default to the parameters'.
        Returns self (the parameters are updated to the values used). When the vibration period
        holds fewer than :data:`STEPS_PER_PERIOD` steps, the time step is lowered to a
        ``STEPS_PER_PERIOD``-th of the period (a choice: the contacts are then resolved finer).
        """
        p = self.params
        q = replace(p, amplitude=p.amplitude if amplitude is None else amplitude,
                    frequency=p.frequency if frequency is None else frequency,
                    force=p.force if force is None else force, torque=p.torque if torque is None else torque)
        q.validate()
        if q.amplitude > 0 and q.frequency <= 0:
            raise InvalidParameterError(
                f"invalid parameter `frequency`: a vibration with A = {q.amplitude} needs f > 0 "
                f"(cycles per unit time), got {q.frequency}")
        self.params = q
        if q.amplitude > 0:
            resolve_vibration(self, q.frequency)
        t0 = self.time
        base = self.body(PLATE).pos[2]
        law: Law
        if q.amplitude > 0:
            law = Vibration(amplitude=q.amplitude, frequency=q.frequency, base=base,
                            phase=-2.0 * math.pi * q.frequency * t0)
        else:
            law = Fixed()
        self.set_law(PLATE, "z", law)
        self._drive_probe(q)
        self._started = t0
        return self

    def _drive_probe(self, q: BedParams) -> None:
        if q.probe == "cross":
            self.set_law(PROBE, "x", Free(force=q.force))
        elif q.probe == "vane":
            self.set_law(PROBE, "rotation", Free(force=q.torque))

    # -- measurement ---------------------------------------------------------------------
    def mechanical_energy(self) -> float:
        """Kinetic (translation + rotation) + elastic + gravitational energy of the grains, plus
        the probe's kinetic energy (zero of potential energy at z = 0)."""
        p = self.params
        e = self.kinetic_energy() + self.rotational_energy() + self.elastic_energy()
        e += p.gravity * float((self.masses() * self.positions()[:, 2]).sum())
        if self.has_probe:
            b = self.body(PROBE)
            e += 0.5 * b.mass * float(np.dot(b.vel, b.vel))
            if p.probe == "vane":
                e += 0.5 * b.inertia_z * b.omega ** 2
        return e

    def _inertia(self) -> float:
        sph = self.sphere_bodies()
        pos = self.positions(grains_only=False)[sph == PROBE]
        return vane_inertia(pos - pos.mean(axis=0))

    def probe_coordinate(self) -> float:
        """Unwrapped x of the cross, or the vane's angle (rad); 0 without a probe."""
        if not self.has_probe:
            return 0.0
        b = self.body(PROBE)
        return float(b.angle if self.params.probe == "vane" else b.pos[0])

    def begin_window(self) -> dict[str, float]:
        """Start a measurement window now: the per-step recorder of the window replaces any
        recorder set before (and is removed by :meth:`end_window`); note the start."""
        names = ["time", "body0.fz", "body0.vz"]
        if self.params.probe == "cross":
            names += ["body1.x", "body1.fx"]
        elif self.params.probe == "vane":
            names += ["body1.angle"]
        self.record(names, every=1)
        self.recorded(clear=True)
        return {"t": self.time, "q": self.probe_coordinate(), "E": self.mechanical_energy()}

    def end_window(self, start: dict[str, float], *, blocks: int = DEFAULT_BLOCKS) -> dict[str, float]:
        """Close a window opened by :meth:`begin_window`; returns the measurements.

        v (or omega) = Δq/T exactly; v_err = standard error of ``blocks`` block means
        (the block length is T/blocks — a choice; blocks longer than the velocity correlation
        time make it honest). energy_input_rate = ⟨−F_plate,z V_plate,z⟩ (per-step samples),
        probe_power = F v (or τ ω), dissipation_rate = P_in + P_probe − ΔE/T.
        """
        p = self.params
        frame = self.recorded(clear=True)
        rec = {c: frame[c].to_numpy() for c in frame.columns}
        self.record(None)
        T = self.time - start["t"]
        if T <= 0:
            raise InvalidParameterError("invalid parameter `window`: the window is empty; run before ending it")
        dq = self.probe_coordinate() - start["q"]
        rate = dq / T
        err = float("nan")
        if self.has_probe and len(rec["time"]) >= 2 * blocks:
            qcol = rec["body1.angle"] if p.probe == "vane" else rec["body1.x"]
            t = rec["time"]
            edges = np.linspace(0, len(t) - 1, blocks + 1).astype(int)
            bv = np.diff(qcol[edges]) / np.diff(t[edges])
            err = float(bv.std(ddof=1) / math.sqrt(blocks))
        p_in = float(np.mean(-rec["body0.fz"] * rec["body0.vz"])) if len(rec["time"]) else 0.0
        drive = p.torque if p.probe == "vane" else (p.force if p.probe == "cross" else 0.0)
        p_probe = drive * rate
        dE = self.mechanical_energy() - start["E"]
        out = {
            "t_start": start["t"], "window": T, "rate": rate, "rate_err": err,
            "energy_input_rate": p_in, "probe_power": p_probe, "energy_change_rate": dE / T,
            "dissipation_rate": p_in + p_probe - dE / T,
            "ke_per_grain": self.kinetic_energy() / self.n_particles,
        }
        if p.probe == "cross":
            out["mean_contact_force_x"] = float(np.mean(rec["body1.fx"]))
        return out

    def measure(self, *, transient: float, window: float, blocks: int = DEFAULT_BLOCKS) -> dict[str, float]:
        """Run ``transient`` (discarded) then ``window`` time units and return :meth:`end_window`'s
        measurements (keys ``rate``/``rate_err`` are v/v_err for the cross, ω/ω_err for the vane)."""
        if not (transient >= 0 and window > 0):
            raise InvalidParameterError(
                "invalid parameter `window`/`transient`: need transient >= 0 and window > 0, "
                f"got {transient}, {window}")
        t0 = self.time
        self.run(until=t0 + transient)
        start = self.begin_window()
        self.run(until=t0 + transient + window)  # absolute targets: the same steps as a scan batch
        return self.end_window(start, blocks=blocks)

    def gamma(self) -> float:
        """The reduced peak acceleration Γ = A (2πf)²/g of the current parameters."""
        p = self.params
        return p.amplitude * (2 * math.pi * p.frequency) ** 2 / p.gravity if p.gravity > 0 else math.inf

    def metadata(self) -> dict[str, Any]:
        return {"scene": "shaken_bed", "params": asdict(self.params), "seed": self.params.seed,
                "preparation": self.preparation, "time": self.time, "step": self.step, "dt": self.dt}


def single_grain_on_plate(*, amplitude: float, frequency: float, gravity: float = 1.0,
                          kn: float = 2000.0, restitution: float = 0.8, dt: float | None = None) -> System:
    """One grain resting on a flat plate vibrating as Z = A sin(2πf t) (the lift-off check).

    The plate is a 4 × 4 square lattice of touching spheres (4 × 4 box); the grain sits on top of
    one of them at its static overlap g/k_n (so the only contact is vertical) with the plate's
    initial velocity A·2πf, which removes most of the start-up transient. Frictionless.
    """
    for name, v, ok, fix in (("amplitude", amplitude, amplitude >= 0, "A must be >= 0"),
                             ("frequency", frequency, frequency > 0, "f must be > 0 (cycles per unit time)"),
                             ("gravity", gravity, gravity > 0, "g must be > 0 for a grain to rest on the plate")):
        if not (math.isfinite(v) and ok):
            raise InvalidParameterError(f"invalid parameter `{name}`: {fix}, got {v}")
    plate = flat_lattice(4.0, 4.0, 0.0)
    x0, y0 = plate[5, 0], plate[5, 1]
    z = 1.0 - gravity / kn
    grain = np.array([[x0, y0, z]])
    v0 = amplitude * 2 * math.pi * frequency
    return System(grain, lx=4.0, ly=4.0, velocities=np.array([[0.0, 0.0, v0]]),
                  bodies=[Body(plate, z=Vibration(amplitude=amplitude, frequency=frequency))],
                  grain_grain=Contact(kn=kn, restitution=restitution, mu=0.0),
                  gravity=gravity, dt=dt)
