"""Endogenous acoustic oscillations (review §4c "Endogenous activation", §4d "Mechanisms").

From a running fault, a replica with the drive stopped (V = 0) is branched at time t and sampled
every ``sample_every`` steps over t' ∈ [t, t + window]: grain velocities, the top plate's
velocity, and every ``snapshot_every`` samples the contacts (for the rattlers). Optionally the
replica carries a perturbation (P+ of :mod:`granfault.replicas.protocol`) or records grain positions (for
trajectories: per-grain positions are sampled only when asked).

Per branch time (:func:`analyse`):

- C(t, t') and |Ĉ(t, ω)| (:mod:`granfault.endogenous.velocity_correlation`) for the
  *components* of :data:`GRAIN_COMPONENTS` — ``xyz`` the review's C of the full grain velocities,
  ``x``, ``y``, ``z`` one component each (the standing wave of Eq. 4.1 is vertical) — in each
  *reference* of :data:`~granfault.endogenous.velocity_correlation.REFERENCES` (``raw``, the
  review's, then ``global`` and ``layer``), and for the collective signals of
  :data:`COLLECTIVE_COMPONENTS` (reference ``raw``): ``layer_mean_z`` the z velocity of the
  grains' height layers (exactly what the ``layer`` reference removes), ``plate_x`` and
  ``plate_z`` the top plate's velocity. A collective signal's C is normalised by its mean square
  over the window, not by its value at t (**choice**: it may pass through zero at t).
- P(θ) of θ_i = angle(v_i, z) (:mod:`granfault.endogenous.velocity_angles`), pooled over the
  samples every ``snapshot_every`` in t' ∈ [t, t + ANGLE_WINDOW] (**choice**: ANGLE_WINDOW = 10,
  the duration τ of the P+ perturbation, so perturbed and unperturbed replicas are compared over
  the time the perturbation acts; pooling gives ~20 × N angles, and the counting errors are
  optimistic because successive samples are correlated). In the three references, for all grains
  and for the backbone.
- rattlers (:mod:`granfault.endogenous.rattlers`) by both criteria.

:func:`endogenous_scan` runs this at branch times t_s − lead before a slip of a run directory
and after its end, and returns the tables (written as Parquet with metadata by ``granfault
endogenous run``). Every table has ``lead`` = t_s − t (negative after the slip's start) and
``phase`` (``before`` a slip's start, ``after`` its end).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from granfault.endogenous import rattlers as R
from granfault.endogenous.velocity_angles import angle_histogram, velocity_angles
from granfault.endogenous.velocity_correlation import (
    REFERENCES,
    autocorrelation,
    detrend,
    in_reference,
    layer_means,
    spectral_peak,
    spectrum,
)
from granfault.errors import InvalidParameterError

__all__ = [
    "ANGLE_TABLES",
    "ANGLE_WINDOW",
    "COLLECTIVE_COMPONENTS",
    "GRAIN_COMPONENTS",
    "PEAK_BAND",
    "PEAK_LEADS",
    "TABLES",
    "VelocityRecord",
    "analyse",
    "angle_fractions",
    "angle_tables",
    "correlations",
    "endogenous_scan",
    "measured_peaks",
    "sample_velocities",
    "snapshot_angles",
]

#: Time span of pooled angles after the branch time (choice: τ of the P+ perturbation).
ANGLE_WINDOW = 10.0
#: Tables of one unperturbed branch point (:func:`analyse`), and those of a P+ replica.
TABLES = ("correlation", "spectrum", "angles", "angle_fractions", "rattlers")
ANGLE_TABLES = ("angles", "angle_fractions", "rattlers")
#: Band searched for the measured ω_AF, rad per time unit.
PEAK_BAND = (0.5 * math.pi, 10 * math.pi)
#: Largest lead t_s − t of the branch times averaged for the measured ω_AF (choice: the review
#: sees the AF peak build up near slips).
PEAK_LEADS = 20.0
#: Components of the grains' C (each in every reference) and their velocity axes.
GRAIN_COMPONENTS = {"xyz": slice(0, 3), "x": slice(0, 1), "y": slice(1, 2), "z": slice(2, 3)}
#: Collective signals (reference ``raw`` only): the layers' mean v_z and the top plate's v.
COLLECTIVE_COMPONENTS = ("layer_mean_z", "plate_x", "plate_z")


@dataclass
class VelocityRecord:
    """A sampled V = 0 replica.

    ``t0`` branch time; ``t`` (n,) sample times; ``v`` (n, N, 3) grain velocities; ``z0`` (N,)
    grain heights at t0; ``plate_v`` (n, 3) top-plate velocity; ``snapshots`` (K,) sample indices
    of the contact snapshots, ``held`` (K, N) and ``contacts`` (K, N) their held masks and touching
    counts; ``positions`` (n, N, 3) unwrapped, or None; ``perturbation`` its kind or "none".
    """

    t0: float
    t: np.ndarray
    v: np.ndarray
    z0: np.ndarray
    plate_v: np.ndarray
    snapshots: np.ndarray
    held: np.ndarray
    contacts: np.ndarray
    positions: np.ndarray | None = None
    perturbation: str = "none"


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameterError(f"invalid parameter `{name}`: an integer >= 1, got {value!r}")
    return int(value)


def sample_velocities(fault, *, window: float = 40.0, sample_every: int = 4, snapshot_every: int = 25,
                      positions: bool = False, perturbation=None, keep_drive: bool = False,
                      threads: int = 1) -> VelocityRecord:
    """Branch a V = 0 replica at the fault's time and sample it (the fault is not advanced).

    window : time span sampled (default 40 — a choice: ~25 periods at ω_AF ≈ 1.3π, resolution
        2π/40 = 0.05π).
    sample_every : steps between samples (default 4 = 0.02 time units: resolves ω up to ~157).
    snapshot_every : samples between contact snapshots (default 25 = 0.5 time units).
    positions : also record unwrapped grain positions (default False).
    perturbation : a :class:`granfault.replicas.protocol.Perturbation` applied from the branch time, or None.
    keep_drive : branch the driven run instead (V kept, default False): the other reading of the
        review's "unperturbed evolution".
    """
    from granfault.fault.scene import BOTTOM, TOP
    from granfault.replicas.protocol import branch

    if not (isinstance(window, (int, float)) and math.isfinite(window) and window > 0):
        raise InvalidParameterError(f"invalid parameter `window`: must be > 0, got {window}")
    sample_every = _positive_int(sample_every, "sample_every")
    snapshot_every = _positive_int(snapshot_every, "snapshot_every")
    rep = branch(fault, stop_drive=not keep_drive)
    rep.threads = threads
    if perturbation is not None:
        perturbation.apply(rep)
    n = round(window / (fault.dt * sample_every)) + 1
    ng = rep.n_particles
    t, v, pv = np.empty(n), np.empty((n, ng, 3)), np.empty((n, 3))
    pos = np.empty((n, ng, 3)) if positions else None
    z0 = rep.positions()[:, 2] - rep.body(BOTTOM).pos[2]
    snaps, held, counts = [], [], []
    for k in range(n):
        if k:
            rep.steps(sample_every)
        t[k], v[k], pv[k] = rep.time, rep.velocities(), rep.body(TOP).vel
        if pos is not None:
            pos[k] = rep.positions(unwrapped=True)
        if k % snapshot_every == 0:
            c = rep.contacts()
            snaps.append(k)
            held.append(R.held(c, ng))
            counts.append(R.contact_counts(c, ng))
    return VelocityRecord(t0=fault.time, t=t, v=v, z0=z0, plate_v=pv, snapshots=np.array(snaps),
                          held=np.array(held), contacts=np.array(counts), positions=pos,
                          perturbation="none" if perturbation is None else perturbation.kind)


def correlations(rec: VelocityRecord) -> dict[tuple[str, str], np.ndarray]:
    """C(t, t') keyed by (component, reference): every grain component in every reference, and
    the collective signals in ``raw`` (see the module doc)."""
    out = {}
    lm = layer_means(rec.v, rec.z0)  # the layer reference and the layers' v_z both need it
    for ref, v in (("raw", rec.v), ("global", in_reference(rec.v, rec.z0, "global")), ("layer", rec.v - lm)):
        for comp, axes in GRAIN_COMPONENTS.items():
            out[comp, ref] = autocorrelation(v[:, :, axes])
    collective = {"layer_mean_z": lm[:, :, 2], "plate_x": rec.plate_v[:, 0:1], "plate_z": rec.plate_v[:, 2:3]}
    for name, sig in collective.items():
        c = sig @ sig[0]                              # Σ_j s_j(t) s_j(t') over the signal's entries
        ms = float(np.mean(np.einsum("kj,kj->k", sig, sig)))
        out[name, "raw"] = c / ms if ms > 0 else np.zeros(len(sig))
    return out


def snapshot_angles(rec: VelocityRecord, backbone: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """(reference, grains, θ in degrees) of the velocities at the snapshots in [t, t +
    ANGLE_WINDOW], in each reference (raw, global, layer), for all grains and the backbone."""
    k = rec.snapshots[rec.t[rec.snapshots] <= rec.t0 + ANGLE_WINDOW + 1e-9]
    out = []
    for ref in REFERENCES:
        v = in_reference(rec.v[k], rec.z0, ref)
        for grains, mask in (("all", np.ones(len(backbone), bool)), ("backbone", backbone)):
            out.append((ref, grains, velocity_angles(v[:, mask])))
    return out


def angle_tables(angles: list[tuple[str, str, np.ndarray]], rec: VelocityRecord, *, bins: int = 18) -> pl.DataFrame:
    """P(θ) of each set of :func:`snapshot_angles` of ``rec``."""
    parts = [angle_histogram(th, bins=bins).with_columns(pl.lit(grains).alias("grains"), pl.lit(ref).alias("reference"))
             for ref, grains, th in angles]
    return pl.concat(parts).with_columns(pl.lit(rec.t0).alias("t"), pl.lit(rec.perturbation).alias("perturbation"))


def angle_fractions(angles: list[tuple[str, str, np.ndarray]], rec: VelocityRecord) -> pl.DataFrame:
    """Fractions of each set of :func:`snapshot_angles` of ``rec`` in three windows of θ in
    [0°, 180°]: ``near_90`` |θ − 90°| < 10° (isotropic 0.174), ``below_45`` θ < 45° (0.146),
    ``within_45_of_z`` θ < 45° or θ > 135° (0.293)."""
    rows = [{"reference": ref, "grains": grains, "n_angles": len(th),
             "near_90": float(np.mean(np.abs(th - 90.0) < 10.0)), "below_45": float(np.mean(th < 45.0)),
             "within_45_of_z": float(np.mean((th < 45.0) | (th > 135.0)))} for ref, grains, th in angles]
    return pl.DataFrame(rows).with_columns(pl.lit(rec.t0).alias("t"), pl.lit(rec.perturbation).alias("perturbation"))


def analyse(rec: VelocityRecord, *, lead: float, omegas: np.ndarray, bins: int = 18) -> dict[str, pl.DataFrame]:
    """The tables of one branch time: correlation, spectrum, angles, angle_fractions, rattlers
    (module doc)."""
    h = float(rec.t[1] - rec.t[0]) if len(rec.t) > 1 else 1.0
    corr, spec = [], []
    for (comp, ref), c in correlations(rec).items():
        om, amp = spectrum(detrend(c), h, omegas=omegas)
        key = [pl.lit(comp).alias("component"), pl.lit(ref).alias("reference")]
        corr.append(pl.DataFrame({"t_prime": rec.t, "C": c}).with_columns(key))
        spec.append(pl.DataFrame({"omega": om, "C_hat": amp}).with_columns(key))
    old = R.rattlers_by_contacts(rec.contacts.mean(axis=0))
    new = R.rattlers_by_holding(rec.held)
    angles = snapshot_angles(rec, ~new)
    stamp = [pl.lit(rec.t0).alias("t"), pl.lit(float(lead)).alias("lead")]
    return {
        "correlation": pl.concat(corr).with_columns(stamp),
        "spectrum": pl.concat(spec).with_columns(stamp),
        "angles": angle_tables(angles, rec, bins=bins).with_columns(pl.lit(float(lead)).alias("lead")),
        "angle_fractions": angle_fractions(angles, rec).with_columns(pl.lit(float(lead)).alias("lead")),
        "rattlers": pl.DataFrame([{"t": rec.t0, "lead": float(lead), "perturbation": rec.perturbation,
                                   "fraction_contacts": float(old.mean()), "fraction_held": float(new.mean()),
                                   "held_mean": float(rec.held.mean()),
                                   "mean_contacts": float(rec.contacts.mean()), "n_grains": len(new)}]),
    }


def measured_peaks(spec: pl.DataFrame, *, max_lead: float = PEAK_LEADS, band=PEAK_BAND) -> dict[str, float]:
    """Per ``component/reference``: the ω of the peak of |Ĉ| averaged over the branch times
    before the slip with lead ≤ ``max_lead`` (default 20), searched in ``band`` (default
    0.5π–10π); NaN without a peak (a maximum on the band's edge)."""
    out = {}
    near = spec.filter((pl.col("lead") > 0) & (pl.col("lead") <= max_lead))
    for (comp, ref), d in sorted(near.group_by(["component", "reference"]), key=lambda g: g[0]):
        mean = d.group_by("omega").agg(pl.col("C_hat").mean()).sort("omega")
        out[f"{comp}/{ref}"] = spectral_peak(mean["omega"].to_numpy(), mean["C_hat"].to_numpy(), band=band)
    return out


def _sample_point(state: bytes, params: dict[str, Any], preparation: dict[str, Any], lead: float,
                  runs: list[tuple[Any, bool, tuple[str, ...]]], window: float, sample_every: int, omegas: np.ndarray,
                  keep_drive: bool, threads: int) -> tuple[list[tuple[str, pl.DataFrame]], VelocityRecord | None]:
    """Sweep task of :func:`endogenous_scan`: one branch point. Each run ``(perturbation or None,
    with positions, table names kept)`` samples a V = 0 replica of the restored fault and keeps
    those tables of :func:`analyse`; returns them in order, and the record with positions if any."""
    from granfault.fault.scene import params_from_dict
    from granfault.replicas.protocol import branch_from_bytes

    fault = branch_from_bytes(state, params_from_dict(params), preparation, stop_drive=False)
    tables: list[tuple[str, pl.DataFrame]] = []
    record = None
    for pert, with_pos, names in runs:
        rec = sample_velocities(fault, window=window, sample_every=sample_every, positions=with_pos,
                                perturbation=pert, keep_drive=keep_drive, threads=threads)
        tabs = analyse(rec, lead=lead, omegas=omegas)
        tables += [(name, tabs[name]) for name in names]
        if with_pos:
            record = rec
    return tables, record


def endogenous_scan(run_dir, *, slip: int, leads: Sequence[float], after: Sequence[float] = (),
                    perturbed_leads: Sequence[float] = (20.0, 5.0), trajectory_leads: Sequence[float] = (),
                    omega_p: float | None = None, alpha_p: float = 0.05, keep_drive: bool = False,
                    window: float = 40.0,
                    sample_every: int = 4, omegas: np.ndarray | None = None, threads: int = 1, workers: int = 1,
                    client: Any = None, cache_dir: str | Path | None = None,
                    progress: bool = True) -> dict[str, Any]:
    """V = 0 replicas branched at t_s − lead before slip ``slip`` of a run directory, and after it.

    leads : t_s − t (> 0) of the unperturbed replicas before the slip's start t_s (C, Ĉ, P(θ),
        rattlers).
    after : delays t − t_e (≥ 0) after the slip's end t_e of further unperturbed replicas (the
        review's panels g–i); their ``lead`` t_s − t is negative (default none).
    perturbed_leads : where a second replica gets P+ (α = ``alpha_p``, default 0.05; ω =
        ``omega_p``, default Eq. 4.1 of the run's W and k_n; τ = 10) for P(θ) (default 20 and 5).
    trajectory_leads : where grain positions are recorded too (default none), for the tables
        ``trajectories`` (:mod:`granfault.endogenous.trajectories`; the grains are chosen at the
        largest of these leads and followed at all of them) and ``orbits`` (every grain's orbit
        axes, :mod:`granfault.endogenous.orbits`).
    keep_drive : every replica keeps the drive V (default False: V = 0, the review's replica);
        the driven run is the other reading of the review's "unperturbed evolution".
    threads : engine threads per replica (default 1).
    workers, client : where the branch points run (:func:`granfault.sweep.sweep`: default one
        after the other in this process; ``workers`` local processes; or a ``distributed.Client``);
        the tables are the same bit for bit.
    cache_dir : where the branch states are cached (default ``RUN_DIR/branch_states``,
        :func:`granfault.replicas.scan.states_from_run`).
    progress : progress lines (stderr, default True).

    Returns the tables of :func:`analyse` concatenated over the branch points (angles and rattlers
    of the perturbed replicas too), each with ``phase`` (``before``/``after``), ``trajectories``
    and ``orbits`` when asked, ``omega_af`` (:func:`measured_peaks`), ``omega_p``, ``alpha_p`` and
    the slip (with its end ``t_end``).
    """
    from granfault.fault.scene import params_from_dict
    from granfault.replicas.protocol import periodic
    from granfault.replicas.response import omega_af_eq41
    from granfault.replicas.scan import branch_times, slip_info, states_from_run
    from granfault.sweep import sweep
    from granfault.tables import read_parquet

    slips = read_parquet(Path(run_dir) / "slips.parquet")[0]
    info_slip = slip_info(slips, slip)
    t_s = info_slip["t_s"]
    info_slip["t_end"] = t_end = float(slips["t_end"][slip])
    delays = sorted({float(x) for x in after})
    if any(not (math.isfinite(x) and x >= 0) for x in delays):
        raise InvalidParameterError(f"invalid parameter `after`: every delay after the slip's end must be >= 0, "
                                    f"got {delays}")
    if delays and not info_slip["complete"]:
        raise InvalidParameterError(f"invalid parameter `after`: slip {slip} has not ended in the run; "
                                    f"choose a complete slip or no `after` delays")
    before = sorted({float(x) for x in (*leads, *perturbed_leads, *trajectory_leads)})
    offsets = {t_s - t_end - x: x for x in delays}  # lead of an after point -> its delay
    all_leads = before + list(offsets)
    times = branch_times(t_s, before) + [t_end + x for x in delays]
    points, info = states_from_run(run_dir, times, threads=threads, progress=progress, cache_dir=cache_dir)
    params = params_from_dict(info["params"])
    if omega_p is None:
        omega_p = omega_af_eq41(width=params.width, kn=params.kn)
    pplus = periodic("P+", alpha=alpha_p, omega=omega_p)
    om = np.linspace(0.05, 12 * math.pi, 480) if omegas is None else np.asarray(omegas, dtype=float)
    parts: dict[str, list[pl.DataFrame]] = {name: [] for name in TABLES}
    traj: dict[float, VelocityRecord] = {}
    near = lambda x, xs: any(abs(x - y) < 1e-6 for y in xs)  # noqa: E731
    unperturbed = (*leads, *offsets)
    argsets, keys = [], []
    for bp in points:
        lead_key = min(all_leads, key=lambda x: abs(x - (t_s - bp.t)))
        runs: list[tuple[Any, bool, tuple[str, ...]]] = []
        if near(lead_key, (*unperturbed, *trajectory_leads)):
            runs.append((None, near(lead_key, trajectory_leads),
                         TABLES if near(lead_key, unperturbed) else ANGLE_TABLES))
        if near(lead_key, perturbed_leads):
            runs.append((pplus, False, ANGLE_TABLES))
        argsets.append((bp.state, info["params"], info["preparation"], lead_key, runs, window, sample_every, om,
                        keep_drive, threads))
        keys.append(lead_key)
    results = sweep(_sample_point, argsets, workers=workers, client=client, progress=progress, label="branch points")
    for lead_key, (tables, record) in zip(keys, results):
        # offset: the lead before the slip, the delay after its end (what pools across slips)
        stamp = [pl.lit("before" if lead_key > 0 else "after").alias("phase"),
                 pl.lit(lead_key if lead_key > 0 else offsets[lead_key]).alias("offset")]
        for name, df in tables:
            parts[name].append(df.with_columns(stamp))
        if record is not None:
            traj[lead_key] = record
    out: dict[str, Any] = {name: pl.concat(dfs) for name, dfs in parts.items() if dfs}
    out["omega_af"] = measured_peaks(out["spectrum"]) if "spectrum" in out else {}
    if traj:
        from granfault.endogenous.trajectories import choose_grains, orbits, trajectories

        far = traj[max(traj)]
        if far.positions is None:
            raise InvalidParameterError("the trajectory replicas were sampled without positions")
        grains = choose_grains(far.positions[0], ~R.rattlers_by_holding(far.held), lx=params.lx, ly=params.ly)
        out["trajectories"] = pl.concat([trajectories(rec, grains, lead=lead, backbone=~R.rattlers_by_holding(rec.held))
                                         for lead, rec in sorted(traj.items())])
        out["orbits"] = pl.concat([orbits(rec, lead=lead, backbone=~R.rattlers_by_holding(rec.held))
                                   for lead, rec in sorted(traj.items())])
    out.update(omega_p=float(omega_p), alpha_p=float(alpha_p), slip=info_slip)
    return out
