"""LAMMPS interop: data files in and out, and the LAMMPS input script of a fault.

Running ``lmp`` and parsing its log is the benchmarks' business (``benches/lammps_runner.py``).

Everything here takes and returns plain numpy arrays, so it works without the native engine.
Units are granfault's (grain mass m = 1, diameter d = 1), run in LAMMPS ``units lj``.

Conventions
-----------
Atom types: 1 = free grain, ``2 + b`` = sphere of rigid body ``b`` (``body_ids`` of -1 and b).
Sphere data files store diameter and density; LAMMPS recovers the mass as
``density * (4 pi / 3) r^3``. :func:`write_data` picks the density (within 2 ulp of
``m / (pi/6 d^3)``) for which that product gives back the mass exactly; where no float density
does (about 1 mass in 10 for random values, never for m = 1, d = 1) the mass comes back 1 ulp off,
which is also the mass LAMMPS uses.

Contact law of LAMMPS ``pair_style gran/hooke/history kn kt gamma_n gamma_t xmu dampflag``
(checked in its ``PairGranHookeHistory::compute``):

* normal force ``kn delta - m_eff gamma_n v_n``: ``gamma_n`` is a damping rate per unit
  effective mass (1/time); :func:`gamma_n_from_restitution` converts a restitution coefficient;
* tangential force ``-(kt xi + m_eff gamma_t v_t)`` with the shear displacement ``xi``
  accumulated as ``v_t dt`` and projected onto the contact plane each step, capped at
  ``mu |F_n|`` where ``F_n`` includes the damping term;
* ``m_eff = m_i m_j / (m_i + m_j)``, where a sphere of a ``fix rigid`` body counts with the
  mass of the whole body, and a sphere in the group of ``fix freeze`` makes
  ``m_eff`` = the other particle's mass (infinitely heavy wall). So in the fault script a
  grain touching the frozen bottom plate has ``m_eff = m_grain`` and a grain touching the
  top plate has ``m_eff = m_grain M_top / (m_grain + M_top)``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from granfault.contact import LAWS, gamma_n
from granfault.errors import InvalidParameterError, InvalidTypeError

__all__ = [
    "demo_fault",
    "export_system",
    "fault_input_script",
    "gamma_n_from_restitution",
    "read_data",
    "system_from_data",
    "write_data",
]

GRAIN_TYPE = 1
"""LAMMPS atom type of free grains; spheres of rigid body ``b`` have type ``2 + b``."""

# ---------------------------------------------------------------------------------------------
# array checks


def _array(name, value, shape, dtype=float):
    """``value`` as a numpy array of ``dtype`` with ``shape`` (``None`` = any length)."""
    arr = np.asarray(value)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InvalidTypeError(f"{name} must have shape {want}, got {arr.shape}; pass one row per sphere")
    if dtype is int:
        if arr.size and not np.issubdtype(arr.dtype, np.integer):
            raise InvalidTypeError(f"{name} must be an integer array, got dtype {arr.dtype}")
        return arr.astype(np.int64)
    arr = arr.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"{name} has non-finite entries; all values must be finite")
    return arr


def _per_sphere(name, value, n, cols=None, dtype=float):
    """Array of ``n`` rows (and ``cols`` columns if given) named ``name``."""
    shape = (n,) if cols is None else (n, cols)
    return _array(name, value, shape, dtype)


def _box(box):
    """``(lx, ly, zlo, zhi)`` as floats, checked."""
    if len(box) != 4:
        raise InvalidTypeError(f"box must be (lx, ly, zlo, zhi), got {box!r}")
    lx, ly, zlo, zhi = (float(v) for v in box)
    if not (lx > 0 and ly > 0 and zhi > zlo):
        raise InvalidParameterError(f"box = {box!r} needs lx > 0, ly > 0 and zhi > zlo")
    return lx, ly, zlo, zhi


# ---------------------------------------------------------------------------------------------
# data files


def _sphere_volume_lammps(radii):
    """``(4 pi / 3) r^3`` evaluated in the order LAMMPS's ``AtomVecSphere`` uses."""
    return 4.0 * math.pi / 3.0 * radii * radii * radii


def _exact_density(masses, radii):
    """Densities whose LAMMPS mass ``density * (4 pi/3) r^3`` equals ``masses`` when possible.

    Starts from ``m / V`` and tries the neighbouring floats up to 2 ulp away; where none
    reproduces ``m`` exactly the plain quotient (off by at most 1 ulp in the mass) is kept.
    """
    volume = _sphere_volume_lammps(radii)
    best = masses / volume
    found = best * volume == masses
    for direction in (np.inf, -np.inf):
        candidate = masses / volume
        for _ in range(2):
            candidate = np.nextafter(candidate, direction)
            hit = ~found & (candidate * volume == masses)
            best = np.where(hit, candidate, best)
            found |= hit
    return best


