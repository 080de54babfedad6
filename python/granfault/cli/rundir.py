"""Run directories: where a command-line run keeps its state, tables and figures.

Layout of ``DIR`` (format 2)::

    run.json                        what ran: scene, parameters, target time, status, package version
    manifest.json                   the last complete checkpoint ("generation"): its time and step, the
                                    state file, the time-series and slip parts, each with its size and
                                    SHA-256, and the row the slip detection restarts from
    state/<generation>.gfs          the saved state of that generation (System.to_bytes)
    timeseries/part-<gen>.parquet   the rows recorded since the previous checkpoint, one part per
                                    checkpoint interval; the time series is their concatenation
    slips/part-<gen>.parquet        the slips settled since the previous checkpoint (no later row can
                                    change them: granfault.fault.slips.settled_slips); the catalogue
                                    so far is their concatenation (:func:`read_slips`)
    slips.parquet                   slip catalogue: the settled slips and those still open (at the end,
                                    or of what was recorded when stopped)
    gutenberg.parquet               size distribution + fit (idem)
    figures/*.png                   figures                 (at the end)

A checkpoint is one atomic step: the new parts and state are written under names the manifest
does not list yet (to temporary names, fsynced, then renamed), and the manifest swap (an
atomic rename of ``manifest.json``) is the commit. A failure anywhere before the swap leaves the
previous generation intact; files the manifest does not name are debris of such a failure and are
removed by the next checkpoint. :func:`open_checkpoint` verifies the pieces against each other
(checksums, row counts, times) and refuses a damaged directory with
:class:`~granfault.errors.RunDirectoryError`, saying what is missing and what is intact.

``status`` in run.json: ``preparing`` (stopped before the first checkpoint: ``resume`` prepares
again from the parameters), ``running``, ``interrupted`` (SIGINT), ``terminated`` (SIGTERM),
``unstable: ...``, ``failed: ...`` (a checkpoint could not be written) or ``done``.

The slip detection of the next checkpoint needs the rows from ``slips.carry_from`` on (the open
slip and the quiet stretch after the last one, see ``settled_slips``): a resume reads only those
(:func:`open_checkpoint` with ``from_row``), after verifying every part. A format-2 manifest
without ``slips`` (written before the catalogue was streamed) restarts the detection at row 0.

A format-1 directory (``state.gfs`` + ``timeseries.parquet``, before 0.x) is converted on resume:
rows recorded after the saved state (the trace of a failure between its two file writes) are
dropped, a series missing rows before the state is refused.

A run refuses a directory that already holds other files, and never touches them.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import polars as pl

from granfault.checks import writable_dir
from granfault.errors import InvalidParameterError, RunDirectoryError

__all__ = ["MANIFEST", "RUN_JSON", "Checkpoint", "RunDir", "SignalGuard", "create", "open_checkpoint",
           "read_run", "read_slips", "read_timeseries", "write_json"]

RUN_JSON = "run.json"
MANIFEST = "manifest.json"
FORMAT = 2
#: Format-1 file names (converted on resume).
LEGACY_STATE, LEGACY_SERIES = "state.gfs", "timeseries.parquet"
#: The ``slips`` entry of a manifest that has none (format 2 before the catalogue was streamed).
NO_SLIPS: dict[str, Any] = {"parts": [], "carry_from": 0}


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # not every platform opens directories
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary name beside ``path``, fsync it, rename it over ``path``."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def create(path: str | os.PathLike) -> Path:
    """Make ``path`` for a new run; it must not exist or be empty, and must be writable (checked
    with a probe file before any work starts)."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise InvalidParameterError(f"invalid parameter `--out`: {p} exists and is not a directory")
        if any(p.iterdir()):
            raise InvalidParameterError(
                f"invalid parameter `--out`: {p} already holds other data; choose a new directory "
                f"(or `granfault resume {p}` to continue a run stored there)")
    return writable_dir(p, "--out")


