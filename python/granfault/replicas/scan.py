"""Scan driver: branch replicas before a slip over grids of perturbations, locally or on Dask.

Given a fault at a time before a target slip (or saved states at the branch times), the scan

1. takes the branch points t = t_s − lead for a grid of ``leads`` (t_s = ``t_start`` of the slip
   in the catalogue: the last quiet sample before the plate moves — a choice) and saves each
   as state bytes (:func:`branch_states`);
2. for each branch point, branches one unperturbed replica per τ and one replica per
   perturbation of the grid (kinds × α × ω × τ), drive stopped, and runs them together in Rust
   without the GIL (:func:`granfault.run_many`);
3. writes one row per perturbed replica (schema :data:`RESPONSE_SCHEMA`).

Local and Dask runs give bitwise the same table: a task receives only the branch point's state
bytes, the fault parameters and the perturbations (plain data, never a live object), replicas are
deterministic whatever the thread count, replica ids are fixed by the grid (branch index ×
perturbation index, in the canonical order of :meth:`ResponseGrid.perturbations`), and rows are
sorted by replica id. Each branch point is one task of :func:`granfault.sweep.sweep` (``threads``
engine threads per task), in this process, in local worker processes or on a Dask client.

From a run directory (:func:`states_from_run`) the branch states are recomputed by preparing
the fault again from its seed and running it forward (both are bitwise reproducible); every
branch time that falls on a recorded sample is checked against the recorded plate position and
a mismatch is an error. States are cached in ``RUN_DIR/branch_states/`` for later scans.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError, InvalidTypeError
from granfault.replicas.protocol import (
    DROP_DURATION,
    KINDS,
    PERIODIC_KINDS,
    Perturbation,
    RestCriterion,
    branch_from_bytes,
    plate_x,
    susceptibilities,
)
from granfault.sweep import sweep

__all__ = [
    "RESPONSE_SCHEMA",
    "SUSCEPTIBILITY_SCHEMA",
    "TAU_READINGS",
    "BranchPoint",
    "ResponseGrid",
    "branch_states",
    "branch_times",
    "geometric_omegas",
    "load_states",
    "omega_grid",
    "resolve_tau",
    "scan_response",
    "scan_slips",
    "scan_susceptibility",
    "select_slips",
    "slip_info",
    "states_from_run",
]

#: Columns of the response table written by :func:`scan_response` (one row per perturbed replica).
RESPONSE_SCHEMA: dict[str, Any] = {
    "replica": pl.Int64,          # replica id: branch index × n_perturbations + perturbation index
    "seed": pl.Int64,             # seed of the fault's preparation
    "slip": pl.Int64,             # index of the target slip in the catalogue (−1: none given)
    "t": pl.Float64,              # branch time (exact step time)
    "t_s": pl.Float64,            # slip time (t_start in the catalogue)
    "lead": pl.Float64,           # t_s − t
    "slip_size": pl.Float64,      # Δx_slip(t_s) (catalogue size, d)
    "kind": pl.String,            # P+, P-, sigma+, sigma-
    "alpha": pl.Float64,          # relative amplitude α
    "omega": pl.Float64,          # angular frequency ω (rad per time unit)
    "tau": pl.Float64,            # duration τ
    "t_obs": pl.Float64,          # observation delay after the perturbation (Δx read at t + τ + t_obs)
    "steps_per_period": pl.Float64,
    "sigma_t": pl.Float64,        # σ(t) at the branch time
    "x_ref": pl.Float64,          # x_0(t + τ + t_obs), unperturbed replica
    "x_pert": pl.Float64,         # x_α(t + τ + t_obs)
    "dx": pl.Float64,             # Δx = x_pert − x_ref (d)
    "response": pl.Float64,       # Π = Δx/(α P0) (P±) or Σ = Δx/(α σ(t)) (σ±); NaN for α = 0
    "response_name": pl.String,   # "Pi" or "Sigma"
}

#: Columns of the susceptibility table written by :func:`scan_susceptibility`.
SUSCEPTIBILITY_SCHEMA: dict[str, Any] = {
    "replica": pl.Int64, "seed": pl.Int64, "slip": pl.Int64, "slip_kind": pl.String,
    "t": pl.Float64, "t_s": pl.Float64, "lead": pl.Float64, "slip_size": pl.Float64,
    "alpha": pl.Float64, "duration": pl.Float64,
    "chi": pl.Float64,            # χ_α(t) over backbone grains (d per unit pressure)
    "chi_all": pl.Float64,        # χ_α(t) over all grains, rattlers included
    "rms_dr": pl.Float64,         # sqrt(mean |r^α − r^0|²) over backbone grains at rest (d)
    "rms_dr_all": pl.Float64,     # the same over all grains
    "n_backbone": pl.Int64,       # grains that are not rattlers in either replica
    "n_grains": pl.Int64,
    "t_rest": pl.Float64,         # time after t at which the pair was compared
    "at_rest": pl.Boolean,        # False: not at rest by max_time (slipping)
    "plate_dx": pl.Float64,       # x_α − x_0 of the top plate then
    "chi_tight": pl.Float64,      # χ_α compared again at rest by v_rest / tighten (convergence check)
    "rms_dr_tight": pl.Float64,
    "t_rest_tight": pl.Float64,
    "at_rest_tight": pl.Boolean,
    "chi_change": pl.Float64,     # |chi_tight / chi − 1|
}


# -- grids ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ResponseGrid:
    """The perturbations of a response scan: every combination of kinds × α × ω × τ.

    kinds : subset of ``("P+", "P-", "sigma+", "sigma-")``; alphas ≥ 0; omegas > 0; taus > 0;
    t_obs ≥ 0: observation delay after each perturbation (see :mod:`granfault.replicas.protocol`).
    """

    kinds: tuple[str, ...] = PERIODIC_KINDS
    alphas: tuple[float, ...] = (0.01,)
    omegas: tuple[float, ...] = ()
    taus: tuple[float, ...] = (10.0,)
    t_obs: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kinds", "alphas", "omegas", "taus"):
            v = getattr(self, name)
            if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
                raise InvalidTypeError(f"invalid argument `{name}`: expected a sequence, got {v!r}")
            object.__setattr__(self, name, tuple(v))
            if not getattr(self, name):
                raise InvalidParameterError(f"invalid parameter `{name}`: give at least one value")
        for k in self.kinds:
            if k not in PERIODIC_KINDS:
                raise InvalidParameterError(
                    f"invalid parameter `kinds`: {k!r}; choose from {list(PERIODIC_KINDS)}")
        if not (math.isfinite(self.t_obs) and self.t_obs >= 0):
            raise InvalidParameterError(f"invalid parameter `t_obs`: must be >= 0, got {self.t_obs}")
        self.perturbations()  # validates α, ω, τ

    def perturbations(self) -> list[Perturbation]:
        """Canonical order: kind (P+, P-, sigma+, sigma- order), then α, ω, τ ascending."""
        kinds = sorted(set(self.kinds), key=KINDS.index)
        return [Perturbation(k, a, w, tau) for k in kinds for a in sorted(set(map(float, self.alphas)))
                for w in sorted(set(map(float, self.omegas))) for tau in sorted(set(map(float, self.taus)))]

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def geometric_omegas(lo: float, hi: float, n: int) -> tuple[float, ...]:
    """n angular frequencies spaced geometrically from lo to hi (both included)."""
    if not (lo > 0 and hi > lo and n >= 2):
        raise InvalidParameterError(f"invalid parameter `omegas`: need 0 < lo < hi and n >= 2, got {lo}, {hi}, {n}")
    return tuple(float(w) for w in np.geomspace(lo, hi, int(n)))


#: The three readings of τ in the review (§4c(i) text: τ = 10; Fig. 9 caption: 10/ω_AF and 1/ω_AF).
TAU_READINGS = ("10", "10/omega_af", "1/omega_af")


def resolve_tau(reading: str | float, omega_af: float | None = None) -> float:
    """τ from a reading: a number (``"10"``, 10.0) or ``"C/omega_af"`` (C/ω_AF, needs ``omega_af``)."""
    if isinstance(reading, (int, float)) and not isinstance(reading, bool):
        return float(reading)
    text = str(reading).strip().lower().replace(" ", "")
    if "/" in text:
        num, den = text.split("/", 1)
        if den not in ("omega_af", "omegaaf", "w_af"):
            raise InvalidParameterError(f"invalid parameter `tau`: {reading!r}; use a number or C/omega_af")
        if omega_af is None or not (math.isfinite(omega_af) and omega_af > 0):
            raise InvalidParameterError(f"invalid parameter `tau`: {reading!r} needs ω_AF > 0, got {omega_af}")
        try:
            return float(num) / float(omega_af)
        except ValueError:
            raise InvalidParameterError(f"invalid parameter `tau`: cannot read {reading!r}") from None
    try:
        return float(text)
    except ValueError:
        raise InvalidParameterError(f"invalid parameter `tau`: cannot read {reading!r}") from None


def omega_grid(omega_af: float, *, lo: float = 0.2 * math.pi, hi: float = 20 * math.pi, n_dense: int = 7,
               n_below: int = 3, n_above: int = 5) -> tuple[float, ...]:
    """The ω grid of a Δt_a(ω) scan: ``n_dense`` geometric points from 0.5 ω_AF to 2 ω_AF (both
    included), ``n_below`` from ``lo`` up to (not including) 0.5 ω_AF and ``n_above`` after 2 ω_AF
    up to ``hi``. Defaults: 7 + 3 + 5 = 15 frequencies from 0.2π to 20π; neighbouring points in
    the dense band differ by a factor 4^(1/6) = 1.26, so a peak of relative width ≳ 25 % (the
    review's Fig. 9: one point above the rest at 1.4π) is resolved by ≥ 1 point either side.
    """
    if not (omega_af > 0 and lo > 0 and lo < 0.5 * omega_af and 2 * omega_af < hi):
        raise InvalidParameterError(f"invalid parameter `omega_af`: need lo < ω_AF/2 and 2 ω_AF < hi, got "
                                    f"ω_AF = {omega_af}, lo = {lo}, hi = {hi}")
    if n_dense < 6 or n_below < 1 or n_above < 1:
        raise InvalidParameterError("invalid parameter `n_dense`: need n_dense >= 6, n_below, n_above >= 1")
    dense = np.geomspace(0.5 * omega_af, 2 * omega_af, n_dense)
    below = np.geomspace(lo, 0.5 * omega_af, n_below + 1)[:-1]
    above = np.geomspace(2 * omega_af, hi, n_above + 1)[1:]
    return tuple(float(w) for w in np.concatenate([below, dense, above]))


def select_slips(slips: pl.DataFrame, which: str, *, max_lead: float = 0.0, t_max: float = math.inf,
                 min_gap: float = 0.0, min_size: float = 0.0) -> list[int]:
    """Indices of the catalogue's slips to scan: ``"large"``, ``"micro"``, ``"all"`` or a comma list
    of indices. Only complete slips with t_s − ``max_lead`` ≥ 0 and t_s ≤ ``t_max`` are kept; with
    ``min_gap`` a slip is dropped when the previous slip ends less than ``min_gap`` before its
    earliest branch time (**choice**: the branch points then straddle the previous slip); with
    ``min_size`` slips smaller than it (d) are dropped."""
    which = which.strip().lower()
    if which in ("large", "micro", "all"):
        idx = [i for i, k in enumerate(slips["kind"].to_list()) if which == "all" or k == which]
    else:
        try:
            idx = [int(v) for v in which.split(",") if v.strip()]
        except ValueError:
            raise InvalidParameterError(f"invalid parameter `slips`: {which!r}; use large, micro, all or "
                                        "a comma list of indices") from None
        for i in idx:
            slip_info(slips, i)  # validates
    ends = slips["t_end"].to_list() if "t_end" in slips.columns else [None] * len(slips)
    out = []
    for i in idx:
        info = slip_info(slips, i)
        if not info["complete"] or info["t_s"] - max_lead < 0 or info["t_s"] > t_max or info["size"] < min_size:
            continue
        if min_gap > 0 and i > 0 and ends[i - 1] is not None and ends[i - 1] > info["t_s"] - max_lead - min_gap:
            continue
        out.append(i)
    return out


# -- slips and branch points ----------------------------------------------------------------
def slip_info(slips: pl.DataFrame, index: int) -> dict[str, Any]:
    """``{"slip", "t_s", "size", "kind", "complete"}`` of row ``index`` of a slip catalogue."""
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
        raise InvalidTypeError(f"invalid argument `slip`: expected an integer index, got {index!r}")
    n = len(slips)
    if not 0 <= index < n:
        raise InvalidParameterError(
            f"invalid parameter `slip`: index {index} is not in the catalogue, which has {n} slip(s) "
            f"(valid: 0..{n - 1})" if n else "invalid parameter `slip`: the slip catalogue is empty; "
            "run the fault longer so that it slips")
    row = slips.row(int(index), named=True)
    return {"slip": int(index), "t_s": float(row["t_start"]), "size": float(row["size"]), "kind": row["kind"],
            "complete": bool(row["complete"])}


def branch_times(t_s: float, leads: Sequence[float], *, t_min: float = 0.0) -> list[float]:
    """Branch times t_s − lead, ascending; every lead must be > 0 and the time ≥ ``t_min``."""
    out = []
    for lead in leads:
        lead = float(lead)
        if not (math.isfinite(lead) and lead > 0):
            raise InvalidParameterError(f"invalid parameter `leads`: every lead t_s − t must be > 0, got {lead}")
        if t_s - lead < t_min - 1e-9:
            raise InvalidParameterError(
                f"invalid parameter `leads`: lead {lead} puts the branch time {t_s - lead:.6g} before the "
                f"source's time {t_min:.6g}; use leads <= {t_s - t_min:.6g}")
        out.append(t_s - lead)
    if len(set(out)) != len(out):
        raise InvalidParameterError("invalid parameter `leads`: leads must be distinct")
    return sorted(out)


@dataclass(frozen=True)
class BranchPoint:
    """A state to branch replicas from: its exact time and ``Fault.to_bytes`` data."""

    t: float
    state: bytes = field(repr=False)


def branch_states(source, times: Sequence[float], *, check: pl.DataFrame | None = None,
                  progress: bool = False) -> list[BranchPoint]:
    """Advance a clone of ``source`` through ``times`` (ascending) and save the state at each.

    ``source`` is not modified. The state is taken at the first step time ≥ each requested time
    (``BranchPoint.t`` is that exact time). ``check``: a recorded time series of the same run;
    every branch time that is one of its samples is compared with its ``plate_x`` and a mismatch
    raises :class:`InvalidParameterError` (the re-run does not reproduce the recording).
    """
    times = sorted(float(t) for t in times)
    if times and times[0] < source.time - 1e-9:
        raise InvalidParameterError(
            f"invalid parameter `times`: {times[0]} is before the source's time {source.time}")
    f = source.clone()
    f.record(None)
    out = []
    rec = None if check is None else (check["t"].to_numpy(), check["plate_x"].to_numpy())
    for t in times:
        f.run(until=t)
        if rec is not None:
            k = np.searchsorted(rec[0], f.time - 1e-9)
            if k < len(rec[0]) and abs(rec[0][k] - f.time) < 1e-9 and plate_x(f) != rec[1][k]:
                raise InvalidParameterError(
                    f"the re-run does not reproduce the recorded run at t = {f.time}: plate x "
                    f"{plate_x(f)!r} vs recorded {rec[1][k]!r}; branch from saved states instead")
        out.append(BranchPoint(f.time, f.to_bytes()))
    return out


def load_states(paths: Sequence[str | Path]) -> list[BranchPoint]:
    """Branch points from saved state files (``Fault.save``/``System.save``), sorted by time."""
    from granfault.system import System

    pts = []
    for p in paths:
        data = Path(p).read_bytes()
        pts.append(BranchPoint(System.from_bytes(data).time, data))
    if not pts:
        raise InvalidParameterError("invalid parameter `states`: no state files given")
    return sorted(pts, key=lambda b: b.t)


def states_from_run(run_dir: str | Path, times: Sequence[float], *, threads: int = 2,
                    cache: bool = True, progress: bool = True,
                    cache_dir: str | Path | None = None) -> tuple[list[BranchPoint], dict[str, Any]]:
    """Branch points of a run directory at ``times``, recomputed (or read from the cache).

    Returns the points and the run info (``run.json``). The fault is prepared again from the
    run's parameters and seed and driven to each time; the result is checked against the
    recorded time series (see :func:`branch_states`). With ``cache``, states are kept in
    ``RUN_DIR/branch_states/t<time>.gfs`` (or ``cache_dir``: use it for a run directory that
    another process is still writing) and reused.
    """
    from granfault.cli import rundir
    from granfault.fault.scene import Fault, params_from_dict
    from granfault.system import System

    out_dir, info = rundir.read_run(run_dir)
    if info.get("scene") != "fault":
        raise InvalidParameterError(f"invalid parameter `DIR`: {out_dir} is not a fault run")
    cdir = Path(cache_dir) if cache_dir is not None else out_dir / "branch_states"
    key = {round(float(t), 6): cdir / f"t{float(t):.6f}.gfs" for t in times}
    points: dict[float, BranchPoint] = {}
    if cache and cdir.is_dir():
        for t, path in key.items():
            if path.is_file():
                data = path.read_bytes()
                points[t] = BranchPoint(System.from_bytes(data).time, data)
    missing = [t for t in key if t not in points]
    if missing:
        params = params_from_dict(info["params"])
        series = rundir.read_timeseries(out_dir)
        if progress:
            print(f"granfault: re-running the fault to t = {max(missing):.1f} for {len(missing)} branch states ...",
                  flush=True)
        src = Fault.from_params(params, threads=threads)
        for t, bp in zip(sorted(missing), branch_states(src, sorted(missing), check=series)):
            points[t] = bp
            if cache:
                cdir.mkdir(parents=True, exist_ok=True)
                rundir.write_atomic(key[t], bp.state)  # a kill mid-write leaves no truncated state
    return [points[t] for t in sorted(points)], info


# -- tasks (module level: picklable for Dask) -----------------------------------------------
def _response_task(state: bytes, params: dict[str, Any], preparation: dict[str, Any],
                   perts: list[tuple], t_obs: float, threads: int) -> list[dict[str, Any]]:
    from granfault.fault.scene import params_from_dict
    from granfault.replicas.protocol import responses

    fault = branch_from_bytes(state, params_from_dict(params), preparation, stop_drive=False)
    return responses(fault, [Perturbation(*p) for p in perts], t_obs=t_obs, threads=threads)


def _susceptibility_task(state: bytes, params: dict[str, Any], preparation: dict[str, Any],
                         alphas: list[float], duration: float, rest: dict[str, Any],
                         threads: int) -> list[dict[str, Any]]:
    from granfault.fault.scene import params_from_dict

    fault = branch_from_bytes(state, params_from_dict(params), preparation, stop_drive=False)
    return susceptibilities(fault, alphas, duration=duration, rest=RestCriterion(**rest), threads=threads)


def _as_points(points: Sequence[BranchPoint]) -> list[BranchPoint]:
    pts = list(points)
    if not pts:
        raise InvalidParameterError("invalid parameter `points`: no branch points")
    for p in pts:
        if not isinstance(p, BranchPoint):
            raise InvalidTypeError(f"invalid argument `points`: expected BranchPoint objects, got {type(p)}")
    return sorted(pts, key=lambda p: p.t)


def scan_response(points: Sequence[BranchPoint], *, params, preparation: dict[str, Any] | None = None,
                  grid: ResponseGrid, slip: dict[str, Any] | None = None, threads: int = 1,
                  workers: int = 1, client: Any = None, progress: bool = False) -> pl.DataFrame:
    """The response table of a scan (schema :data:`RESPONSE_SCHEMA`, rows sorted by replica id).

    points : branch points (:func:`branch_states`, :func:`states_from_run`).
    params, preparation : the fault's :class:`~granfault.fault.scene.FaultParams` and preparation facts.
    grid : the perturbations (:class:`ResponseGrid`).
    slip : ``{"slip", "t_s", "size"}`` of the target slip (:func:`slip_info`); None → lead and
        slip_size are NaN, slip = −1.
    threads : engine threads per branch point (the replicas of one branch point run in parallel
        over them, default 1).
    workers, client : where the branch points run (:func:`granfault.sweep.sweep`: default one
        after the other in this process; ``workers`` local processes; or a ``distributed.Client``);
        the table is bitwise the same.
    progress : progress line over replicas (stderr, default False).

    Under-resolved frequencies are refused before anything runs (see :mod:`granfault.replicas.protocol`).
    """
    pts = _as_points(points)
    perts = grid.perturbations()
    for p in perts:
        p.check_resolution(params.dt)
    pdict, prep = asdict(params), dict(preparation or {})
    ptuples = [(p.kind, p.alpha, p.omega, p.tau) for p in perts]
    argsets = [(bp.state, pdict, prep, ptuples, grid.t_obs, threads) for bp in pts]
    res = sweep(_response_task, argsets, workers=workers, client=client, progress=progress, label="replicas",
                weights=[len(perts)] * len(pts))
    return _table(res, len(perts), params, slip, RESPONSE_SCHEMA)


def scan_slips(jobs: Sequence[dict[str, Any]], *, grid: ResponseGrid, threads: int = 1, workers: int = 1,
               client: Any = None, progress: bool = False) -> pl.DataFrame:
    """One response scan over several slips (and seeds) in one pool: the rows of
    :func:`scan_response` for every job, concatenated (sorted by seed, slip, replica).

    jobs : dicts with ``points`` (branch points before the slip), ``params``, ``preparation``
        and ``slip`` (:func:`slip_info`), one per target slip. Every branch point of every job is
        one task of :func:`granfault.sweep.sweep`, so the pool stays busy across slips; the
        table is bitwise the one the per-slip scans would give.
    """
    perts = grid.perturbations()
    ptuples = [(p.kind, p.alpha, p.omega, p.tau) for p in perts]
    argsets, owner = [], []
    for j, job in enumerate(jobs):
        for p in perts:
            p.check_resolution(job["params"].dt)
        pdict, prep = asdict(job["params"]), dict(job.get("preparation") or {})
        for bp in _as_points(job["points"]):
            argsets.append((bp.state, pdict, prep, ptuples, grid.t_obs, threads))
            owner.append(j)
    if not argsets:
        raise InvalidParameterError("invalid parameter `jobs`: no branch points")
    res = sweep(_response_task, argsets, workers=workers, client=client, progress=progress, label="replicas",
                weights=[len(perts)] * len(argsets))
    parts = []
    for j, job in enumerate(jobs):
        mine = [r for r, o in zip(res, owner) if o == j]
        parts.append(_table(mine, len(perts), job["params"], job["slip"], RESPONSE_SCHEMA))
    return pl.concat(parts).sort(["seed", "slip", "replica"])


def _table(res: list[list[dict[str, Any]]], per_point: int, params, slip: dict[str, Any] | None,
           schema: dict[str, Any]) -> pl.DataFrame:
    """Rows of a scan: replica id = point index × ``per_point`` + item, the slip's fields and each
    result's columns of ``schema``; sorted by replica id."""
    s = slip or {}
    t_s = float(s.get("t_s", math.nan))
    rows = []
    for i, rs in enumerate(res):
        for j, r in enumerate(rs):
            rows.append({"replica": i * per_point + j, "seed": int(params.seed), "slip": int(s.get("slip", -1)),
                         "slip_kind": s.get("kind"), "t_s": t_s, "lead": t_s - r["t"],
                         "slip_size": float(s.get("size", math.nan)), **{k: r[k] for k in schema if k in r}})
    return pl.DataFrame([{k: row[k] for k in schema if k in row} for row in rows], schema=schema).sort("replica")


def scan_susceptibility(points: Sequence[BranchPoint], *, params, preparation: dict[str, Any] | None = None,
                        alphas: Sequence[float], duration: float = DROP_DURATION,
                        rest: RestCriterion = RestCriterion(), slip: dict[str, Any] | None = None,
                        threads: int = 1, workers: int = 1, client: Any = None,
                        progress: bool = False) -> pl.DataFrame:
    """χ_α(t) at each branch point for each α (schema :data:`SUSCEPTIBILITY_SCHEMA`).

    Arguments as in :func:`scan_response`; ``alphas`` the pressure-drop amplitudes, ``duration``
    δt (default 0.1), ``rest`` the at-rest criterion (:class:`~granfault.replicas.protocol.RestCriterion`).
    """
    from granfault.replicas.protocol import pressure_drop

    pts = _as_points(points)
    alphas = sorted(set(float(a) for a in alphas))
    if not alphas:
        raise InvalidParameterError("invalid parameter `alphas`: give at least one amplitude")
    for a in alphas:
        pressure_drop(a, duration=duration).check_resolution(params.dt)
    pdict, prep = asdict(params), dict(preparation or {})
    argsets = [(bp.state, pdict, prep, alphas, float(duration), rest.as_dict(), threads) for bp in pts]
    res = sweep(_susceptibility_task, argsets, workers=workers, client=client, progress=progress,
                label="replicas", weights=[len(alphas)] * len(pts))
    return _table(res, len(alphas), params, slip, SUSCEPTIBILITY_SCHEMA)
