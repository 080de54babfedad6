"""Trajectory frames on request: write a :class:`~granfault.system.System` to LAMMPS dump or extended XYZ.

A :class:`FrameWriter` turns the current state of a system into one frame of a file that OVITO,
ParaView (through its LAMMPS / XYZ readers) and ASE open; :func:`run_with_frames` advances a system
to a time while writing a frame every ``every`` time units (or ``every_steps`` steps).

Conventions (those of :mod:`granfault.interop.lammps`):

* atom ids are ``1..N`` in the system's sphere order (grains first, then the spheres of body 0,
  body 1, ...); the order never changes during a run, so an id names the same sphere in every frame;
* atom type 1 = free grain, ``2 + b`` = sphere of rigid body ``b``;
* box: x in ``[0, lx]``, y in ``[0, ly]`` (periodic), z fixed: ``z_range`` if given, else the
  spheres' extent ± ``z_margin`` in each frame; x and y are wrapped into the periodic box
  (``wrap=True``, default; grains already are, body spheres follow the plates out of it);
* floats are written with 17 significant digits: a reader gets granfault's doubles back exactly.

Units are granfault's: lengths [d], time [sqrt(m/k_d)], velocities [d/time], angular velocities
[1/time], forces [m d/time^2], torques [m d^2/time^2], masses [m].

Example
-------
A gas of 27 grains, a frame every 0.5 time units from t = 0 to t = 2 (5 frames)::

    >>> import numpy as np, granfault as gf, tempfile, os
    >>> from granfault.interop.frames import FrameWriter, run_with_frames
    >>> g = (np.arange(3) + 0.5) * 1.5
    >>> pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    >>> sim = gf.System(pos, lx=4.5, ly=4.5, velocities=np.full((27, 3), 0.1))
    >>> path = os.path.join(tempfile.mkdtemp(), "gas.dump")
    >>> with FrameWriter(path, every=0.5, fields=("positions", "radii", "velocities")) as w:
    ...     run_with_frames(sim, until=2.0, writer=w)
    5
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.interop.io import write_extxyz, write_lammps_dump

__all__ = ["FIELDS", "FORMATS", "FrameWriter", "run_with_frames"]

FORMATS = ("lammps-dump", "extxyz")
"""Frame formats: LAMMPS text dump (``dump custom`` layout, OVITO / ParaView) and extended XYZ."""

FIELDS = ("positions", "radii", "velocities", "omegas", "forces", "torques", "masses", "bodies")
"""Per-sphere fields a frame may hold. ``positions`` is always written; ``radii`` always in a dump
(OVITO's particle radius). Column names: dump ``x y z radius vx vy vz omegax omegay omegaz fx fy fz
torque[1..3] mass body``; extended XYZ ``pos radius velo omega forces torque mass body``.
``bodies`` is the body index of each sphere (-1 for grains); the atom type (1 + body + 1) is always
written."""

DEFAULT_FIELDS = ("positions", "radii", "velocities")


def _check_every(every, every_steps):
    if (every is None) == (every_steps is None):
        raise InvalidParameterError(
            "invalid parameter `every`: give exactly one of every= (time units) or every_steps= (steps), "
            f"got every={every!r}, every_steps={every_steps!r}")
    if every is not None:
        if isinstance(every, bool) or not isinstance(every, (int, float, np.integer, np.floating)):
            raise InvalidTypeError(f"invalid argument `every`: expected a number of time units, got {every!r}")
        if not (math.isfinite(every) and every > 0):
            raise InvalidParameterError(f"invalid parameter `every`: the frame interval must be > 0 time units, "
                                        f"got {every!r}")
        return float(every), None
    if isinstance(every_steps, bool) or not isinstance(every_steps, (int, np.integer)) or every_steps < 1:
        raise InvalidParameterError(
            f"invalid parameter `every_steps`: expected an integer >= 1 (steps between frames), got {every_steps!r}")
    return None, int(every_steps)


class FrameWriter:
    """Writes frames of a system to one file, on request.

    Parameters
    ----------
    path : str or PathLike
        Output file; overwritten at the first frame, then appended to (one file, many frames —
        OVITO and ``ase.io.read(path, index=":")`` read all of them).
    format : {"lammps-dump", "extxyz"}
        ``"lammps-dump"`` (default): LAMMPS text dump, ``ITEM: TIME`` and ``ITEM: TIMESTEP`` per frame;
        ``"extxyz"``: extended XYZ with ``Time=`` and ``Step=`` in the comment line.
    fields : sequence of str
        Which per-sphere fields to write, from :data:`FIELDS` (default ``("positions", "radii",
        "velocities")``). Ids and types are always written.
    every : float, optional
        Interval between frames for :func:`run_with_frames`, in time units [sqrt(m/k_d)].
    every_steps : int, optional
        The interval in time steps instead (give exactly one of ``every`` and ``every_steps``;
        if neither is given the writer only writes when :meth:`write` is called, default).
    grains_only : bool
        Write only the free grains (default False: grains and the spheres of every body).
    z_range : (zlo, zhi), optional
        Fixed z extent of the box [d] (default None: the spheres' extent ± ``z_margin`` per frame).
    z_margin : float
        Margin [d] around the spheres' z extent when ``z_range`` is None (default 1.0).
    wrap : bool
        Wrap x and y into ``[0, lx)``, ``[0, ly)`` (default True).

    Use it as a context manager (or call :meth:`close`): the file stays open between frames and is
    flushed after each one, so a viewer can open it while the run goes on.

    Example
    -------
    One extended-XYZ frame of a system, read back with ASE::

        >>> import numpy as np, granfault as gf, tempfile, os, ase.io
        >>> sim = gf.System(np.array([[1.0, 1.0, 1.0], [2.5, 1.0, 1.0]]), lx=4, ly=4)
        >>> path = os.path.join(tempfile.mkdtemp(), "two.xyz")
        >>> with FrameWriter(path, format="extxyz", fields=("positions", "radii")) as w:
        ...     w.write(sim)
        >>> ase.io.read(path).get_positions()[1].tolist()
        [2.5, 1.0, 1.0]
    """

    def __init__(self, path: str | os.PathLike, *, format: str = "lammps-dump",
                 fields: Sequence[str] = DEFAULT_FIELDS, every: float | None = None,
                 every_steps: int | None = None, grains_only: bool = False,
                 z_range: tuple[float, float] | None = None, z_margin: float = 1.0, wrap: bool = True):
        if not isinstance(path, (str, os.PathLike)):
            raise InvalidTypeError(f"invalid argument `path`: expected a file name, got {type(path).__name__}")
        if format not in FORMATS:
            raise InvalidParameterError(f"invalid parameter `format`: choose one of {list(FORMATS)}, got {format!r}")
        if isinstance(fields, str):
            raise InvalidTypeError(f"invalid argument `fields`: expected a sequence of names such as "
                                   f"('positions', 'radii'), got the string {fields!r}")
        fields = tuple(fields)
        unknown = [f for f in fields if f not in FIELDS]
        if unknown:
            raise InvalidParameterError(f"invalid parameter `fields`: unknown {unknown}; choose from {list(FIELDS)}")
        if every is not None or every_steps is not None:
            self.every, self.every_steps = _check_every(every, every_steps)
        else:
            self.every, self.every_steps = None, None
        if z_range is not None:
            lo, hi = (float(v) for v in z_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise InvalidParameterError(f"invalid parameter `z_range`: need finite zlo < zhi, got {z_range!r}")
            z_range = (lo, hi)
        if not (math.isfinite(z_margin) and z_margin >= 0):
            raise InvalidParameterError(f"invalid parameter `z_margin`: must be >= 0 (in d), got {z_margin!r}")
        self.path = Path(path)
        self.format = format
        self.fields = ("positions",) + tuple(f for f in dict.fromkeys(fields) if f != "positions")
        if format == "lammps-dump" and "radii" not in self.fields:
            self.fields += ("radii",)
        self.grains_only = bool(grains_only)
        self.z_range = z_range
        self.z_margin = float(z_margin)
        self.wrap = bool(wrap)
        self.frames_written = 0
        self._fh = None
        self._n: int | None = None

    # -- file handling ------------------------------------------------------------------
    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Close the file (a later :meth:`write` appends to it)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def _handle(self):
        if self._fh is None:
            self._fh = open(self.path, "a" if self.frames_written else "w", encoding="utf-8")
        return self._fh

    # -- one frame ------------------------------------------------------------------------
    def arrays(self, sim) -> dict[str, Any]:
        """The frame's data as numpy arrays (what :meth:`write` writes): ``ids``, ``types``, ``box``
        ``(lx, ly, zlo, zhi)``, ``time``, ``step`` and one array per field."""
        g = self.grains_only
        pos = np.array(sim.positions(grains_only=g), dtype=np.float64)
        n = len(pos)
        if self._n is not None and n != self._n:
            raise InvalidParameterError(f"invalid parameter `sim`: this writer's frames have {self._n} spheres, "
                                        f"the system has {n}; use one writer per system")
        cfg = sim.config
        lx, ly = float(cfg["lx"]), float(cfg["ly"])
        if self.wrap:
            pos[:, 0] = np.mod(pos[:, 0], lx)
            pos[:, 1] = np.mod(pos[:, 1], ly)
            pos[:, 0][pos[:, 0] >= lx] = 0.0  # mod can round up to the period itself
            pos[:, 1][pos[:, 1] >= ly] = 0.0
        bodies = sim.sphere_bodies()[:n]
        if self.z_range is not None:
            zlo, zhi = self.z_range
        else:
            zlo = float(pos[:, 2].min()) - self.z_margin if n else 0.0
            zhi = float(pos[:, 2].max()) + self.z_margin if n else 1.0
            if zhi <= zlo:
                zhi = zlo + 1.0
        out: dict[str, Any] = {"ids": np.arange(1, n + 1, dtype=np.int64), "types": np.where(bodies < 0, 1, bodies + 2),
                               "box": (lx, ly, zlo, zhi), "time": float(sim.time), "step": int(sim.step),
                               "positions": pos}
        getters = {"radii": sim.radii, "velocities": sim.velocities, "omegas": sim.omegas, "forces": sim.forces,
                   "torques": sim.torques, "masses": sim.masses}
        for f in self.fields:
            if f in getters:
                out[f] = np.asarray(getters[f](grains_only=g), dtype=np.float64)
            elif f == "bodies":
                out[f] = bodies.astype(np.int64)
        return out

    def write(self, sim) -> None:
        """Write the current state of ``sim`` (a :class:`~granfault.system.System`) as one frame."""
        a = self.arrays(sim)
        extra = {k: a[k] for k in ("torques", "masses", "bodies") if k in a}
        names = {"torques": "torque", "masses": "mass", "bodies": "body"}
        props = {names[k]: v for k, v in extra.items()}
        fh = self._handle()
        if self.format == "lammps-dump":
            write_lammps_dump(fh, step=a["step"], time=a["time"], box=a["box"], ids=a["ids"], types=a["types"],
                              positions=a["positions"], radii=a["radii"], velocities=a.get("velocities"),
                              omegas=a.get("omegas"), forces=a.get("forces"), properties=props)
        else:
            write_extxyz(fh, box=a["box"], positions=a["positions"], types=a["types"], radii=a.get("radii"),
                         velocities=a.get("velocities"), omegas=a.get("omegas"), forces=a.get("forces"),
                         properties=props, time=a["time"], step=a["step"])
        fh.flush()
        self._n = len(a["positions"])
        self.frames_written += 1

    def __repr__(self) -> str:
        every = f"every={self.every}" if self.every is not None else f"every_steps={self.every_steps}"
        return (f"FrameWriter({str(self.path)!r}, format={self.format!r}, fields={self.fields}, {every}, "
                f"frames_written={self.frames_written})")


def _steps_until(sim, until: float) -> int:
    """Steps ``sim.run(until=until)`` would take (the engine's rule: stop within 1e-6 dt)."""
    return max(0, math.ceil((until - sim.time) / sim.dt - 1e-6))


def run_with_frames(sim, *, until: float, writer: FrameWriter, first: bool = True) -> int:
    """Advance ``sim`` to the absolute time ``until`` writing a frame every ``writer.every``.

    Parameters
    ----------
    sim : System
        Any :class:`~granfault.system.System` (a :class:`~granfault.Fault`, a
        :class:`~granfault.ShakenBed` ...); its recorders keep recording as usual.
    until : float
        Absolute end time [sqrt(m/k_d)], as for :meth:`System.run` (whole steps, stops at the
        first t >= until).
    writer : FrameWriter
        Where and what to write; its ``every`` (time units) or ``every_steps`` sets the interval.
    first : bool
        Also write the state at the start (default True).

    With ``every``, frames are written at the first steps with t >= t0 + k·every (k = 1, 2, ...; within
    1e-6 dt, the rule of :meth:`System.run`);
    with ``every_steps``, at steps that are multiples of it (counted from the system's step 0).
    The state at ``until`` is always written, so the last interval may be shorter.
    Returns the number of frames written by this call.

    Example: at t = 0, ``every=0.5, until=2.0`` writes frames at t = 0, 0.5, 1, 1.5, 2 (5 frames).
    """
    if not isinstance(writer, FrameWriter):
        raise InvalidTypeError(f"invalid argument `writer`: expected a granfault.interop.frames.FrameWriter, "
                               f"got {type(writer).__name__}")
    if writer.every is None and writer.every_steps is None:
        raise InvalidParameterError("invalid parameter `writer`: it has no interval; build it with every= "
                                    "(time units) or every_steps= (steps)")
    if (isinstance(until, bool) or not isinstance(until, (int, float, np.integer, np.floating))
            or not math.isfinite(until)):
        raise InvalidParameterError(f"invalid parameter `until`: expected a finite end time, got {until!r}")
    until = float(until)
    written = 0
    if first:
        writer.write(sim)
        written += 1
    # run(until=...) stops within 1e-6 dt of ``until`` (time is a sum of dt's): "done" means
    # that a run toward ``until`` takes no step
    if writer.every is not None:
        t0, k = sim.time, 1
        while True:
            target = min(until, t0 + k * writer.every)
            k += 1
            if sim.run(until=target) == 0:
                if target >= until:
                    break
                continue  # every shorter than dt: no step for this frame
            writer.write(sim)
            written += 1
    else:
        n = writer.every_steps
        while True:
            left = _steps_until(sim, until)
            if left == 0:
                break
            sim.steps(min(n - sim.step % n, left))
            writer.write(sim)
            written += 1
    return written
    return written