def _finite_json(value: Any) -> Any:
    """``value`` with non-finite floats as None (NaN and Infinity are not JSON)."""
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON atomically (fsynced); non-finite floats become null, so the file is
    valid JSON (the run's numbers themselves are checked where they enter)."""
    write_atomic(path, json.dumps(_finite_json(data), indent=2, sort_keys=True, allow_nan=False).encode())


def read_run(path: str | os.PathLike) -> tuple[Path, dict[str, Any]]:
    """The run directory ``path`` and its run.json; a missing, truncated or incomplete run.json
    raises :class:`RunDirectoryError` (or InvalidParameterError when ``path`` is no run directory)."""
    p = Path(path)
    f = p / RUN_JSON
    if not f.is_file():
        raise InvalidParameterError(f"invalid parameter `DIR`: {p} is not a granfault run directory (no {RUN_JSON})")
    try:
        info = json.loads(f.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise RunDirectoryError(f"{f} is damaged (not valid JSON: {exc}); it cannot be repaired from the other "
                                f"files, start a new run") from None
    if not isinstance(info, dict):
        raise RunDirectoryError(f"{f} is damaged (not a JSON object); start a new run")
    missing = [k for k in ("scene", "params", "until") if k not in info]
    if missing:
        raise RunDirectoryError(f"{f} lacks {missing}; it cannot be resumed, start a new run")
    return p, info


@dataclass
class Checkpoint:
    """What :func:`open_checkpoint` found: the state bytes, the time series (concatenated parts,
    from the row asked for on), the generation's time and step, and notes on what was repaired (a
    format-1 conversion)."""

    state: bytes
    series: pl.DataFrame | None
    time: float
    step: int
    generation: int
    notes: list[str]


class RunDir:
    """Writer of a run directory's checkpoints (see the module docstring for the format).

    ``rows``: rows of the time series stored; ``events``: slips stored; ``carry_from``: the row of
    the series from which the next checkpoint's slip detection restarts."""

    def __init__(self, path: Path):
        self.path = path
        self.generation = 0
        self.parts: list[dict[str, Any]] = []
        self.rows = 0
        self.slip_parts: list[dict[str, Any]] = []
        self.carry_from = 0
        manifest = self._read_manifest()
        if manifest is not None:
            self.generation = int(manifest["generation"])
            self.parts = list(manifest["parts"])
            self.rows = int(manifest["rows"])
            slips = manifest.get("slips", NO_SLIPS)
            self.slip_parts = list(slips["parts"])
            self.carry_from = int(slips["carry_from"])

    @property
    def events(self) -> int:
        """Slips stored in the slip parts."""
        return sum(int(p["rows"]) for p in self.slip_parts)

    def _read_manifest(self) -> dict[str, Any] | None:
        f = self.path / MANIFEST
        if not f.is_file():
            return None
        try:
            m = json.loads(f.read_text())
            for k in ("format", "generation", "time", "step", "state", "parts", "rows"):
                m[k]
            for k in ("parts", "carry_from"):
                m.get("slips", NO_SLIPS)[k]
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            raise RunDirectoryError(f"{f} is damaged; the checkpoint it named cannot be found, start a new run") \
                from None
        if m["format"] != FORMAT:
            raise RunDirectoryError(f"{f}: unknown run-directory format {m['format']!r} (this granfault "
                                    f"writes format {FORMAT}); use the granfault version that wrote it")
        return m

    def checkpoint(self, state: bytes, rows: pl.DataFrame, time: float, step: int, metadata: dict[str, Any], *,
                   slips: pl.DataFrame, carry_from: int) -> None:
        """Commit a new generation: ``rows`` (recorded since the previous checkpoint) become a new
        time-series part, ``slips`` (settled since then) a new slip part, ``state`` the new state
        and ``carry_from`` the row the next slip detection restarts from; the manifest swap makes
        them visible at once."""
        g = self.generation + 1
        parts = self.parts + self._parts("timeseries", g, rows, ("t", "t"), metadata)
        slip_parts = self.slip_parts + self._parts("slips", g, slips, ("t_start", "t_end"), metadata)
        state_name = f"state/{g:06d}.gfs"
        (self.path / "state").mkdir(exist_ok=True)
        write_atomic(self.path / state_name, state)
        n = self.rows + rows.height
        manifest: dict[str, Any] = {
            "format": FORMAT, "generation": g, "time": time, "step": step, "rows": n,
            "state": {"file": state_name, "bytes": len(state), "sha256": _sha(state)}, "parts": parts,
            "slips": {"parts": slip_parts, "carry_from": carry_from}}
        write_json(self.path / MANIFEST, manifest)  # the commit
        self.generation, self.parts, self.rows, self.slip_parts, self.carry_from = g, parts, n, slip_parts, carry_from
        self._sweep(manifest)

    def _parts(self, sub: str, g: int, df: pl.DataFrame, times: tuple[str, str],
               metadata: dict[str, Any]) -> list[dict[str, Any]]:
        """Write ``df`` (if it has rows) as ``<sub>/part-<g>.parquet``, fsynced; its manifest entry
        in a list (``t_first``, ``t_last``: the first row's column ``times[0]``, the last row's
        ``times[1]``), or an empty list."""
        from granfault.tables import write_parquet

        if not df.height:
            return []
        name = f"{sub}/part-{g:06d}.parquet"
        target = self.path / name
        write_parquet(df, target, kind=f"{sub}_part", metadata=metadata)
        _fsync_file(target)
        data = target.read_bytes()
        return [{"file": name, "rows": df.height, "t_first": float(df[times[0]][0]),
                 "t_last": float(df[times[1]][-1]), "bytes": len(data), "sha256": _sha(data)}]

    def _sweep(self, manifest: dict[str, Any]) -> None:
        """Remove what the manifest does not name: the previous state, debris of a failed checkpoint,
        the files of a converted format-1 directory."""
        keep = {manifest["state"]["file"], *(p["file"] for p in manifest["parts"]),
                *(p["file"] for p in manifest["slips"]["parts"])}
        for sub in ("state", "timeseries", "slips"):
            for f in (self.path / sub).glob("*"):
                if f"{sub}/{f.name}" not in keep:
                    f.unlink(missing_ok=True)
        for legacy in (LEGACY_STATE, LEGACY_SERIES):
            (self.path / legacy).unlink(missing_ok=True)


def read_timeseries(path: str | os.PathLike) -> pl.DataFrame:
    """The time series of run directory ``path``: its verified parts, concatenated (empty, with
    only a ``t`` column, before the first sample)."""
    series = open_checkpoint(path).series
    return series if series is not None else pl.DataFrame({"t": []}, schema={"t": pl.Float64})


def read_slips(path: str | os.PathLike) -> pl.DataFrame:
    """The slips settled so far in run directory ``path``: its verified slip parts, concatenated
    (the catalogue's schema without rows before the first, and for a format-1 directory). What a
    killed run keeps; ``slips.parquet`` adds the slips still open when the run ended or stopped.
    Raises :class:`RunDirectoryError` for a missing or damaged part."""
    from granfault.fault.slips import empty_catalogue

    p = Path(path)

    def damaged(what: str) -> RunDirectoryError:
        return RunDirectoryError(f"run directory {p} is damaged: {what}; granfault.fault.detect_slips of "
                                 f"read_timeseries({str(p)!r}) rebuilds the catalogue from the time series")

    frames = [_read_part(p, part, damaged) for part in RunDir(p).slip_parts]
    return pl.concat(frames) if frames else empty_catalogue()


def _read_part(p: Path, part: dict[str, Any], damaged: Callable[[str], RunDirectoryError]) -> pl.DataFrame:
    """The manifest entry ``part`` of directory ``p``, read after checking that it is present, of
    its size and checksum, readable and of its row count (``damaged(what)`` is raised if not)."""
    from granfault.tables import read_parquet

    f = p / part["file"]
    if not f.is_file():
        raise damaged(f"{part['file']} is missing (rows of t = {part['t_first']:.6g} .. {part['t_last']:.6g})")
    data = f.read_bytes()
    if len(data) != part["bytes"] or _sha(data) != part["sha256"]:
        raise damaged(f"{part['file']} does not match its checksum (changed or truncated)")
    try:
        df, _ = read_parquet(f)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise damaged(f"{part['file']} is not readable Parquet ({exc})") from None
    if df.height != part["rows"]:
        raise damaged(f"{part['file']} holds {df.height} rows, the manifest says {part['rows']}")
    return df


def open_checkpoint(path: str | os.PathLike, *, from_row: int = 0) -> Checkpoint:
    """The last complete generation of run directory ``path``, verified: every listed file present
    with its size and checksum, the parts' row counts and times strictly increasing and not after
    the state's time. ``from_row`` (default 0: the whole series) is the first row of the stored
    series that ``Checkpoint.series`` keeps: a resume asks for the rows from
    :attr:`RunDir.carry_from` on, so its memory is bounded by the open slip, not by the run
    (every part is verified all the same, one at a time). A format-1 directory is read (and
    repaired in memory, see the module docstring). Raises :class:`RunDirectoryError` saying what
    is missing and what is intact, or :class:`~granfault.errors.SnapshotError` for a damaged state."""
    p = Path(path)
    if not (p / MANIFEST).is_file():
        return _open_legacy(p, from_row)
    m = RunDir(p)._read_manifest()
    assert m is not None
    intact: list[dict[str, Any]] = []
    frames: list[pl.DataFrame] = []

    def damaged(what: str) -> RunDirectoryError:
        kept = (f"the series up to t = {intact[-1]['t_last']:.6g} ({len(intact)} of {len(m['parts'])} parts)"
                if intact else "no part of the series")
        return RunDirectoryError(
            f"run directory {p} is damaged: {what}. Intact: {kept}; the state at t = {m['time']:.6g} "
            f"is {'intact' if state_ok else 'damaged'}. A resume needs the whole series before the state: "
            f"restore the file from a copy, or start a new run")

    st = p / m["state"]["file"]
    state = st.read_bytes() if st.is_file() else b""
    state_ok = len(state) == m["state"]["bytes"] and _sha(state) == m["state"]["sha256"]
    first, t_prev = 0, -math.inf
    for part in m["parts"]:
        df = _read_part(p, part, damaged)
        if df.height:
            _check_series(p, df, float(m["time"]), after=t_prev)
            t_prev = float(df["t"][-1])
        if first + df.height > from_row:
            frames.append(df.slice(max(0, from_row - first)))
        first += df.height
        intact.append(part)
    for part in m.get("slips", NO_SLIPS)["parts"]:
        _read_part(p, part, damaged)
    if not st.is_file():
        raise damaged(f"the state {m['state']['file']} is missing")
    if not state_ok:
        raise damaged(f"the state {m['state']['file']} does not match its checksum (changed or truncated)")
    series = pl.concat(frames) if frames else None
    return Checkpoint(state, series, float(m["time"]), int(m["step"]), int(m["generation"]), [])


def _check_series(p: Path, series: pl.DataFrame, time: float, after: float = -math.inf) -> None:
    """Refuse times not strictly increasing (from ``after`` on, the last time of the part before)
    or later than the state's ``time``."""
    t = series["t"]
    if float(t[0]) <= after or (t.len() > 1 and not bool((t.diff().drop_nulls() > 0).all())):
        raise RunDirectoryError(f"run directory {p} is damaged: the time series' times are not strictly increasing")
    if float(t[-1]) > time * (1 + 1e-12) + 1e-9:
        raise RunDirectoryError(f"run directory {p} is damaged: the time series reaches t = {float(t[-1]):.6g}, "
                                f"after the saved state's t = {time:.6g}")


def _open_legacy(p: Path, from_row: int) -> Checkpoint:
    """A format-1 directory: ``state.gfs`` + ``timeseries.parquet`` written one after the other
    (the series from row ``from_row`` on)."""
    from granfault.system import System
    from granfault.tables import read_parquet

    st, ts = p / LEGACY_STATE, p / LEGACY_SERIES
    if not st.is_file():
        raise RunDirectoryError(f"run directory {p} holds no checkpoint (neither {MANIFEST} nor {LEGACY_STATE}); "
                                f"nothing can be resumed, start a new run")
    state = st.read_bytes()
    sim = System.from_bytes(state)
    time, step = sim.time, sim.step
    notes = [f"converted a format-1 directory (state at t = {time:.6g})"]
    if not ts.is_file():
        if step == 0:
            return Checkpoint(state, None, time, step, 0, notes)
        raise RunDirectoryError(f"run directory {p} is damaged: {LEGACY_SERIES} is missing; the state at "
                                f"t = {time:.6g} is intact but the series recorded before it is lost, so the "
                                f"slip catalogue cannot be completed; restore the file or start a new run")
    try:
        series, _ = read_parquet(ts)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise RunDirectoryError(f"run directory {p} is damaged: {LEGACY_SERIES} is not readable Parquet "
                                f"({exc}); the state at t = {time:.6g} is intact; restore the file or start a new "
                                f"run") from None
    ahead = series["t"] > time * (1 + 1e-12) + 1e-9
    if ahead.any():
        notes.append(f"dropped {int(ahead.sum())} rows recorded after the saved state (an interrupted checkpoint)")
        series = series.filter(~ahead)
    if series.height:
        _check_series(p, series, time)
    series = series.slice(from_row)
    return Checkpoint(state, series if series.height else None, time, step, 0, notes)


class SignalGuard:
    """SIGINT and SIGTERM raise :class:`KeyboardInterrupt` (the engine turns it into
    :class:`~granfault.errors.Interrupted` between chunks), except inside :meth:`critical`
    sections (a checkpoint), where the signal waits until the section ends. ``received`` is the
    last signal's name. Use as a context manager; the previous handlers come back on exit.
    Outside the main thread (a Dask worker) no handler is installed."""

    def __init__(self) -> None:
        self.received: str | None = None
        self._depth = 0
        self._pending = False
        self._ignoring = False
        self._old: dict[int, Any] = {}

    def ignore(self) -> None:
        """From now on only note signals (the run is already stopping: its last checkpoint and
        tables are being written)."""
        self._ignoring = True
        self._pending = False

    def _handler(self, signum: int, frame: Any) -> None:
        self.received = signal.Signals(signum).name
        if self._ignoring:
            return
        if self._depth:
            self._pending = True
        else:
            raise KeyboardInterrupt(self.received)

    def __enter__(self) -> SignalGuard:
        import threading

        # only the main thread may set handlers; elsewhere (a Dask worker's thread) the host
        # process handles the signals and the run is stopped with it
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)

    @contextmanager
    def critical(self) -> Iterator[None]:
        """A section that a signal does not cut short (it takes effect when the section ends)."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        if not self._depth and self._pending and not self._ignoring:
            self._pending = False
            raise KeyboardInterrupt(self.received)
