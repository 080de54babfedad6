"""Trajectory frames for OVITO / ParaView: LAMMPS text dumps and extended XYZ.

Floats are written with 17 significant digits (``%.17g``), so a reader gets the exact
doubles back. Units are granfault's: lengths [d], velocities [d/time], angular velocities
[1/time], forces [m d/time^2].

Boxes are given as ``(lx, ly, zlo, zhi)`` (x and y from 0, as in :mod:`granfault.interop.lammps`) or as
bounds ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]``; ``pbc`` defaults to periodic x, y and fixed z.
Extra per-sphere fields are passed as ``properties={name: array (N,) or (N, k)}``.
"""

from __future__ import annotations

import io as _stdio
import os
import re
from contextlib import contextmanager

import numpy as np

from granfault.errors import InvalidParameterError, InvalidTypeError

__all__ = ["read_lammps_dump", "write_extxyz", "write_lammps_dump"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

DUMP_INT_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz"})
"""Dump columns :func:`read_lammps_dump` returns as integers."""

DUMP_VECTORS = {"positions": ("x", "y", "z"), "velocities": ("vx", "vy", "vz"),
                "omegas": ("omegax", "omegay", "omegaz"), "forces": ("fx", "fy", "fz")}
"""Stacked (N, 3) arrays :func:`read_lammps_dump` adds when all three columns are present."""


def _bounds(box):
    """``box`` as a (3, 2) float array of ``[lo, hi]`` rows."""
    arr = np.asarray(box, dtype=np.float64)
    if arr.shape == (4,):
        lx, ly, zlo, zhi = arr
        arr = np.array([[0.0, lx], [0.0, ly], [zlo, zhi]])
    if arr.shape != (3, 2):
        raise InvalidTypeError(
            f"box must be (lx, ly, zlo, zhi) or [[xlo, xhi], [ylo, yhi], [zlo, zhi]], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr[:, 1] <= arr[:, 0]):
        raise InvalidParameterError(f"box bounds {arr.tolist()} must be finite with hi > lo")
    return arr


def _columns(name, value, n):
    """A per-sphere array as a 2-D (n, k) array."""
    arr = np.asarray(value)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n:
        raise InvalidTypeError(f"{name} must have shape ({n},) or ({n}, k), one row per sphere; got {np.shape(value)}")
    return arr


def _vector(name, value, n):
    """An (n, 3) float array, or None."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n, 3):
        raise InvalidTypeError(f"{name} must have shape ({n}, 3), got {arr.shape}")
    return arr


def _check_name(name):
    """A property name usable as a column name."""
    if not _NAME.match(str(name)):
        raise InvalidParameterError(f"property name {name!r} must be letters, digits and _ (not starting with a digit)")
    return str(name)


def _fmt(arr):
    """printf formats for the columns of ``arr``."""
    if np.issubdtype(arr.dtype, np.integer):
        return ["%d"] * arr.shape[1]
    if np.issubdtype(arr.dtype, np.floating):
        return ["%.17g"] * arr.shape[1]
    return ["%s"] * arr.shape[1]


@contextmanager
def _opened(path_or_file, append):
    """A text handle for a path (opened and closed here) or an open file (left open)."""
    if hasattr(path_or_file, "write"):
        yield path_or_file
        return
    with open(os.fspath(path_or_file), "a" if append else "w", encoding="utf-8") as fh:
        yield fh


def _write_rows(fh, blocks):
    """Write the (n, k) arrays of ``blocks`` side by side, one line per row."""
    fmts = [f for block in blocks for f in _fmt(block)]
    table = np.empty((blocks[0].shape[0], len(fmts)), dtype=object)
    col = 0
    for block in blocks:
        for j in range(block.shape[1]):
            table[:, col] = block[:, j].tolist()
            col += 1
    buf = _stdio.StringIO()
    np.savetxt(buf, table, fmt=fmts)
    fh.write(buf.getvalue())


def _float_token(value):
    """A float in its shortest exact form."""
    return repr(float(value))


def write_lammps_dump(path_or_file, *, step, box, ids, types, positions, radii, velocities=None,
                      omegas=None, forces=None, properties=None, time=None, pbc=(True, True, False),
                      append=False):
    """Write one frame of a LAMMPS text dump (``dump custom`` layout).

    Parameters
    ----------
    path_or_file : str, PathLike or text file
        Destination; a path is overwritten unless ``append`` (then the frame is added).
    step : int
        Time-step number (``ITEM: TIMESTEP``).
    box : (lx, ly, zlo, zhi) or (3, 2) bounds
        Box [d].
    ids, types : int arrays (N,)
        Atom ids and types.
    positions : array (N, 3)
        Sphere centres [d] (columns ``x y z``).
    radii : array (N,)
        Radii [d] (column ``radius``; OVITO uses it as particle radius).
    velocities, omegas, forces : array (N, 3), optional
        Columns ``vx vy vz``, ``omegax omegay omegaz``, ``fx fy fz``.
    properties : dict of name -> array (N,) or (N, k), optional
        Extra numeric columns (booleans as 0/1); a k-column array becomes
        ``name[1] ... name[k]``.
    time : float, optional
        Simulation time [time], written as ``ITEM: TIME`` (as ``dump_modify time yes``).
    pbc : 3 bools
        Periodicity, written in ``ITEM: BOX BOUNDS`` as ``pp`` or ``ff``.
    append : bool
        Append to a path instead of overwriting (default False).

    Example
    -------
    >>> import io
    >>> buf = io.StringIO()
    >>> write_lammps_dump(buf, step=0, box=(4.0, 4.0, 0.0, 2.0), ids=[1, 2], types=[1, 2],
    ...                   positions=[[1.0, 1.0, 1.0], [2.5, 1.0, 1.0]], radii=[0.5, 0.5], time=0.0)
    >>> print(buf.getvalue())
    ITEM: TIME
    0.0
    ITEM: TIMESTEP
    0
    ITEM: NUMBER OF ATOMS
    2
    ITEM: BOX BOUNDS pp pp ff
    0.0 4.0
    0.0 4.0
    0.0 2.0
    ITEM: ATOMS id type x y z radius
    1 1 1 1 1 0.5
    2 2 2.5 1 1 0.5
    <BLANKLINE>
    """
    pos = _vector("positions", positions, len(np.asarray(positions)))
    n = len(pos)
    bounds = _bounds(box)
    blocks = [_columns("ids", np.asarray(ids, dtype=np.int64), n),
              _columns("types", np.asarray(types, dtype=np.int64), n), pos,
              _columns("radii", np.asarray(radii, dtype=np.float64), n)]
    names = ["id", "type", "x", "y", "z", "radius"]
    for label, value, cols in (("velocities", velocities, ("vx", "vy", "vz")),
                               ("omegas", omegas, ("omegax", "omegay", "omegaz")),
                               ("forces", forces, ("fx", "fy", "fz"))):
        vec = _vector(label, value, n)
        if vec is not None:
            blocks.append(vec)
            names += cols
    for name, value in (properties or {}).items():
        name = _check_name(name)
        block = _columns(name, np.asarray(value), n)
        if block.dtype.kind not in "biuf":
            raise InvalidTypeError(f"property {name!r} must be numeric or boolean for a dump, got {block.dtype}")
        block = block.astype(np.int64) if block.dtype.kind == "b" else block
        blocks.append(block)
        names += [name] if block.shape[1] == 1 else [f"{name}[{k + 1}]" for k in range(block.shape[1])]
    flags = " ".join("pp" if p else "ff" for p in pbc)
    with _opened(path_or_file, append) as fh:
        if time is not None:
            fh.write(f"ITEM: TIME\n{_float_token(time)}\n")
        fh.write(f"ITEM: TIMESTEP\n{int(step)}\nITEM: NUMBER OF ATOMS\n{n}\n")
        fh.write(f"ITEM: BOX BOUNDS {flags}\n")
        for lo, hi in bounds:
            fh.write(f"{_float_token(lo)} {_float_token(hi)}\n")
        fh.write("ITEM: ATOMS " + " ".join(names) + "\n")
        _write_rows(fh, blocks)


def _dump_frame(lines, i, path):
    """Parse the frame starting at line ``i``; returns (frame dict, next line index)."""
    frame = {}
    while i < len(lines):
        item = lines[i].strip()
        if not item:
            i += 1
            continue
        if not item.startswith("ITEM:"):
            raise InvalidParameterError(f"{path}: line {i + 1} should start with 'ITEM:', got {item[:40]!r}")
        key = item[5:].strip()
        if key.startswith("ATOMS"):
            if "natoms" not in frame:
                raise InvalidParameterError(f"{path}: ITEM: ATOMS before ITEM: NUMBER OF ATOMS")
            columns = key.split()[1:]
            n = frame["natoms"]
            rows = lines[i + 1:i + 1 + n]
            if len(rows) != n:
                raise InvalidParameterError(f"{path}: frame at step {frame.get('step')} is truncated")
            values = np.array(" ".join(rows).split(), dtype=np.float64)
            if values.size != n * len(columns):
                raise InvalidParameterError(f"{path}: atom rows do not have {len(columns)} columns")
            table = values.reshape(n, len(columns))
            frame["columns"] = columns
            for j, name in enumerate(columns):
                frame[name] = table[:, j].astype(np.int64) if name in DUMP_INT_COLUMNS else table[:, j].copy()
            for vec, parts in DUMP_VECTORS.items():
                if all(p in frame for p in parts):
                    frame[vec] = np.column_stack([frame[p] for p in parts])
            return frame, i + 1 + n
        if key == "TIMESTEP":
            frame["step"] = int(lines[i + 1])
            i += 2
        elif key == "TIME":
            frame["time"] = float(lines[i + 1])
            i += 2
        elif key == "NUMBER OF ATOMS":
            frame["natoms"] = int(lines[i + 1])
            i += 2
        elif key.startswith("BOX BOUNDS"):
            words = key.split()[2:]
            triclinic = words[:3] == ["xy", "xz", "yz"]
            rows = [[float(v) for v in lines[i + 1 + k].split()] for k in range(3)]
            frame["box"] = np.array([r[:2] for r in rows])
            frame["tilt"] = np.array([r[2] for r in rows]) if triclinic else None
            frame["boundary"] = tuple(words[3:] if triclinic else words)
            i += 4
        else:  # an item we do not use (UNITS ...): skip its single value line
            i += 2
    raise InvalidParameterError(f"{path}: frame without ITEM: ATOMS at the end of the file")


def read_lammps_dump(path):
    """Read all frames of a LAMMPS text dump (``dump atom`` / ``dump custom``).

    Returns a list of dicts, one per frame: ``step`` (int), ``time`` (if written),
    ``natoms``, ``box`` (3, 2) ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]``, ``tilt`` (xy xz yz
    or None), ``boundary`` (e.g. ``("pp", "pp", "ff")``), ``columns`` (names in file order),
    one array (N,) per column (integers for :data:`DUMP_INT_COLUMNS`), and ``positions``,
    ``velocities``, ``omegas``, ``forces`` (N, 3) where all three columns are present.
    Rows are in file order.

    Parameters
    ----------
    path : str or PathLike
        A text dump (one or more frames; blank lines between frames are allowed).

    Example
    -------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "one.dump")
    >>> write_lammps_dump(path, step=7, time=0.035, box=(4, 4, 0, 2), ids=[1], types=[1],
    ...                   positions=[[1.0, 2.0, 1.5]], radii=[0.5], velocities=[[0.1, 0.0, -0.2]])
    >>> frame = read_lammps_dump(path)[0]
    >>> frame["step"], frame["time"], frame["positions"].tolist(), frame["velocities"].tolist()
    (7, 0.035, [[1.0, 2.0, 1.5]], [[0.1, 0.0, -0.2]])
    """
    with open(os.fspath(path), encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    frames, i = [], 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        frame, i = _dump_frame(lines, i, path)
        frames.append(frame)
    return frames


def _info_value(value):
    """A comment-line value of an extended XYZ file."""
    if isinstance(value, (bool, np.bool_)):
        return "T" if value else "F"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return _float_token(value)
    text = str(value)
    if '"' in text or "\n" in text:
        raise InvalidParameterError(f"info value {text!r} must not contain double quotes or newlines")
    return f'"{text}"' if not text or any(c.isspace() or c == "=" for c in text) else text


def _xyz_type(block):
    """Extended-XYZ type letter of an (n, k) array."""
    if np.issubdtype(block.dtype, np.bool_):
        return "L"
    if np.issubdtype(block.dtype, np.integer):
        return "I"
    if np.issubdtype(block.dtype, np.floating):
        return "R"
    return "S"


def _xyz_blocks(n, positions, species, types, radii, velocities, omegas, forces, properties):
    """(name, (n, k) array) pairs of the Properties of an extended XYZ frame."""
    blocks = []
    if species is not None:
        sp = np.asarray(species).astype(str)
        if sp.shape != (n,) or any(not s or any(c.isspace() for c in s) for s in sp):
            raise InvalidTypeError(f"species must be ({n},) non-empty strings without spaces")
        blocks.append(("species", sp[:, None]))
    blocks.append(("pos", positions))
    if types is not None:
        blocks.append(("type", _columns("types", np.asarray(types, dtype=np.int64), n)))
    if radii is not None:
        blocks.append(("radius", _columns("radii", np.asarray(radii, dtype=np.float64), n)))
    for name, label, value in (("velo", "velocities", velocities), ("omega", "omegas", omegas),
                               ("forces", "forces", forces)):
        vec = _vector(label, value, n)
        if vec is not None:
            blocks.append((name, vec))
    for name, value in (properties or {}).items():
        arr = np.asarray(value)
        if arr.dtype.kind in "UO":
            arr = arr.astype(str)
        blocks.append((_check_name(name), _columns(name, arr, n)))
    return blocks


def write_extxyz(path_or_file, *, box, positions, species=None, types=None, radii=None, velocities=None,
                 omegas=None, forces=None, properties=None, time=None, step=None, info=None,
                 pbc=(True, True, False), append=False):
    """Write one frame of extended XYZ (read by OVITO, ASE, ParaView via readers).

    Parameters
    ----------
    path_or_file : str, PathLike or text file
        Destination; a path is overwritten unless ``append``.
    box : (lx, ly, zlo, zhi) or (3, 2) bounds
        Box [d], written as ``Lattice="lx 0 0 0 ly 0 0 0 lz"`` and ``Origin="xlo ylo zlo"``.
    positions : array (N, 3)
        Sphere centres [d] (property ``pos:R:3``).
    species : strings (N,), optional
        ``species:S:1`` (first column). ASE needs chemical symbols here; OVITO takes any name.
    types : int array (N,), optional
        ``type:I:1``.
    radii : array (N,), optional
        ``radius:R:1`` [d] (OVITO's particle radius).
    velocities, omegas, forces : array (N, 3), optional
        ``velo:R:3``, ``omega:R:3``, ``forces:R:3``.
    properties : dict of name -> array (N,) or (N, k), optional
        More columns; float -> R, int -> I, bool -> L, str -> S.
    time, step : optional
        Written as ``Time=`` [time] and ``Step=`` in the comment line.
    info : dict, optional
        More ``key=value`` pairs for the comment line (scalars or strings).
    pbc : 3 bools
        ``pbc="T T F"`` by default.
    append : bool
        Append to a path instead of overwriting (default False).

    Example
    -------
    >>> import io
    >>> buf = io.StringIO()
    >>> write_extxyz(buf, box=(4.0, 4.0, 0.0, 2.0), positions=[[1.0, 1.0, 1.0]], types=[1], radii=[0.5],
    ...              time=0.5, step=100)
    >>> print(buf.getvalue().splitlines()[1])
    Lattice="4.0 0.0 0.0 0.0 4.0 0.0 0.0 0.0 2.0" Origin="0.0 0.0 0.0"
    Properties=pos:R:3:type:I:1:radius:R:1 Time=0.5 Step=100 pbc="T T F"
    """
    pos = _vector("positions", positions, len(np.asarray(positions)))
    n = len(pos)
    bounds = _bounds(box)
    lengths = bounds[:, 1] - bounds[:, 0]
    blocks = _xyz_blocks(n, pos, species, types, radii, velocities, omegas, forces, properties)
    spec = ":".join(f"{name}:{_xyz_type(block)}:{block.shape[1]}" for name, block in blocks)
    lattice = " ".join(_float_token(v) for v in np.diag(lengths).ravel())
    origin = " ".join(_float_token(v) for v in bounds[:, 0])
    fields = [f'Lattice="{lattice}"', f'Origin="{origin}"', f"Properties={spec}"]
    if time is not None:
        fields.append(f"Time={_float_token(time)}")
    if step is not None:
        fields.append(f"Step={int(step)}")
    for key, value in (info or {}).items():
        fields.append(f"{_check_name(key)}={_info_value(value)}")
    fields.append('pbc="' + " ".join("T" if p else "F" for p in pbc) + '"')
    with _opened(path_or_file, append) as fh:
        fh.write(f"{n}\n{' '.join(fields)}\n")
        _write_rows(fh, [np.where(block, "T", "F") if block.dtype == np.bool_ else block for _, block in blocks])