def write_data(path, *, positions, radii, masses, body_ids, box, velocities=None, omegas=None,
               title="granfault data file: type 1 = free grains, type 2+b = spheres of rigid body b"):
    """Write a LAMMPS data file, ``atom_style sphere``.

    Parameters
    ----------
    path : str or PathLike
        File to write (overwritten).
    positions : array (N, 3)
        Sphere centres [d]. x and y may lie outside the periodic box (LAMMPS wraps them);
        z must lie in ``[zlo, zhi]`` since z is a fixed boundary.
    radii : array (N,)
        Radii [d], > 0. Written as the diameter column.
    masses : array (N,)
        Masses [m], > 0. Written as the density column ``m / (pi/6 diameter^3)``.
    body_ids : int array (N,)
        -1 for a free grain, ``b >= 0`` for a sphere of rigid body ``b``. Atom type is
        ``1`` for grains and ``2 + b`` for body ``b``; ``2 + max(b)`` types are declared.
    box : (lx, ly, zlo, zhi)
        Box lengths [d] in the periodic x and y (from 0) and the z bounds [d].
    velocities, omegas : array (N, 3), optional
        Velocities [d/time] and angular velocities [1/time]. If either is given a
        ``Velocities`` section is written (the other filled with zeros).
    title : str
        First line of the file.

    Atom ids are ``1..N`` in array order. Floats are written with 17 significant digits, so
    everything reads back bit for bit, masses exactly or within 1 ulp (see :func:`_exact_density`).

    Example
    -------
    Two unit grains above a one-sphere wall (rigid body 0, type 2)::

        >>> import os, tempfile
        >>> path = os.path.join(tempfile.mkdtemp(), "tiny.data")
        >>> write_data(path, positions=[[1, 1, 1.0], [2.5, 1, 1.0], [1, 1, 0.0]], radii=[0.5] * 3,
        ...            masses=[1.0] * 3, body_ids=[-1, -1, 0], box=(4.0, 4.0, -1.0, 3.0))
        >>> print(open(path).read().splitlines()[11])    # id type diameter density x y z
        1 1 1 1.9098593171027443 1 1 1
    """
    pos = _array("positions", positions, (None, 3))
    n = len(pos)
    rad = _per_sphere("radii", radii, n)
    mass = _per_sphere("masses", masses, n)
    body = _per_sphere("body_ids", body_ids, n, dtype=int)
    lx, ly, zlo, zhi = _box(box)
    if np.any(rad <= 0) or np.any(mass <= 0):
        raise InvalidParameterError("radii and masses must all be > 0")
    if np.any(body < -1):
        raise InvalidParameterError("body_ids must be -1 (free grain) or a body index >= 0")
    if np.any((pos[:, 2] < zlo) | (pos[:, 2] > zhi)):
        raise InvalidParameterError(
            f"positions: some z lie outside [zlo, zhi] = [{zlo!r}, {zhi!r}]; enlarge the box in z")
    vel = None if velocities is None else _per_sphere("velocities", velocities, n, 3)
    omg = None if omegas is None else _per_sphere("omegas", omegas, n, 3)

    types = np.where(body < 0, GRAIN_TYPE, body + 2)
    ntypes = int(body.max()) + 2 if n and body.max() >= 0 else 1
    ids = np.arange(1, n + 1)
    density = _exact_density(mass, rad)
    title = " ".join(str(title).split())
    with open(path, "w", encoding="ascii") as fh:
        fh.write(f"{title}\n\n{n} atoms\n{ntypes} atom types\n\n")
        fh.write(f"0 {lx!r} xlo xhi\n0 {ly!r} ylo yhi\n{zlo!r} {zhi!r} zlo zhi\n\n")
        fh.write("Atoms # sphere\n\n")
        atoms = np.column_stack([ids, types, 2.0 * rad, density, pos]).astype(object)
        np.savetxt(fh, atoms, fmt=["%d", "%d"] + ["%.17g"] * 5)
        if vel is not None or omg is not None:
            vel = np.zeros((n, 3)) if vel is None else vel
            omg = np.zeros((n, 3)) if omg is None else omg
            fh.write("\nVelocities\n\n")
            rows = np.column_stack([ids, vel, omg]).astype(object)
            np.savetxt(fh, rows, fmt=["%d"] + ["%.17g"] * 6)


_HEADER_PATTERNS = {
    "atoms": re.compile(r"^\s*(\d+)\s+atoms\s*$"),
    "atom types": re.compile(r"^\s*(\d+)\s+atom\s+types\s*$"),
    "x": re.compile(r"^\s*(\S+)\s+(\S+)\s+xlo\s+xhi\s*$"),
    "y": re.compile(r"^\s*(\S+)\s+(\S+)\s+ylo\s+yhi\s*$"),
    "z": re.compile(r"^\s*(\S+)\s+(\S+)\s+zlo\s+zhi\s*$"),
    "tilt": re.compile(r"^\s*\S+\s+\S+\s+\S+\s+xy\s+xz\s+yz\s*$"),
}


