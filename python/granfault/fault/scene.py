"""The granular fault of the review (§2, Fig. 1): gouge sheared between two rough plates.

Geometry (z up): a fixed rough bottom plate, a gouge of monodisperse spheres (d = m = 1) over a
width W, and a rough top plate pushed down by the pressure P0 (force P0·Lx·Ly) and pulled along
x by a spring k_d whose far end moves at V: F = k_d (V t − x(t)), σ = F/(Lx Ly). Periodic in x
and y, no gravity.

Rough plates (docs/model.md §3): Lx·Ly spheres at random (x, y), each shifted by a random
δz ∈ [0, d/2] toward the gouge, glued together. **Choice — closing the plates:** as described,
such a layer has holes a grain can slip through (a LAMMPS reproduction lost ~4 % of its grains),
so each plate also carries a backing layer: a square lattice of touching spheres (spacing
≤ d) d/2 behind the rough layer's base. A square lattice of touching unit spheres leaves holes
of diameter (√2 − 1) d: no grain passes. The backing spheres are part of the rigid plate.

Preparation (reproducible from the seed):
1. fill: grains on a jittered loose lattice between the plates, random velocities;
2. compress: the top plate moves freely in z under P0 (x, y fixed) for ``compress_time``;
3. thermalise: grains get random velocity kicks of size ``thermal_speed`` every
   ``kick_interval`` for ``thermalize_time``; a grain pressed onto a plate by a normal force
   above ``glue_force``·P0·d² is glued to it (**choice**: a force criterion, checked after
   every kick interval; the review only says "hits very strongly");
4. relax: no kicks for ``relax_time`` so the gouge comes to rest under P0;
5. the drive starts at t = 0: the system is rebuilt from the prepared packing (one loss of
   contact history at t = 0, before any shear) with the top plate free in x and z.

The top plate does not rotate and is held in y (**choice**: the drive is along x only).
Its mass defaults to Lx·Ly, the mass of its rough layer (**choice**, docs/model.md §3).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import polars as pl

from granfault import checks
from granfault.contact import LAWS, Contact
from granfault.errors import InvalidParameterError
from granfault.laws import Fixed, Free, Spring
from granfault.system import SCHEMES, Body, Scene, System

__all__ = ["BOTTOM", "RECORD_GROUPS", "TOP", "ErrorIndicators", "Fault", "FaultParams", "params_from_dict"]

#: Body indices of the bottom and top plates.
BOTTOM, TOP = 0, 1

#: Recorder groups and the engine quantities each needs.
RECORD_GROUPS = {
    "plate": ("body1.x", "body1.y", "body1.z", "body1.vx", "body1.vy", "body1.vz",
              "body1.spring_x", "body1.ext_x", "body1.ext_z", "body0.z"),
    "energy": ("ke_trans", "ke_rot"),
    "contacts": ("contacts_gg", "contacts_gb", "sliding"),
    "guard": ("max_overlap", "energy_residual", "work_in", "dissipated"),
}


@dataclass(frozen=True)
class FaultParams:
    """Parameters of a fault; defaults are the review's (§2a) unless marked as a choice.

    lx, ly : box (default 10 × 10 d — a choice that fits the quoted slip sizes).
    width : gouge width W in d (default 10); the grain count is set so the compressed gouge
        is about W thick (packing fraction 0.6 assumed — a choice).
    kn, restitution, mu : contact law (2000, 0.8, 0.2); kt = 2/7 kn (choice, LAMMPS default).
    law : "hooke" (default, the review's) or "hertz" (Hertz–Mindlin, LAMMPS gran/hertz/history;
        its k_n is per sqrt(length): docs/model.md §1).
    v_ref : Hertz only: the impact speed at which e holds and the contact time is checked
        (default None: :func:`granfault.contact.hertz_confined_speed` of k_n and P0, the speed
        whose collision reaches the overlap of a contact carrying P0 d²: 0.13 at the review's
        k_n = 2000, P0 = 1).
    pressure : P0 (default 1). k_drive : k_d (default 1). v_drive : V (default 0.01).
    dt : time step (default 5e-3, ~10 steps per contact; None: a tenth of the shortest contact).
    plate_mass : top plate mass (default None → lx·ly, its rough layer — a choice).
    prestretch : initial spring force as a fraction of ``friction_guess``·P0·Lx·Ly (default
        0; the quick preset pre-stretches so slips come early).
    friction_guess : macroscopic friction used only to size ``prestretch`` (default 0.3 — a choice).
    compress_time, thermalize_time, relax_time : preparation lengths (50, 50, 50 — choices).
    thermal_speed, kick_interval : thermalisation kicks of rms speed thermal_speed·sqrt(P0 d/m)
        (0.3, so the kinetic pressure stays well below P0 at any P0) every kick_interval (5) — choices.
    glue_force : gluing threshold in units of P0·d² (default 10 — a choice: about 1 in 100 plate
        contacts of the compressed gouge exceeds it; at 5 force-chain ends get glued by the dozen
        and the rough plates lock the gouge).
    record_every : time-series interval in steps (default 20 = 0.1 time units).
    damping : the grains' viscous bath η (1/time, default 0: the review's fault has none): each
        grain feels −m η v in the lab frame from the start of the drive on (the preparation is
        undamped), as in Capozza et al.'s vibrated layer (§3b, Eq. 3.9).
    record : recorder groups (default all of ``plate``, ``energy``, ``contacts``, ``guard``).
    seed : random seed of the preparation.
    scheme : integration scheme of the preparation and the drive, ``"verlet"`` (default) or
        ``"onset"`` (Hooke law only; see :class:`granfault.System` and docs/accuracy.md).
    """

    lx: float = 10.0
    ly: float = 10.0
    width: float = 10.0
    kn: float = 2000.0
    restitution: float = 0.8
    mu: float = 0.2
    law: str = "hooke"
    v_ref: float | None = None
    pressure: float = 1.0
    k_drive: float = 1.0
    v_drive: float = 0.01
    dt: float | None = 5e-3
    plate_mass: float | None = None
    prestretch: float = 0.0
    friction_guess: float = 0.3
    compress_time: float = 50.0
    thermalize_time: float = 50.0
    relax_time: float = 50.0
    thermal_speed: float = 0.3
    kick_interval: float = 5.0
    glue_force: float = 10.0
    record_every: int = 20
    damping: float = 0.0
    record: tuple[str, ...] = ("plate", "energy", "contacts", "guard")
    seed: int = 0
    scheme: str = "verlet"

    def validate(self) -> None:
        """Check every field (finite, in range, consistent); raise InvalidParameterError naming
        the first bad one and the fix."""
        def need(cond: bool, name: str, msg: str) -> None:
            if not cond:
                raise InvalidParameterError(f"invalid parameter `{name}`: {msg}, got {getattr(self, name)!r}")

        num = checks.number
        num("lx", self.lx, ge=2.0, fix="the box must be at least 2 d long, the contact cut-off")
        num("ly", self.ly, ge=2.0, fix="the box must be at least 2 d long, the contact cut-off")
        num("width", self.width, gt=0, fix="the gouge width W in grain diameters")
        num("kn", self.kn, gt=0, fix="the contact stiffness; the review's is 2000")
        num("pressure", self.pressure, gt=0, fix="P0")
        num("v_drive", self.v_drive, ge=0, fix="the drive velocity V")
        num("k_drive", self.k_drive, ge=0, fix="the drive stiffness")
        num("restitution", self.restitution, gt=0, le=1)
        num("mu", self.mu, ge=0)
        need(self.law in LAWS, "law", f"the contact law: one of {LAWS}")
        if self.v_ref is not None:
            num("v_ref", self.v_ref, gt=0, fix="the Hertzian impact speed scale, or None (from k_n and P0)")
        num("prestretch", self.prestretch, ge=0, le=2,
            fix="a fraction of the friction force friction_guess·P0·Lx·Ly; 1 is at the threshold")
        num("friction_guess", self.friction_guess, gt=0)
        for name in ("compress_time", "thermalize_time", "relax_time"):
            num(name, getattr(self, name), ge=0, fix="a duration of the preparation, in time units")
        num("compress_time", self.compress_time, gt=0, fix="the plate needs time to compress the gouge")
        num("thermal_speed", self.thermal_speed, ge=0, fix="an rms speed in units of sqrt(P0 d/m)")
        num("kick_interval", self.kick_interval, gt=0)
        num("glue_force", self.glue_force, gt=0)
        if self.dt is not None:
            num("dt", self.dt, gt=0, fix="or None: a tenth of the shortest contact")
            num("kick_interval", self.kick_interval, ge=self.dt,
                fix="at least one time step dt between kicks")
        if self.plate_mass is not None:
            num("plate_mass", self.plate_mass, gt=0, fix="or None: Lx·Ly, the mass of its rough layer")
        # a dense layer carries ~P0 d² per contact: its overlap P0/k_n must stay well inside the guard
        need(self.pressure / self.kn <= 0.02, "pressure",
             f"P0/k_n = {self.pressure / self.kn:.3g} means static overlaps of ~{self.pressure / self.kn:.2g} d per "
             f"contact and transients near the 0.2 d guard (limit P0/k_n <= 0.02); raise kn to at least "
             f"{50 * self.pressure:g} or lower the pressure")
        need(self.n_grains() >= 1, "width", f"a gouge of W = {self.width:g} d in a {self.lx:g} × {self.ly:g} box "
             f"holds no grain; W must be at least {math.pi / 6 / (0.6 * self.area) * 0.5:.2g} d")
        checks.integer("record_every", self.record_every, ge=1)
        num("damping", self.damping, ge=0, fix="the grains' viscous damping rate η, 0 for none")
        checks.integer("seed", self.seed, ge=0)
        need(self.scheme in SCHEMES, "scheme", f"the integration scheme: one of {SCHEMES}")
        need(self.scheme == "verlet" or self.law == "hooke", "scheme",
             "onset is defined for the linear law only (law='hooke'); use scheme='verlet' with Hertz")
        need(isinstance(self.record, (tuple, list)) and all(isinstance(g, str) for g in self.record), "record",
             f"a tuple of group names from {sorted(RECORD_GROUPS)}")
        unknown = set(self.record) - set(RECORD_GROUPS)
        need(not unknown, "record", f"unknown groups {sorted(unknown)}; choose from {sorted(RECORD_GROUPS)}")

    @property
    def area(self) -> float:
        return self.lx * self.ly

    def speed_scale(self) -> float:
        """The contact's ``v_ref``: as given, else (Hertz) the confined speed of k_n and P0
        (:func:`granfault.contact.hertz_confined_speed`); 1 for Hooke, which does not use it."""
        from granfault.contact import hertz_confined_speed

        if self.v_ref is not None:
            return self.v_ref
        return hertz_confined_speed(self.kn, self.pressure) if self.law == "hertz" else 1.0

    def n_grains(self) -> int:
        """Grains for a compressed gouge of width W at packing fraction 0.6."""
        return round(0.6 * self.area * self.width / (math.pi / 6.0))


@dataclass(frozen=True)
class ErrorIndicators:
    """A fault run's error indicators (:meth:`Fault.error_indicators`).

    energy_residual : E − E(0) − W + D, the energy balance's residual (energy units; first
        order in dt). energy_residual_relative : the residual over max(|W|, D, |E(0)|) (0 when
        that scale is 0). work_in, dissipated : W and D so far. max_overlap : the largest
        overlap at the last step (fraction of d). wall_seconds : wall time spent running (s).
    """

    energy_residual: float
    energy_residual_relative: float
    work_in: float
    dissipated: float
    max_overlap: float
    wall_seconds: float


def _plate(p: FaultParams, rng: np.random.Generator, z_base: float, toward: float) -> tuple[np.ndarray, int]:
    """Rough layer (random x, y, δz ∈ [0, d/2] toward the gouge) + closing backing lattice.

    Returns the sphere positions and how many of them belong to the rough layer.
    """
    n = round(p.area)
    rough = np.column_stack([rng.uniform(0, p.lx, n), rng.uniform(0, p.ly, n),
                             z_base + toward * rng.uniform(0.0, 0.5, n)])
    nx, ny = math.ceil(p.lx), math.ceil(p.ly)
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * p.lx / nx, (np.arange(ny) + 0.5) * p.ly / ny, indexing="ij")
    backing = np.column_stack([gx.ravel(), gy.ravel(), np.full(nx * ny, z_base - toward * 0.5)])
    return np.vstack([rough, backing]), n


def _lattice(p: FaultParams, rng: np.random.Generator, n: int, z0: float) -> tuple[np.ndarray, float]:
    """n grains on a loose jittered body-centred lattice from z0; returns positions and the top z.

    Layers alternate between two square sublattices offset by half a cell, spaced so that no two
    grains start closer than 1.08 d (**choice**: packing fraction ~0.5, so compression to W only
    moves the plate ~10 % of W instead of slamming it through a loose column).
    """
    nn = 1.08
    nx, ny = max(1, int(p.lx / 1.25)), max(1, int(p.ly / 1.25))
    sx, sy = p.lx / nx, p.ly / ny
    dz = max(nn / 2, math.sqrt(max(0.0, nn**2 - (sx**2 + sy**2) / 4)))
    k = np.arange(n)
    ix, iy, iz = k % nx, (k // nx) % ny, k // (nx * ny)
    shift = 0.5 * (iz % 2)
    jitter = rng.uniform(-0.02, 0.02, (n, 3))
    pos = np.column_stack([(ix + 0.5 + shift) * sx, (iy + 0.5 + shift) * sy, z0 + iz * dz]) + jitter
    return pos, z0 + int(iz.max()) * dz


class Fault(Scene):
    """A prepared granular fault under pressure and spring drive (see the module docstring).

    Build with ``Fault(seed=..., lx=..., width=..., ...)`` (keywords of :class:`FaultParams`) or
    ``Fault.from_params(params)``; preparation runs in the constructor (a few seconds for the
    default 10 × 10 × 10 fault). ``threads`` sets the worker count (results do not depend on it).

    Example::

        f = granfault.Fault(lx=8, ly=8, width=6, seed=1, prestretch=0.9)
        f.run(until=500.0)
        ts = f.timeseries()          # polars DataFrame, one row per record_every steps
        cat = f.slips()              # slip catalogue
    """

    params: FaultParams
    preparation: dict[str, Any]

    Params = FaultParams

    # -- preparation --------------------------------------------------------------------
    def _contact(self) -> Contact:
        p = self.params
        return Contact(kn=p.kn, restitution=p.restitution, mu=p.mu, law=p.law, v_ref=p.speed_scale())

    def _build(self, grains: np.ndarray, vel: np.ndarray, plates: list[np.ndarray], top_law_x, top_law_z,
               threads: int, track_energy: bool = False, damping: float = 0.0) -> System:
        p = self.params
        top_mass = p.plate_mass if p.plate_mass is not None else p.area
        bottom = Body(plates[BOTTOM], mass=p.area)
        top = Body(plates[TOP], mass=top_mass, x=top_law_x, z=top_law_z)
        # "left the gap": below the bottom plate's lowest or above the top plate's highest sphere,
        # bounds that move with the plates (offsets from their reference points, the centroids)
        zlo = float(plates[BOTTOM][:, 2].min() - plates[BOTTOM][:, 2].mean()) - 0.5
        zhi = float(plates[TOP][:, 2].max() - plates[TOP][:, 2].mean()) + 0.5
        return System(grains, lx=p.lx, ly=p.ly, velocities=vel, bodies=[bottom, top], grain_grain=self._contact(),
                      dt=p.dt, z_bounds=(zlo, zhi), z_relative_to=(BOTTOM, TOP), seed=p.seed, threads=threads,
                      track_energy=track_energy, damping=damping, scheme=p.scheme)

    def _prepare(self, params: FaultParams, threads: int) -> None:
        params.validate()
        self.params = params
        p = params
        rng = np.random.default_rng(p.seed)
        bottom, n_rough = _plate(p, rng, 0.0, +1.0)
        n = p.n_grains()
        grains, ztop_grains = _lattice(p, rng, n, 0.5 + 1.05)
        top, _ = _plate(p, rng, ztop_grains + 1.55, -1.0)
        # lift the top plate so its lowest sphere clears the highest grain
        top[:, 2] += max(0.0, ztop_grains + 1.05 - top[:, 2].min())
        v_th = p.thermal_speed * math.sqrt(p.pressure)
        vel = rng.normal(0.0, v_th / math.sqrt(3), (n, 3))
        force = -p.pressure * p.area
        sim = self._build(grains, vel, [bottom, top], Fixed(), Free(force=0.0), threads)
        # the load is ramped up in 10 stages over the first half of the compression (choice: the
        # plate settles instead of slamming into the gouge), then held
        for k in range(1, 11):
            sim.set_law(TOP, "z", Free(force=force * k / 10))
            sim.run(until=p.compress_time * k / 20)
        sim.run(until=p.compress_time)

        glued = [0, 0]
        kick, elapsed = 0, 0.0
        while elapsed < p.thermalize_time - 1e-9:
            v = sim.velocities() + rng.normal(0.0, v_th / math.sqrt(3), (sim.n_particles, 3))
            sim.set_velocities(v)
            t0 = sim.time
            sim.run(until=t0 + min(p.kick_interval, p.thermalize_time - elapsed))
            if sim.time == t0:  # what is left of the thermalisation is shorter than one step
                break
            elapsed += sim.time - t0
            kick += 1
            sim, newly = self._glue(sim, threads)
            glued = [glued[0] + newly[0], glued[1] + newly[1]]
        sim.run(until=sim.time + p.relax_time)

        # start of the drive: rebuild at t = 0 with the top plate free in x under the spring
        sph = sim.sphere_bodies()
        allpos = sim.positions(grains_only=False)
        plates = [allpos[sph == BOTTOM], allpos[sph == TOP]]
        x_top = float(plates[TOP][:, 0].mean())
        stretch = p.prestretch * p.friction_guess * p.pressure * p.area / p.k_drive if p.k_drive > 0 else 0.0
        law_x = Free(spring=Spring(k=p.k_drive, velocity=p.v_drive, anchor=x_top + stretch))
        final = self._build(sim.positions(), sim.velocities(), plates, law_x, Free(force=force), threads,
                            track_energy=True, damping=p.damping)
        self._sim = final._sim
        self.preparation = {
            "n_grains_filled": n, "n_grains": self.n_particles, "glued_bottom": glued[0], "glued_top": glued[1],
            "n_plate_spheres": [int((sph == BOTTOM).sum()), int((sph == TOP).sum())],
            "n_rough_per_plate": n_rough, "gap": self.gap(), "kicks": kick,
            "spring_prestretch": stretch,
        }
        self._start_recorder()

    def _glue(self, sim: System, threads: int) -> tuple[System, list[int]]:
        """Glue grains pressed onto a plate harder than glue_force·P0·d²; rebuild if any."""
        p = self.params
        c = sim.contacts()
        sph = sim.sphere_bodies()
        ng = sim.n_particles
        on_plate = c["j"].to_numpy() >= ng
        if not on_plate.any():
            return sim, [0, 0]
        i, j = c["i"].to_numpy()[on_plate], c["j"].to_numpy()[on_plate]
        f = c.select("fx", "fy", "fz").to_numpy()[on_plate]
        allpos = sim.positions(grains_only=False)
        n = allpos[i] - allpos[j]
        n[:, 0] -= p.lx * np.round(n[:, 0] / p.lx)
        n[:, 1] -= p.ly * np.round(n[:, 1] / p.ly)
        n /= np.linalg.norm(n, axis=1)[:, None]
        fn = np.einsum("ij,ij->i", f, n)
        strong = fn > p.glue_force * p.pressure
        if not strong.any():
            return sim, [0, 0]
        which = {int(g): int(sph[jj]) for g, jj in zip(i[strong], j[strong])}
        keep = np.ones(ng, bool)
        keep[list(which)] = False
        plates = [allpos[sph == BOTTOM], allpos[sph == TOP]]
        for g, b in which.items():
            plates[b] = np.vstack([plates[b], allpos[g]])
        # a rebuilt system restarts its clock and its contact history (preparation only)
        new = self._build(sim.positions()[keep], sim.velocities()[keep], plates, Fixed(),
                          Free(force=-p.pressure * p.area), threads)
        counts = [sum(1 for b in which.values() if b == BOTTOM), sum(1 for b in which.values() if b == TOP)]
        return new, counts

    # -- recording ----------------------------------------------------------------------
    def _start_recorder(self) -> None:
        self.record(self._recorded_names(), every=self.params.record_every)
        self._series: list[pl.DataFrame] = []

    def _raw_to_frame(self, raw: dict[str, np.ndarray]) -> pl.DataFrame:
        p = self.params
        cols: dict[str, Any] = {"t": raw["time"]}
        if "body1.x" in raw:
            cols.update({
                "plate_x": raw["body1.x"], "plate_y": raw["body1.y"], "plate_z": raw["body1.z"],
                "plate_vx": raw["body1.vx"], "plate_vy": raw["body1.vy"], "plate_vz": raw["body1.vz"],
                "spring_force": raw["body1.spring_x"],
                "shear_stress": raw["body1.ext_x"] / p.area,
                "pressure": -raw["body1.ext_z"] / p.area,
            })
            cols["friction"] = cols["shear_stress"] / cols["pressure"]
            cols["gap"] = raw["body1.z"] - raw["body0.z"]
        if "ke_trans" in raw:
            cols["ke_grains"] = raw["ke_trans"]
            cols["ke_rot"] = raw["ke_rot"]
        if "contacts_gg" in raw:
            ng = self.n_particles
            cols["coordination"] = (2 * raw["contacts_gg"] + raw["contacts_gb"]) / ng
            cols["n_contacts"] = raw["contacts_gg"] + raw["contacts_gb"]
            cols["n_sliding"] = raw["sliding"]
        if "max_overlap" in raw:
            cols["max_overlap"] = raw["max_overlap"]
            cols["energy_residual"] = raw["energy_residual"]
            cols["work_in"] = raw["work_in"]
            cols["dissipated"] = raw["dissipated"]
        return pl.DataFrame(cols)

    def _drain(self) -> None:
        if not self._sim.n_recorded():
            return
        raw = self.recorded(clear=True)
        if raw.height:
            self._series.append(self._raw_to_frame({k: raw[k].to_numpy() for k in raw.columns}))

    def timeseries(self) -> pl.DataFrame:
        """The recorded time series (schema: see :data:`TIMESERIES_COLUMNS`), from its start or
        from the first row :meth:`forget_timeseries` kept."""
        self._drain()
        if not self._series:
            return self._raw_to_frame({k: np.empty(0) for k in self._recorded_names()})
        df = pl.concat(self._series)
        self._series = [df]
        return df

    def forget_timeseries(self, rows: int) -> None:
        """Drop the first ``rows`` rows of :meth:`timeseries` (an integer >= 0): a long run that
        stores its series as it goes (``granfault run fault``) keeps in memory only the rows it
        still needs, not the whole run. :meth:`slips` then sees only the rows kept."""
        rows = checks.integer("rows", rows, ge=0)
        if rows:
            self._series = [self.timeseries().slice(rows)]

    def _recorded_names(self) -> list[str]:
        return ["time"] + [q for g in self.params.record for q in RECORD_GROUPS[g]]

    def slips(self, **criterion: Any) -> pl.DataFrame:
        """Slip catalogue of the run so far (:func:`granfault.fault.slips.detect_slips`)."""
        from granfault.fault.slips import detect_slips

        criterion.setdefault("drive_velocity", self.params.v_drive if self.params.v_drive > 0 else 0.01)
        return detect_slips(self.timeseries(), **criterion)

    # -- running (timed: the wall time is an error indicator's companion) ------------------
    def run(self, *, until: float) -> int:
        t0 = time.perf_counter()
        try:
            return super().run(until=until)
        finally:
            self.wall_seconds = getattr(self, "wall_seconds", 0.0) + time.perf_counter() - t0

    def steps(self, n: int) -> None:
        t0 = time.perf_counter()
        try:
            super().steps(n)
        finally:
            self.wall_seconds = getattr(self, "wall_seconds", 0.0) + time.perf_counter() - t0

    # -- controls -----------------------------------------------------------------------
    def gap(self) -> float:
        """Distance between the plates' reference points along z."""
        return self.body(TOP).pos[2] - self.body(BOTTOM).pos[2]

    def set_pressure(self, pressure: float) -> None:
        """Change P0 from now on (the top plate's vertical load)."""
        if not (math.isfinite(pressure) and pressure > 0):
            raise InvalidParameterError(f"invalid parameter `pressure`: must be > 0, got {pressure}")
        law = self.law(TOP, "z")
        if not isinstance(law, Free):
            raise InvalidParameterError("invalid parameter `pressure`: the top plate's z is not free")
        self.set_law(TOP, "z", replace(law, force=-pressure * self.params.area))

    def set_drive_velocity(self, v: float) -> None:
        """Change V from now on; the spring's far end continues from where it is."""
        if not (math.isfinite(v) and v >= 0):
            raise InvalidParameterError(f"invalid parameter `v`: the drive velocity must be >= 0, got {v}")
        self.set_spring_velocity(TOP, "x", v)

    def shear_stress(self) -> float:
        """σ = spring force / (Lx Ly) now."""
        law = self.law(TOP, "x")
        s = law.spring if isinstance(law, Free) else None
        if s is None or s.anchor is None:
            raise InvalidParameterError("the top plate's x has no drive spring")
        return s.k * (s.anchor + s.velocity * (self.time - s.t_ref) - self.body(TOP).pos[0]) / self.params.area

    def error_indicators(self) -> ErrorIndicators:
        """The run's error indicators (:class:`ErrorIndicators`): the energy balance residual
        (absolute and relative to max(|W|, D, |E0|)) and the largest overlap at the last step."""
        books = self.energy_books()
        rel = books.residual / books.scale if books.scale > 0 else 0.0
        return ErrorIndicators(energy_residual=books.residual, energy_residual_relative=rel,
                               work_in=books.work_in, dissipated=books.dissipated,
                               max_overlap=self.stats().max_overlap, wall_seconds=getattr(self, "wall_seconds", 0.0))

    def metadata(self) -> dict[str, Any]:
        """Run metadata for tables: parameters, seed, preparation facts, state, error indicators."""
        return {"scene": "fault", "params": asdict(self.params), "seed": self.params.seed,
                "preparation": self.preparation, "time": self.time, "step": self.step,
                "error_indicators": asdict(self.error_indicators()), "instruction_set": self.instruction_set}

    def _extra_state(self) -> dict[str, Any]:
        self._drain()
        return super()._extra_state()

    def clone(self) -> Fault:
        self._drain()
        new = super().clone()
        new._series = list(self._series)
        return new

    @classmethod
    def restore(cls, data: bytes, params: FaultParams, preparation: dict[str, Any], *,
                series: pl.DataFrame | None = None, threads: int = 1) -> Fault:
        """A fault from saved state bytes and its parameters (what ``granfault resume`` uses).

        ``series`` is the time series recorded before the save that the fault holds (``granfault
        resume``: the rows from the slip detection's restart row on); recording continues after it.
        """
        obj = cls._from_engine_bytes(data, threads)
        obj.params = params
        obj.preparation = preparation
        obj._start_recorder()
        if series is not None and len(series):
            obj._series = [series]
        return obj


def params_from_dict(d: dict[str, Any]) -> FaultParams:
    """Inverse of ``dataclasses.asdict`` for :class:`FaultParams` (tuples restored)."""
    d = dict(d)
    if "record" in d:
        d["record"] = tuple(d["record"])
    return FaultParams(**d)
