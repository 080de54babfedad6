"""Error against run time: work-precision studies of the integrator (issue "accuracy").

Four studies, each a polars table with one row per time step (t_c/dt from about 5 to 100) and
the wall time it cost, so a user sees what accuracy a time step buys:

1. :func:`collisions` — binary collisions against the analytic e and t_c, averaged over the
   phase of contact onset (its spread is reported too);
2. :func:`elastic_drift` — an elastic frictionless packing: energy drift per unit time;
3. :func:`fault_observables` — the quick fault's friction during stick, mean slip size and slip
   recurrence against a small-dt reference, with seed-to-seed error bars;
4. :func:`divergence` — how fast two clones separate after a 1e-12 nudge (how long
   trajectories stay comparable at all).

Each study runs every scheme of :data:`SCHEMES` (column ``scheme``): velocity Verlet with
half-step velocities in the dashpots (LAMMPS's scheme) and ``onset`` (the same, with the first
and last step of each linear contact integrated from its onset and to its end). Wall times are
taken with the schemes alternated within one run (A B A B), so that their ratio is fair on a
shared machine; :func:`equal_error_ratio` reads the ratio of wall time at equal error.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import polars as pl

import granfault as gf
from granfault import _core
from granfault.contact import contact_time, hertz_contact_time

__all__ = [
    "SCHEMES",
    "STEPS_PER_CONTACT",
    "collisions",
    "divergence",
    "elastic_drift",
    "equal_error_ratio",
    "expected_first_order",
    "fault_observables",
    "lyapunov_rate",
    "step_cost",
]

#: Default resolutions t_c/dt of the studies.
STEPS_PER_CONTACT = (5, 7, 10, 14, 20, 35, 50, 100)

#: The schemes every study compares, in the order they alternate.
SCHEMES = gf.SCHEMES


def collisions(steps_per_contact: Sequence[float] = STEPS_PER_CONTACT, *, restitution: float = 0.8,
               kn: float = 2000.0, wall: bool = False, phases: int = 16, v0: float = 1.0,
               schemes: Sequence[str] = SCHEMES, law: str = "hooke") -> pl.DataFrame:
    """Head-on collisions (μ = 0) at each t_c/dt over ``phases`` onset phases (k + 1/2)/phases
    (midpoints: a contact beginning exactly on a step is a case of measure zero), each scheme.
    ``law="hertz"``: the Hertz–Mindlin law with its e given at the impact speed (v_ref = v0),
    so that e and its closed-form t_c are the exact answers.

    Columns: scheme, steps_per_contact, dt, e_mean_error, e_spread (std of the relative error of
    e over phases), e_max_error, tc_mean_error, tc_spread, wall_per_collision [s].
    """
    meff = 1.0 if wall else 0.5
    tc = (contact_time(kn, meff, restitution) if law == "hooke"
          else hertz_contact_time(kn, meff, 0.25, restitution, v0))
    rows = []
    for s in steps_per_contact:
        dt = tc / s
        for scheme in schemes:
            t0 = time.perf_counter()
            res = [_core.collision(kn=kn, restitution=restitution, mu=0.0, wall=wall, v0=v0, dt=dt,
                                   phase=(k + 0.5) / phases, scheme=scheme, law=law, v_ref=v0)
                   for k in range(phases)]
            wall_t = (time.perf_counter() - t0) / phases
            de = np.array([r["restitution"] / restitution - 1 for r in res])
            dtc = np.array([r["duration"] / tc - 1 for r in res])
            rows.append({"scheme": scheme, "steps_per_contact": float(s), "dt": dt, "e_mean_error": float(de.mean()),
                         "e_spread": float(de.std()), "e_max_error": float(np.abs(de).max()),
                         "tc_mean_error": float(dtc.mean()), "tc_spread": float(dtc.std()),
                         "wall_per_collision": wall_t})
    return pl.DataFrame(rows)


def _packing(n_side: int = 6, seed: int = 0, *, contact: gf.Contact | None = None, dt: float = 1e-3,
             scheme: str = "verlet") -> gf.System:
    """A dense elastic frictionless periodic packing (jittered lattice at spacing 0.98 d) between
    two walls, with ``min_contact_steps=1`` (``contact``: default e = 1, μ = 0, k_n = 2000)."""
    rng = np.random.default_rng(seed)
    a = 0.98
    g = (np.arange(n_side) + 0.5) * a
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) + rng.uniform(-0.02, 0.02, (n_side**3, 3))
    vel = rng.normal(0, 0.3, pos.shape)
    plate_xy = [[(i + 0.5) * a, (j + 0.5) * a] for i in range(n_side) for j in range(n_side)]
    walls = [gf.Body(np.array([[x, y, z] for x, y in plate_xy]), mass=1.0)
             for z in (pos[:, 2].min() - 1.0, pos[:, 2].max() + 1.0)]
    c = gf.Contact(restitution=1.0, mu=0.0) if contact is None else contact
    return gf.System(pos, lx=n_side * a, ly=n_side * a, velocities=vel, bodies=walls, grain_grain=c, dt=dt,
                     track_energy=True, min_contact_steps=1, scheme=scheme)


def elastic_drift(steps_per_contact: Sequence[float] = STEPS_PER_CONTACT, *, t_end: float = 20.0,
                  n_side: int = 6, schemes: Sequence[str] = SCHEMES) -> pl.DataFrame:
    """Energy error of an elastic, frictionless packing between fixed walls (e = 1, μ = 0), each
    scheme from the same state, the schemes alternated at each resolution.

    Columns: scheme, steps_per_contact, dt, drift_per_time (|E(t_end) − E(0)| / (E(0) t_end)),
    max_error (max over samples of |E − E0|/E0), wall [s].
    """
    base = _packing(n_side)
    t0c = base.contact_scales()[0].t_0
    rows = []
    for s in steps_per_contact:
        for scheme in schemes:
            sim = gf.System.from_bytes(base.to_bytes())
            sim.dt = t0c / s
            sim.scheme = scheme
            sim.energy_guard = None  # the energy error is what is measured here, to the end
            e0 = sim.energy_books().energy
            worst = 0.0
            t0 = time.perf_counter()
            for k in range(1, 11):
                sim.run(until=t_end * k / 10)
                worst = max(worst, abs(sim.energy_books().energy / e0 - 1))
            wall = time.perf_counter() - t0
            drift = abs(sim.energy_books().energy / e0 - 1) / t_end
            rows.append({"scheme": scheme, "steps_per_contact": float(s), "dt": sim.dt, "drift_per_time": drift,
                         "max_error": worst, "wall": wall})
    return pl.DataFrame(rows)


def step_cost(*, schemes: Sequence[str] = SCHEMES, n_side: int = 6, steps: int = 2000, rounds: int = 7,
              dt_steps_per_contact: float = 10.0) -> pl.DataFrame:
    """Wall time per step of the elastic packing with each scheme: ``rounds`` blocks of
    ``steps`` steps per scheme, the schemes alternated block by block (A B A B ...) from the
    same state, the median block kept (the machine is shared: one block can be slowed).

    Columns: scheme, wall_per_step [s], ratio (over the first scheme's)."""
    base = _packing(n_side)
    base.dt = base.contact_scales()[0].t_0 / dt_steps_per_contact
    sims = {}
    for scheme in schemes:
        sims[scheme] = gf.System.from_bytes(base.to_bytes())
        sims[scheme].scheme = scheme
        sims[scheme].energy_guard = None
        sims[scheme].steps(600)  # past the engine's measured choice of instruction set
    times: dict[str, list[float]] = {s: [] for s in schemes}
    for _ in range(rounds):
        for scheme in schemes:
            t0 = time.perf_counter()
            sims[scheme].steps(steps)
            times[scheme].append((time.perf_counter() - t0) / steps)
    med = {s: float(np.median(v)) for s, v in times.items()}
    first = med[schemes[0]]
    return pl.DataFrame([{"scheme": s, "wall_per_step": med[s], "ratio": med[s] / first} for s in schemes])


def equal_error_ratio(table: pl.DataFrame, error: str, wall: str, *, at: float = 10.0,
                      reference: str = "verlet", other: str = "onset") -> tuple[float, str]:
    """Wall time of ``other`` over that of ``reference`` at the error ``reference`` has at
    t_c/dt = ``at``: ``other``'s log wall time interpolated linearly in log |error| between its
    two points that bracket it. Returns (ratio, relation): ``"="`` when bracketed; ``"<="`` when
    even ``other``'s cheapest point is more accurate (the ratio at that point bounds it); ``""``
    and NaN when ``other``'s curve never comes down to that error. Below 1: ``other`` is cheaper
    at equal error."""
    ref = table.filter((pl.col("scheme") == reference) & (pl.col("steps_per_contact") == at))
    if ref.height != 1:
        return float("nan"), ""
    target, cost = abs(ref[error][0]), ref[wall][0]
    o = table.filter(pl.col("scheme") == other).sort("steps_per_contact")
    e, w = np.log(np.abs(o[error].to_numpy())), np.log(o[wall].to_numpy())
    lt = np.log(target)
    for k in range(len(e) - 1):
        lo, hi = sorted((e[k], e[k + 1]))
        if lo <= lt <= hi and e[k] != e[k + 1]:
            f = (lt - e[k]) / (e[k + 1] - e[k])
            return float(np.exp(w[k] + f * (w[k + 1] - w[k])) / cost), "="
    if len(e) and e[0] <= lt:
        return float(np.exp(w[0]) / cost), "<="
    return float("nan"), ""


def fault_observables(dts: Sequence[float] = (5e-3, 2.5e-3, 1.25e-3), *, seeds: Sequence[int] = (0, 1),
                      until: float = 1500.0, fault: dict | None = None, threads: int = 2,
                      schemes: Sequence[str] = SCHEMES) -> pl.DataFrame:
    """The fault's observables against the smallest dt, seed by seed.

    Each seed's fault is prepared once (at the paper dt, Verlet) and then driven with each dt
    and each scheme (alternated) from the same state. Observables: friction during stick (mean
    σ/P over samples with plate speed below V/10), mean slip size and mean recurrence time of
    slips larger than 0.1 d; and the energy-balance residual (E − E0 − W + D)/max(|W|, D, |E0|)
    of the books since the drive began (a dense frictional packing's error indicator).
    Columns: scheme, dt, steps_per_contact, seed, stick_friction, energy_residual, mean_slip,
    recurrence, n_slips, wall, and for each observable its relative error against the
    reference: the smallest dt of the same seed with Verlet.
    """
    # the review's geometry, loaded to its threshold so that slips come within ``until``
    # (thinner gouges lock up between these rough plates)
    fault = fault or {"lx": 10.0, "ly": 10.0, "width": 10.0, "prestretch": 1.0}
    rows = []
    for seed in seeds:
        f0 = gf.Fault(**fault, seed=seed, threads=threads)
        for dt in dts:
            for scheme in schemes:
                f = f0.clone()
                f.dt = dt
                f.scheme = scheme
                t0 = time.perf_counter()
                f.run(until=until)
                wall = time.perf_counter() - t0
                ts = f.timeseries()
                v = f.params.v_drive
                stick = ts.filter(pl.col("plate_vx").abs() < 0.1 * v)["friction"].mean()
                sl = f.slips(min_size=0.1).filter(pl.col("complete"))
                books = f.energy_books()
                rows.append({"scheme": scheme, "dt": dt, "steps_per_contact": f.contact_scales()[0].t_0 / dt,
                             "seed": seed, "stick_friction": stick, "energy_residual": books.residual / books.scale,
                             "mean_slip": sl["size"].mean() if len(sl) else float("nan"),
                             "recurrence": float(np.diff(sl["t_start"].to_numpy()).mean()) if len(sl) > 1
                             else float("nan"),
                             "n_slips": len(sl), "wall": wall})
    df = pl.DataFrame(rows)
    ref = df.filter((pl.col("dt") == min(dts)) & (pl.col("scheme") == "verlet")).select(
        "seed", *[pl.col(c).alias(c + "_ref") for c in ("stick_friction", "mean_slip", "recurrence")])
    df = df.join(ref, on="seed")
    for c in ("stick_friction", "mean_slip", "recurrence"):
        df = df.with_columns(((pl.col(c) / pl.col(c + "_ref")) - 1).alias(c + "_error")).drop(c + "_ref")
    return df


def divergence(*, nudge: float = 1e-12, until: float = 200.0, every: float = 1.0, fault: dict | None = None,
               seed: int = 1, threads: int = 2) -> pl.DataFrame:
    """Two copies of a driven fault, one grain nudged by ``nudge`` d along x at t = 0.

    Columns: t, max_separation (max over grains of |Δr|), rms_separation, plate_dx (difference of
    the top plates' x). The growth rate of log(rms) before saturation is the fault's Lyapunov
    exponent: beyond ~|log(nudge)|/λ the two trajectories are no longer comparable grain by grain.
    """
    fault = fault or {"lx": 6.0, "ly": 6.0, "width": 4.0, "prestretch": 0.9}
    a = gf.Fault(**fault, seed=seed, threads=threads)
    b = a.clone()
    pos = b.positions()
    v = b.velocities()
    # a position nudge through the velocities of one step: x += nudge happens in the next drift
    v[0, 0] += nudge / b.dt
    b.set_velocities(v)
    b.steps(1)
    v = b.velocities()
    v[0, 0] -= nudge / b.dt
    b.set_velocities(v)
    a.steps(1)
    rows = []
    t = a.time
    while t < until - 1e-9:
        t = min(until, t + every)
        gf.run_many([a, b], until=t, threads=threads)
        d = a.positions(unwrapped=True) - b.positions(unwrapped=True)
        r = np.linalg.norm(d, axis=1)
        rows.append({"t": a.time, "max_separation": float(r.max()), "rms_separation": float(np.sqrt((r**2).mean())),
                     "plate_dx": a.body(1).pos[0] - b.body(1).pos[0]})
    del pos
    return pl.DataFrame(rows)


def lyapunov_rate(div: pl.DataFrame, *, floor: float = 1e-10, ceiling: float = 1e-3) -> float:
    """Growth rate of log(rms separation) between ``floor`` and ``ceiling`` (least squares)."""
    d = div.filter((pl.col("rms_separation") > floor) & (pl.col("rms_separation") < ceiling))
    if d.height < 3:
        return float("nan")
    return float(np.polyfit(d["t"].to_numpy(), np.log(d["rms_separation"].to_numpy()), 1)[0])


def expected_first_order(coll: pl.DataFrame) -> float:
    """Slope of log|mean e error| against log(t_c/dt) (about −1: first order); one scheme's rows."""
    x = np.log(coll["steps_per_contact"].to_numpy())
    y = np.log(np.abs(coll["e_mean_error"].to_numpy()))
    return float(np.polyfit(x, y, 1)[0])