def _split_sections(lines):
    """Header lines and ``{section name: (style hint, data lines)}`` of a data file."""
    header, sections, current = [], {}, None
    for raw in lines[1:]:  # the first line is the title
        text, _, comment = raw.partition("#")
        text = text.strip()
        if not text:
            continue
        if text[0].isalpha():
            current = []
            sections[text] = (comment.strip(), current)
        elif current is None:
            header.append(text)
        else:
            current.append(text)
    return header, sections


def _parse_header(header, path):
    """Atom count, type count and the box bounds ``(3, 2)`` from the header lines."""
    found = {}
    for line in header:
        for key, pattern in _HEADER_PATTERNS.items():
            match = pattern.match(line)
            if match:
                found[key] = match.groups()
    if "tilt" in found:
        raise InvalidParameterError(f"{path}: triclinic boxes are not supported (xy xz yz line)")
    missing = [k for k in ("atoms", "x", "y", "z") if k not in found]
    if missing:
        raise InvalidParameterError(f"{path}: header lacks {', '.join(missing)}; not a LAMMPS data file?")
    bounds = np.array([[float(v) for v in found[k]] for k in ("x", "y", "z")])
    ntypes = int(found["atom types"][0]) if "atom types" in found else None
    return int(found["atoms"][0]), ntypes, bounds


def _table(lines, n, name, path):
    """``n`` whitespace-separated numeric rows as a float array."""
    if len(lines) != n:
        raise InvalidParameterError(f"{path}: section {name} has {len(lines)} lines, expected {n}")
    rows = [line.split() for line in lines]
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise InvalidParameterError(f"{path}: section {name} has rows of different lengths {sorted(widths)}")
    return np.array(rows, dtype=np.float64).reshape(n, widths.pop())


def read_data(path):
    """Read a LAMMPS data file of ``atom_style sphere`` (ours or LAMMPS's ``write_data``).

    Returns a dict, rows sorted by atom id:

    ``ids`` int (N,); ``types`` int (N,); ``body_ids`` int (N,) = ``type - 2`` for types >= 2
    and -1 for type 1 (granfault's convention); ``positions`` (N, 3) [d] as stored (wrapped if
    LAMMPS wrote it); ``images`` int (N, 3) or None; ``radii`` (N,) [d]; ``masses`` (N,) [m],
    computed from diameter and density as LAMMPS does; ``velocities``, ``omegas`` (N, 3) or
    None without a Velocities section; ``box`` = ``(lx, ly, zlo, zhi)``; ``bounds`` (3, 2)
    ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]``; ``ntypes`` (declared atom types).

    Other sections (Masses, Pair Coeffs ...) are skipped. Raises InvalidParameterError for
    another atom style, a triclinic box or a malformed file.

    Parameters
    ----------
    path : str or PathLike
        The data file.

    Example
    -------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "tiny.data")
    >>> write_data(path, positions=[[1, 1, 1.0], [1, 1, 0.0]], radii=[0.5, 0.5], masses=[1.0, 1.0],
    ...            body_ids=[-1, 0], box=(4.0, 4.0, -1.0, 3.0))
    >>> d = read_data(path)
    >>> d["types"].tolist(), d["body_ids"].tolist(), d["masses"].tolist(), d["box"]
    ([1, 2], [-1, 0], [1.0, 1.0], (4.0, 4.0, -1.0, 3.0))
    """
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    header, sections = _split_sections(lines)
    natoms, ntypes, bounds = _parse_header(header, path)
    if "Atoms" not in sections:
        raise InvalidParameterError(f"{path}: no Atoms section")
    style, atom_lines = sections["Atoms"]
    if style and style.split()[0] != "sphere":
        raise InvalidParameterError(f"{path}: Atoms section is '# {style}', only 'sphere' is supported")
    atoms = _table(atom_lines, natoms, "Atoms", path)
    if atoms.shape[1] not in (7, 10):
        raise InvalidParameterError(
            f"{path}: Atoms rows have {atoms.shape[1]} columns; sphere style has 7 "
            "(id type diameter density x y z) or 10 (with image flags)")
    order = np.argsort(atoms[:, 0], kind="stable")
    atoms = atoms[order]
    radii = 0.5 * atoms[:, 2]
    types = atoms[:, 1].astype(np.int64)
    out = {
        "ids": atoms[:, 0].astype(np.int64),
        "types": types,
        "body_ids": np.where(types >= 2, types - 2, -1),
        "positions": atoms[:, 4:7].copy(),
        "images": atoms[:, 7:10].astype(np.int64) if atoms.shape[1] == 10 else None,
        "radii": radii,
        "masses": atoms[:, 3] * _sphere_volume_lammps(radii),
        "velocities": None,
        "omegas": None,
        "box": (float(bounds[0, 1] - bounds[0, 0]), float(bounds[1, 1] - bounds[1, 0]), float(bounds[2, 0]),
                float(bounds[2, 1])),
        "bounds": bounds,
        "ntypes": ntypes,
    }
    if "Velocities" in sections:
        vel = _table(sections["Velocities"][1], natoms, "Velocities", path)
        if vel.shape[1] != 7:
            raise InvalidParameterError(
                f"{path}: Velocities rows have {vel.shape[1]} columns, sphere style has 7 (id vx vy vz wx wy wz)")
        vel = vel[np.argsort(vel[:, 0], kind="stable")]
        if not np.array_equal(vel[:, 0], atoms[:, 0]):
            raise InvalidParameterError(f"{path}: Velocities ids do not match Atoms ids")
        out["velocities"] = vel[:, 1:4].copy()
        out["omegas"] = vel[:, 4:7].copy()
    return out


