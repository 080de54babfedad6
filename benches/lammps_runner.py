"""Running LAMMPS for the benchmarks: find ``lmp``, run an input script, parse its log.

The files LAMMPS reads (data files, the fault input script) come from
:mod:`granfault.interop.lammps`; this module only drives the executable. Imported by
``benches/fault_vs_lammps.py`` and ``benches/replicas.py`` (run them from the repository root:
``python benches/fault_vs_lammps.py``) and by ``tests/test_lammps_runner.py``.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from granfault.errors import GranfaultError, InvalidParameterError

__all__ = ["LAMMPS_ENV", "LAMMPS_NAMES", "LammpsError", "LammpsNotFoundError", "LammpsRun", "find_lammps",
           "parse_log", "run_lammps"]

LAMMPS_NAMES = ("lmp", "lmp_serial", "lmp_mpi", "lmp_openmpi", "lmp_mpich")
"""Executable names tried, in order, when no LAMMPS binary is given."""

LAMMPS_ENV = "GRANFAULT_LAMMPS"
"""Environment variable that may name the LAMMPS executable (path or name on PATH)."""


class LammpsError(GranfaultError, RuntimeError):
    """LAMMPS failed; the message holds the command and the tail of its log."""


class LammpsNotFoundError(LammpsError):
    """No LAMMPS executable (or no ``mpirun`` for a multi-rank run) was found."""




@dataclass(frozen=True)
class LammpsRun:
    """What a LAMMPS log says about its ``run`` commands.

    Attributes
    ----------
    thermo : polars.DataFrame
        Thermo lines of all runs (LAMMPS column names) plus ``run`` (0-based run index).
    loop_time : float
        Wall time of the run loops [s], summed over runs (LAMMPS's "Loop time").
    steps : int
        Time steps, summed over runs.
    atoms : int
        Atoms in the last run.
    procs : int
        MPI ranks LAMMPS reports.
    particle_steps_per_second : float
        Sum of atoms x steps over all runs divided by ``loop_time``.
    log_path : pathlib.Path or None
        The log file parsed.

    Example: ``run = run_lammps(script, "work"); run.thermo.select("Time", "v_xtop")``.
    """

    thermo: pl.DataFrame
    loop_time: float
    steps: int
    atoms: int
    procs: int
    particle_steps_per_second: float
    log_path: Path | None = None


_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def _thermo_block(lines):
    """Rows of one thermo block: header names and the float rows below it."""
    names = lines[0].split()
    rows = []
    for line in lines[1:]:
        fields = line.split()
        if len(fields) != len(names):
            continue  # warnings interleaved with thermo output
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            continue
    return names, rows


def parse_log(text, log_path=None):
    """Parse a LAMMPS log (text) into a :class:`LammpsRun`.

    A thermo block (one-line thermo styles) runs from the header line after the memory line
    (``Per MPI rank memory ...``, older LAMMPS ``Memory usage per processor ...``) to
    ``Loop time``; lines that are not numeric rows of the header's width (warnings) are
    skipped. Raises LammpsError if the log holds no completed run.

    Parameters
    ----------
    text : str
        The log's text.
    log_path : str or PathLike, optional
        Where it came from (kept in :attr:`LammpsRun.log_path` and named in errors; default None).

    Example
    -------
    >>> log = "\\n".join(["Per MPI rank memory allocation (min/avg/max) = 5 | 5 | 5 Mbytes",
    ...                  "   Step Time v_xtop", "      0 0 5.0", "    100 0.5 5.1",
    ...                  "Loop time of 0.25 on 1 procs for 100 steps with 400 atoms"])
    >>> run = parse_log(log)
    >>> run.steps, run.atoms, run.thermo.get_column("v_xtop").to_list(), run.particle_steps_per_second
    (100, 400, [5.0, 5.1], 160000.0)
    """
    lines = text.splitlines()
    frames, loops, start = [], [], None
    for i, line in enumerate(lines):
        if line.startswith(("Per MPI rank memory", "Memory usage per processor")):
            start = i + 1
        match = _LOOP.match(line)
        if match and start is not None:
            names, rows = _thermo_block(lines[start:i])
            data = dict(zip(names, np.array(rows, dtype=np.float64).reshape(len(rows), len(names)).T))
            frame = pl.DataFrame(data).with_columns(pl.lit(len(loops), dtype=pl.Int64).alias("run"))
            if "Step" in frame.columns:
                frame = frame.with_columns(pl.col("Step").cast(pl.Int64))
            frames.append(frame)
            loops.append((float(match[1]), int(match[2]), int(match[3]), int(match[4])))
            start = None
    if not loops:
        tail = "\n".join(lines[-30:])
        raise LammpsError(f"no completed run in the LAMMPS log {log_path or ''}; its tail:\n{tail}")
    loop_time = sum(lp[0] for lp in loops)
    work = sum(lp[2] * lp[3] for lp in loops)
    return LammpsRun(
        thermo=pl.concat(frames, how="diagonal"),
        loop_time=loop_time,
        steps=sum(lp[2] for lp in loops),
        atoms=loops[-1][3],
        procs=loops[-1][1],
        particle_steps_per_second=work / loop_time if loop_time > 0 else math.inf,
        log_path=None if log_path is None else Path(log_path),
    )


def find_lammps(lmp=None):
    """Path of the LAMMPS executable.

    ``lmp`` (path or name) if given, else ``$GRANFAULT_LAMMPS``, else the first of
    :data:`LAMMPS_NAMES` on PATH (Debian's ``lammps`` package installs ``lmp``).
    Raises LammpsNotFoundError if none exists.

    Example: ``find_lammps()`` → ``'/usr/bin/lmp'`` with Debian's lammps package installed;
    ``find_lammps("lmp_mpi")`` looks for that name only.
    """
    candidates = [lmp] if lmp is not None else (
        [os.environ[LAMMPS_ENV]] if os.environ.get(LAMMPS_ENV) else list(LAMMPS_NAMES))
    for name in candidates:
        found = shutil.which(str(name))
        if found:
            return found
    raise LammpsNotFoundError(
        f"no LAMMPS executable found (tried {', '.join(map(str, candidates))}); install it "
        f"(Debian: apt-get install lammps), or pass lmp= or set {LAMMPS_ENV}")


def _command(exe, ranks):
    """Command line and environment for ``ranks`` MPI ranks."""
    args = ["-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite"]
    env = dict(os.environ)
    if ranks == 1:
        return [exe, *args], env
    mpirun = shutil.which("mpirun") or shutil.which("mpiexec")
    if mpirun is None:
        raise LammpsNotFoundError(f"ranks = {ranks} needs mpirun or mpiexec on PATH (Debian: openmpi-bin)")
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # Open MPI refuses root without these
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    extra = ["--oversubscribe"] if ranks > (os.cpu_count() or 1) else []
    return [mpirun, "-np", str(ranks), "--bind-to", "none", *extra, exe, *args], env


def run_lammps(script_text, workdir, *, ranks=1, lmp=None, timeout=None):
    """Run LAMMPS on ``script_text`` in ``workdir`` and parse its log.

    Parameters
    ----------
    script_text : str
        The input script; written to ``workdir/in.lammps``. Relative file names in it are
        relative to ``workdir``.
    workdir : str or PathLike
        Directory to run in (created); the log is ``workdir/log.lammps``.
    ranks : int >= 1
        MPI ranks; more than 1 runs ``mpirun -np ranks --bind-to none lmp`` (Open MPI, as
        Debian's lammps uses; ``--oversubscribe`` is added beyond the CPU count). Default 1:
        plain ``lmp``.
    lmp : str, optional
        LAMMPS executable (see :func:`find_lammps`).
    timeout : float, optional
        Seconds before LAMMPS is killed (default: no limit).

    Returns a :class:`LammpsRun`. Raises LammpsNotFoundError if LAMMPS (or mpirun) is
    missing and LammpsError, with the log tail, if LAMMPS fails or times out.

    Example (needs LAMMPS)::

        >>> import os, tempfile
        >>> from granfault.interop.lammps import demo_fault, fault_input_script, gamma_n_from_restitution, write_data
        >>> work = tempfile.mkdtemp()
        >>> write_data(os.path.join(work, "fault.data"), **demo_fault())   # doctest: +SKIP
        >>> script = fault_input_script("fault.data", steps=200, dt=5e-3, kn=2000.0, kt=571.4,
        ...     gamma_n=gamma_n_from_restitution(2000.0, 0.5, 0.8), gamma_t=0.0, mu=0.2, pressure=1.0,
        ...     lx=10.0, ly=10.0, k_drive=1.0, v_drive=0.01)                  # doctest: +SKIP
        >>> run_lammps(script, work).thermo.height                           # doctest: +SKIP
        3
    """
    if int(ranks) != ranks or ranks < 1:
        raise InvalidParameterError(f"ranks = {ranks!r} must be an integer >= 1")
    exe = find_lammps(lmp)
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    (work / "in.lammps").write_text(script_text, encoding="utf-8")
    log = work / "log.lammps"
    log.unlink(missing_ok=True)
    cmd, env = _command(exe, int(ranks))
    try:
        proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise LammpsError(f"{' '.join(cmd)} timed out after {timeout} s; log tail:\n{_tail(log)}") from exc
    text = log.read_text(encoding="utf-8", errors="replace") if log.exists() else ""
    if proc.returncode != 0 or "\nERROR" in "\n" + text:
        raise LammpsError(
            f"{' '.join(cmd)} failed (exit code {proc.returncode}) in {work}; log tail:\n{_tail(log)}\n"
            f"stdout/stderr tail:\n{_last_lines(proc.stdout + proc.stderr)}")
    return parse_log(text, log)


def _last_lines(text, n=30):
    """The last ``n`` lines of ``text``."""
    return "\n".join(text.splitlines()[-n:])


def _tail(log):
    """The last lines of a log file, or a note that it does not exist."""
    if not log.exists():
        return f"({log} was not written)"
    return _last_lines(log.read_text(encoding="utf-8", errors="replace"))