# ---------------------------------------------------------------------------------------------
# contact parameters


def gamma_n_from_restitution(kn, m_eff, restitution):
    """LAMMPS ``gamma_n`` [1/time] for stiffness ``kn``, a pair of mass ``m_eff`` and restitution ``restitution``.

    For ``m_eff x'' = -kn x - m_eff gamma_n x'`` the restitution coefficient is
    ``e = exp(-pi beta / sqrt(kn/m_eff - beta^2))`` with ``beta = gamma_n / 2``, hence
    ``gamma_n = 2 sqrt(kn / m_eff) (-ln e) / sqrt(pi^2 + ln^2 e)``.

    Parameters
    ----------
    kn : float > 0, normal stiffness [m / time^2]
    m_eff : float > 0, effective mass of the pair [m] (0.5 for two grains of mass 1)
    restitution : float in (0, 1]

    The order (kn, m_eff, restitution) is that of :func:`granfault.contact.gamma_n` and
    :func:`granfault.contact.contact_time`.

    Because LAMMPS damps per unit effective mass, a grain hitting the frozen plate
    (``m_eff`` = 1) with the same ``gamma_n`` has a lower restitution than two grains.
    The formula is the continuous-time one: with ~10-15 steps per contact (dt = 5e-3,
    kn = 2000) LAMMPS's velocity Verlet, which damps with the half-step velocity, gives
    e = 0.82-0.84 for a target of 0.8 (measured 0.8247 for a grain on the frozen plate).

    Example
    -------
    Two unit grains (m_eff = 0.5), granfault's k_n = 2000 and e = 0.8::

        >>> round(gamma_n_from_restitution(2000.0, 0.5, 0.8), 4)
        8.9619
    """
    if kn <= 0 or m_eff <= 0:
        raise InvalidParameterError(f"kn = {kn!r} and m_eff = {m_eff!r} must be > 0")
    return gamma_n(kn, m_eff, restitution)


# ---------------------------------------------------------------------------------------------
# input script

THERMO_COLUMNS = {
    "Step": "step",
    "Time": "time",
    "v_xtop": "top-plate centre-of-mass x (unwrapped) [d]",
    "v_ztop": "top-plate centre-of-mass z [d]",
    "v_vxtop": "top-plate centre-of-mass vx [d/time]",
    "v_fspring": "drive spring force k_drive (v_drive t - (x - x0)) [m d/time^2]",
    "v_ncontact": "number of touching sphere pairs (plate-internal pairs excluded)",
}
"""Thermo columns printed by :func:`fault_input_script` (LAMMPS header names)."""


def _quote(path):
    """A path as a LAMMPS word (double-quoted when it has spaces)."""
    text = str(path)
    if '"' in text:
        raise InvalidParameterError(f"file name {text!r} must not contain double quotes")
    return f'"{text}"' if any(c.isspace() for c in text) else text


def _num(value):
    """A float as an exact LAMMPS literal."""
    return repr(float(value))


def fault_input_script(data_file, *, steps, dt, kn, kt, gamma_n, gamma_t, mu, pressure, lx, ly,
                       k_drive, v_drive, top_body=1, bottom_body=0, thermo_every=100, skin=0.3,
                       top_moves_in_y=True, dump_every=0, dump_file="dump.fault",
                       final_data_file=None, law="hooke"):
    """A LAMMPS input script that shears the gouge of ``data_file`` between two plates.

    Parameters
    ----------
    data_file : str or PathLike
        Data file written by :func:`write_data` (types 1 = grains, 2 + b = body b).
    steps : int > 0
        Time steps to run.
    dt : float > 0
        Time step [time] (granfault: 5e-3).
    kn, kt : float >= 0
        Normal and tangential contact stiffness [m/time^2] (granfault: 2000 and 2/7 kn).
    gamma_n, gamma_t : float >= 0
        LAMMPS damping rates per unit effective mass [1/time]: the normal damping force is
        ``m_eff gamma_n v_n`` (see :func:`gamma_n_from_restitution`); ``dampflag`` is 1.
    mu : float >= 0
        Friction coefficient (granfault: 0.2).
    law : "hooke" (default: ``gran/hooke/history``) or "hertz" (``gran/hertz/history``, the same
        six numbers; every term scaled by sqrt(δ R_i R_j/(R_i + R_j)), as granfault's
        Hertz–Mindlin law).
    pressure : float >= 0
        Normal stress on the top plate [m/(d time^2)]: a force ``-pressure lx ly`` along z.
    lx, ly : float > 0
        Periodic box lengths [d], for the pressure force.
    k_drive : float >= 0
        Drive spring stiffness [m/time^2]; the top plate feels ``k_drive (v_drive t - (x - x0))``
        along x, x the plate's centre of mass (unwrapped), x0 its value at the start and t
        LAMMPS's simulation time (0 at the start, as ``read_data`` resets the step).
    v_drive : float
        Drive velocity [d/time].
    top_body, bottom_body : int
        Rigid-body indices of the top and bottom plates (atom types ``2 + b``).
    thermo_every : int > 0
        Steps between thermo lines (columns: :data:`THERMO_COLUMNS`).
    skin : float > 0
        Neighbour-list skin [d] (default 0.3).
    top_moves_in_y : bool
        If False the top plate's y translation is switched off (default True: free in y).
    dump_every : int >= 0
        Steps between frames of a ``dump custom`` to ``dump_file`` (id type x y z radius vx vy
        vz omegax omegay omegaz fx fy fz, 17 digits, sorted by id); 0 = no dump (default).
    dump_file : str or PathLike
        Dump file name (default ``"dump.fault"``; relative to LAMMPS's working directory),
        readable by :func:`granfault.interop.io.read_lammps_dump`.
    final_data_file : str or PathLike, optional
        If given, ``write_data`` the final state there (readable by :func:`read_data`).

    Realisation in LAMMPS: grains are integrated with ``fix nve/sphere``; the bottom plate is
    not integrated, starts at rest and is in ``fix freeze`` (force and torque zeroed, and the
    granular pair style treats it as infinitely heavy); the top plate is one ``fix rigid/nve
    single`` body with ``torque * off off off`` (no rotation), the pressure and spring forces
    being applied with ``fix addforce`` as equal shares on its spheres, so the body's
    centre of mass feels their totals. Pairs inside one plate are excluded from the neighbour
    list. Contacts are counted with ``compute contact/atom`` (sum / 2).

    Example
    -------
    >>> text = fault_input_script("fault.data", steps=1000, dt=5e-3, kn=2000.0, kt=2000.0 * 2 / 7,
    ...                           gamma_n=8.96, gamma_t=0.0, mu=0.2, pressure=1.0, lx=10.0, ly=10.0,
    ...                           k_drive=1.0, v_drive=0.01)
    >>> [line for line in text.splitlines() if line.startswith(("pair_style", "run"))]
    ['pair_style      gran/hooke/history 2000.0 571.4285714285714 8.96 0.0 0.2 1', 'run             1000']
    """
    if law not in LAWS:
        raise InvalidParameterError(f'invalid parameter `law`: {law!r}; LAMMPS runs "hooke" or "hertz"')
    integers = {"steps": (steps, 1), "thermo_every": (thermo_every, 1), "dump_every": (dump_every, 0),
                "top_body": (top_body, 0), "bottom_body": (bottom_body, 0)}
    for name, (value, low) in integers.items():
        if int(value) != value or value < low:
            raise InvalidParameterError(f"{name} = {value!r} must be an integer >= {low}")
    if top_body == bottom_body:
        raise InvalidParameterError("top_body and bottom_body must be different rigid bodies")
    for name, value in {"dt": dt, "lx": lx, "ly": ly, "skin": skin}.items():
        if not value > 0:
            raise InvalidParameterError(f"{name} = {value!r} must be > 0")
    for name, value in {"kn": kn, "kt": kt, "gamma_n": gamma_n, "gamma_t": gamma_t, "mu": mu,
                        "pressure": pressure, "k_drive": k_drive}.items():
        if not value >= 0:
            raise InvalidParameterError(f"{name} = {value!r} must be >= 0")
    if not math.isfinite(v_drive):
        raise InvalidParameterError(f"v_drive = {v_drive!r} must be finite")

    top_type, bottom_type = 2 + int(top_body), 2 + int(bottom_body)
    y_flag = "on" if top_moves_in_y else "off"
    lines = [
        "# granfault fault: grains sheared between a frozen bottom plate and a driven rigid top plate",
        "units           lj",
        "atom_style      sphere",
        "dimension       3",
        "boundary        p p f",
        "newton          off",
        "comm_modify     vel yes",
        f"read_data       {_quote(data_file)}",
        "",
        f"group           grains type {GRAIN_TYPE}",
        f"group           bottom type {bottom_type}",
        f"group           top type {top_type}",
        "",
        f"pair_style      gran/{law}/history {_num(kn)} {_num(kt)} {_num(gamma_n)} {_num(gamma_t)} {_num(mu)} 1",
        "pair_coeff      * *",
        f"neighbor        {_num(skin)} bin",
        f"neigh_modify    delay 0 every 1 check yes exclude type {top_type} {top_type} "
        f"exclude type {bottom_type} {bottom_type}",
        f"timestep        {_num(dt)}",
        "",
        "velocity        bottom set 0.0 0.0 0.0",
        "set             group bottom omega 0.0 0.0 0.0",
        "fix             freeze_bottom bottom freeze",
        "fix             integrate grains nve/sphere",
        "",
        "variable        ntop equal $(count(top))",
        "variable        x0 equal $(xcm(top,x):%.17g)",
        "variable        xtop equal xcm(top,x)",
        "variable        ztop equal xcm(top,z)",
        "variable        vxtop equal vcm(top,x)",
        f"variable        fspring equal {_num(k_drive)}*({_num(v_drive)}*time-(v_xtop-v_x0))",
        "variable        fx_each equal v_fspring/v_ntop",
        f"variable        fz_each equal {_num(-pressure * lx * ly)}/v_ntop",
        "fix             drive top addforce v_fx_each 0.0 v_fz_each",
        "# after addforce, so that fix rigid's setup sums the drive into the first half kick",
        f"fix             plate top rigid/nve single force * on {y_flag} on torque * off off off",
        "",
        "compute         contacts all contact/atom",
        "compute         contact_sum all reduce sum c_contacts",
        "variable        ncontact equal c_contact_sum/2",
        "thermo_style    custom step time v_xtop v_ztop v_vxtop v_fspring v_ncontact",
        "thermo_modify   norm no flush yes format float %.15g",
        f"thermo          {int(thermo_every)}",
    ]
    if dump_every:
        lines += [
            f"dump            frames all custom {int(dump_every)} {_quote(dump_file)} id type x y z radius "
            "vx vy vz omegax omegay omegaz fx fy fz",
            "dump_modify     frames sort id format float %.17g",
        ]
    lines += ["", f"run             {int(steps)}"]
    if final_data_file is not None:
        lines.append(f"write_data      {_quote(final_data_file)}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# a small test fault


def _plate(rng, lx, ly, per_side, z_base, direction):
    """Spheres on a jittered square lattice with heights ``z_base + direction * U(0, 0.5)``."""
    a_x, a_y = lx / per_side, ly / per_side
    ix, iy = np.meshgrid(np.arange(per_side), np.arange(per_side), indexing="ij")
    x = (ix.ravel() + 0.5) * a_x + rng.uniform(-0.15, 0.15, ix.size) * a_x
    y = (iy.ravel() + 0.5) * a_y + rng.uniform(-0.15, 0.15, ix.size) * a_y
    z = z_base + direction * rng.uniform(0.0, 0.5, ix.size)
    return np.column_stack([x % lx, y % ly, z])


def demo_fault(*, lx=10.0, ly=10.0, gap=12.0, plate_per_side=10, grains_per_side=8, grain_layers=8,
               seed=0):
    """A small, loose fault to check a LAMMPS installation and the script (not a prepared packing).

    Two rough plates of ``plate_per_side^2`` unit spheres each (a square lattice jittered by
    up to 15% of its spacing, so no grain can fall through, raised by a random
    ``dz in [0, 0.5]`` toward the gouge), bottom plate base at z = 0.5 and top plate base at
    ``0.5 + gap``; between them ``grains_per_side^2 x grain_layers`` unit grains on a cubic
    lattice with 5% jitter, centred in the gap, at rest. All masses 1. Rigid body 0 is the
    bottom plate, 1 the top plate.

    Returns the keyword arguments of :func:`write_data` (positions, radii, masses, body_ids,
    box); the box spans z from 0 to 1 above the top plate.

    Example
    -------
    >>> kw = demo_fault()
    >>> len(kw["positions"]), int((kw["body_ids"] == -1).sum()), kw["box"]
    (712, 512, (10.0, 10.0, 0.0, 13.5))
    """
    rng = np.random.default_rng(seed)
    bottom = _plate(rng, lx, ly, plate_per_side, 0.5, +1.0)
    top = _plate(rng, lx, ly, plate_per_side, 0.5 + gap, -1.0)
    spacing = lx / grains_per_side
    if spacing < 1.0 or ly / grains_per_side < 1.0 or grain_layers * spacing > gap - 1.5:
        raise InvalidParameterError(
            "demo_fault: grains do not fit; use fewer grains_per_side or grain_layers, or a larger gap")
    gx, gy, gz = np.meshgrid(np.arange(grains_per_side), np.arange(grains_per_side),
                             np.arange(grain_layers), indexing="ij")
    z0 = 0.5 + gap / 2 - (grain_layers - 1) * spacing / 2
    grains = np.column_stack([(gx.ravel() + 0.5) * spacing, (gy.ravel() + 0.5) * ly / grains_per_side,
                              z0 + gz.ravel() * spacing])
    grains += rng.uniform(-0.05, 0.05, grains.shape) * spacing
    positions = np.vstack([grains, bottom, top])
    body_ids = np.concatenate([np.full(len(grains), -1), np.zeros(len(bottom), int), np.ones(len(top), int)])
    n = len(positions)
    return {"positions": positions, "radii": np.full(n, 0.5), "masses": np.ones(n), "body_ids": body_ids,
            "box": (lx, ly, 0.0, 1.5 + gap)}


def export_system(sim, path, *, zlo=None, zhi=None):
    """Write a granfault :class:`~granfault.system.System` (grains + bodies) as a LAMMPS data file.

    Body spheres get the per-sphere mass body_mass / n_spheres so that a LAMMPS rigid body has
    the same total mass. ``zlo``/``zhi`` default to the sphere extent ± 2 d. Returns the path.

    Parameters
    ----------
    sim : System
        Any granfault system (a :class:`~granfault.Fault`, a :class:`~granfault.ShakenBed` ...).
    path : str or PathLike
        The data file to write.
    zlo, zhi : float, optional
        z bounds of the box [d] (default: the spheres' z extent minus / plus 2 d).

    Example
    -------
    >>> import numpy as np, granfault as gf, os, tempfile
    >>> sim = gf.System(np.array([[1.0, 1.0, 1.0], [2.5, 1.0, 1.0]]), lx=4, ly=4)
    >>> path = export_system(sim, os.path.join(tempfile.mkdtemp(), "two.data"))
    >>> read_data(path)["positions"].tolist(), read_data(path)["box"]
    ([[1.0, 1.0, 1.0], [2.5, 1.0, 1.0]], (4.0, 4.0, -1.0, 3.0))
    """
    pos = sim.positions(grains_only=False)
    body = sim.sphere_bodies()
    masses = sim.masses(grains_only=False).copy()
    vel = sim.velocities(grains_only=False)
    om = sim.omegas(grains_only=False)
    for b in range(sim.n_bodies):
        info = sim.body(b)
        masses[body == b] = info.mass / info.n_spheres
    cfg = sim.config
    lo = float(pos[:, 2].min()) - 2.0 if zlo is None else zlo
    hi = float(pos[:, 2].max()) + 2.0 if zhi is None else zhi
    write_data(path, positions=pos, radii=sim.radii(grains_only=False), masses=masses, body_ids=body,
               box=(cfg["lx"], cfg["ly"], lo, hi), velocities=vel, omegas=om)
    return Path(path)


# ---------------------------------------------------------------------------------------------
# a LAMMPS packing as a granfault system

BODY_MODES = ("fixed", "free")
"""String values of ``bodies`` in :func:`system_from_data`."""


def _body_laws(bodies, atom_type):
    """The laws (keywords of :class:`~granfault.system.Body`) of the body of ``atom_type``."""
    from granfault.laws import Free

    if isinstance(bodies, str):
        if bodies == "fixed":
            return {}
        if bodies == "free":  # translations free under the contact forces, no rotation
            return {"x": Free(), "y": Free(), "z": Free()}
        raise InvalidParameterError(
            f"invalid parameter `bodies`: choose one of {list(BODY_MODES)} or a dict {{atom type: "
            f"{{'x': Free(...), ...}}}}, got {bodies!r}")
    if not isinstance(bodies, dict):
        raise InvalidTypeError(f"invalid argument `bodies`: expected 'fixed', 'free' or a dict keyed by atom type, "
                               f"got {type(bodies).__name__}")
    laws = bodies.get(atom_type, {})
    if isinstance(laws, str):
        return _body_laws(laws, atom_type)
    if not isinstance(laws, dict):
        raise InvalidTypeError(f"invalid argument `bodies[{atom_type}]`: expected a dict of laws such as "
                               f"{{'z': Free(force=-100.0)}}, 'fixed' or 'free'; got {laws!r}")
    unknown = set(laws) - {"x", "y", "z", "rotation", "inertia_z", "mass"}
    if unknown:
        raise InvalidParameterError(f"invalid parameter `bodies[{atom_type}]`: unknown keys {sorted(unknown)}; "
                                    "use x, y, z, rotation (laws), mass or inertia_z")
    return dict(laws)


def system_from_data(path, *, bodies="fixed", lx=None, ly=None, **system_kwargs):
    """A granfault :class:`~granfault.system.System` from a LAMMPS data file of spheres.

    Reads an ``atom_style sphere`` data file (written by LAMMPS's ``write_data`` or by
    :func:`write_data` / :func:`export_system`) with :func:`read_data` and builds a system:

    * atoms of type 1 are free grains, with their diameters, masses (density x volume, as
      LAMMPS computes them), velocities and angular velocities (zero without a Velocities section);
    * atoms of each type >= 2 are the spheres of one rigid :class:`~granfault.system.Body`, in
      increasing type order (body ``b`` = type ``2 + b`` when the types are contiguous, the
      convention of :func:`write_data`), of mass the sum of its spheres' masses (as for a LAMMPS
      ``fix rigid`` body); body spheres are unwrapped with the image flags when the file has them.

    Parameters
    ----------
    path : str or PathLike
        The data file.
    bodies : "fixed", "free" or dict
        Laws of the rigid bodies: ``"fixed"`` (default: every body held in place, a wall),
        ``"free"`` (x, y, z translate under the contact forces, no rotation), or a dict keyed by
        atom type whose values are ``"fixed"``, ``"free"`` or keyword dicts of
        :class:`~granfault.system.Body` (``x``, ``y``, ``z``, ``rotation`` laws, ``mass``,
        ``inertia_z``), e.g. ``{3: {"z": Free(force=-100.0)}}``; types not in it are fixed.
    lx, ly : float, optional
        Periodic box lengths [d] (default: ``xhi - xlo`` and ``yhi - ylo`` of the file). Positions are
        shifted by ``(-xlo, -ylo)`` so the box starts at 0, as granfault's does.
    **system_kwargs
        Passed to :class:`~granfault.system.System` (``grain_grain``, ``dt``, ``gravity``,
        ``z_bounds``, ``threads`` ...; defaults as there). Not ``positions``, ``radius``, ``mass``,
        ``velocities``, ``omegas`` or ``bodies``, which come from the file.

    Sphere order in the system: grains in atom-id order, then the spheres of each body in atom-id
    order; so ids are kept exactly for files written by :func:`export_system`. The z boundaries of
    the file are not imposed (pass ``z_bounds=`` to stop a run when a grain leaves).

    Example
    -------
    Round trip through a data file::

        >>> import numpy as np, granfault as gf, tempfile, os
        >>> from granfault.interop.lammps import write_data, system_from_data
        >>> path = os.path.join(tempfile.mkdtemp(), "two.data")
        >>> write_data(path, positions=[[1, 1, 1.0], [2.5, 1, 1.0], [1, 1, 0.0]], radii=[0.5] * 3,
        ...            masses=[1.0] * 3, body_ids=[-1, -1, 0], box=(4.0, 4.0, -1.0, 3.0))
        >>> sim = system_from_data(path)          # two grains on a fixed one-sphere wall
        >>> sim.n_particles, sim.n_bodies
        (2, 1)
    """
    from granfault.system import Body, System

    taken = {"positions", "radius", "mass", "velocities", "omegas", "bodies"} & set(system_kwargs)
    if taken:
        raise InvalidParameterError(f"invalid parameter(s) {sorted(taken)}: system_from_data takes them from the "
                                    "data file; edit the file or build the System yourself")
    data = read_data(path)
    bounds = data["bounds"]
    lx = float(bounds[0, 1] - bounds[0, 0]) if lx is None else lx
    ly = float(bounds[1, 1] - bounds[1, 0]) if ly is None else ly
    for name, value in (("lx", lx), ("ly", ly)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(value) and value > 0):
            raise InvalidParameterError(f"invalid parameter `{name}`: the periodic box length must be > 0 (in d), "
                                        f"got {value!r}")
    pos = data["positions"].copy()
    if data["images"] is not None:
        pos += data["images"] * np.array([bounds[0, 1] - bounds[0, 0], bounds[1, 1] - bounds[1, 0],
                                          bounds[2, 1] - bounds[2, 0]])
    pos[:, 0] -= bounds[0, 0]
    pos[:, 1] -= bounds[1, 0]
    types = data["types"]
    n = len(types)
    vel = data["velocities"] if data["velocities"] is not None else np.zeros((n, 3))
    omg = data["omegas"] if data["omegas"] is not None else np.zeros((n, 3))
    grain = types == GRAIN_TYPE
    if np.any(types < 1):
        raise InvalidParameterError(f"{path}: atom types must be >= 1 (1 = grain, >= 2 = rigid body)")
    gpos = pos[grain]
    # grains may carry image flags: wrap them back into the box
    gpos[:, 0] = np.mod(gpos[:, 0], lx)
    gpos[:, 1] = np.mod(gpos[:, 1], ly)
    body_list = []
    for t in np.unique(types[types >= 2]):
        sel = types == t
        laws = _body_laws(bodies, int(t))
        mass = laws.pop("mass", float(data["masses"][sel].sum()))
        body_list.append(Body(pos[sel], radii=data["radii"][sel].copy(), mass=mass, **laws))
    if isinstance(bodies, dict):
        extra = set(bodies) - set(int(t) for t in np.unique(types[types >= 2]))
        if extra:
            raise InvalidParameterError(f"invalid parameter `bodies`: atom types {sorted(extra)} have no spheres in "
                                        f"{path} (body types there: {sorted(set(types[types >= 2].tolist()))})")
    return System(gpos, lx=lx, ly=ly, radius=data["radii"][grain].copy(), mass=data["masses"][grain].copy(),
                  velocities=vel[grain].copy(), omegas=omg[grain].copy(), bodies=body_list, **system_kwargs)
