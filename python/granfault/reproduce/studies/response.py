"""Replica response, susceptibility and ω_AF (review §2b, §4a–c): claims A1, R1–R5, S1, S2.

Every task branches replicas from the base fault runs (``fault/seed<k>``,
:func:`granfault.reproduce.studies.fault.base_runs`) with the commands of
docs/results/response.md (``granfault scan response``, ``granfault scan susceptibility``) or, for
the W and k_n series of Fig. 9 bottom, with the faults of ``granfault scan omega-max`` (one task
per fault). One ``response/states-seed<k>`` task per base run re-runs the fault from its seed once
through every branch time of that seed's scans and keeps the states; the scans then read them
(``--cache-dir``), so a seed is re-run once, not once per scan.

=========  ==========================================  =========================================
level      response scans (``scan response``)          χ_α, ω_AF, series
=========  ==========================================  =========================================
quick      seed 1: first 2 large slips (≥ 2 d), leads  χ_α: first large slip, leads 8, 32, α =
           2, 40; P±, σ±; 5 ω (0.84–2.13π); α =        0.005, 0.01; ω_AF: ringing at t = 1000 of a
           0.005, 0.01; τ = 10                         fresh seed-1 run, at the end of the base
                                                       run and at the scan's first branch point;
                                                       no series, no microslips (R5, S1 undecided)
standard   per seed (1, 2): 3 large slips, 10 leads    χ_α: 2 large slips (leads 1–128, ×2) and 2
           0.1–40, 15 ω around 1.34π, α = 0.005, 0.01, microslips (leads 0.5–32) per seed, α =
           τ = 10, 10/ω_AF, 1/ω_AF; linearity (first   0.0025–0.02; ω_AF: the bench protocol
           slip, α = 0.02, 0.05); far leads 60–200     (fresh run to t = 1000 and the end of each
                                                       base run); the 7 faults of the series
                                                       (t = 3500, seed 1, 2 slips, leads 10–200)
full       as standard over the 4 base seeds, twice    as standard, twice the slips; series
           the slips per seed                          seeds 1, 2
=========  ==========================================  =========================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from granfault.reproduce.plan import Context, Number, Study, Task, Verdict
from granfault.reproduce.studies.fault import base_runs
from granfault.reproduce.tasks import command

__all__ = ["CLAIMS", "STUDY", "rule_a1", "rule_r1", "rule_r2", "rule_r3", "rule_r4", "rule_r5", "rule_s1",
           "rule_s2", "tasks", "verdicts"]

CLAIMS = ("A1", "R1", "R2", "R3", "R4", "R5", "S1", "S2")

# -- protocol -------------------------------------------------------------------------------
#: The ω grid of the page's Fig. 9 scans is built around 1.34π (the ringing of the 6 × 6 fault),
#: fixed for every slip so that Δt_a(ω) can be averaged over slips.
GRID_AF = "1.34pi"
#: The quick level's ω: the five middle points of that grid (0.84, 1.06, 1.34, 1.69, 2.13π).
QUICK_OMEGAS = "0.8442pi,1.0637pi,1.34pi,1.6883pi,2.1271pi"
_FIG9 = ["--slips", "large", "--min-size", "2", "--omega-af", GRID_AF, "--no-measure-af"]

#: Per level: the response scans of each base run, name -> (slip choice, leads, other options).
#: ``slips`` is (which, min size, max slips); the options follow docs/results/response.md.
SCANS: dict[str, dict[str, dict[str, Any]]] = {
    "quick": {
        "scan": {"kind": "response", "slips": ("large", 2.0, 2), "leads": "2,40",
                 "args": ["--slips", "large", "--min-size", "2", "--omega-af", GRID_AF, "--omegas", QUICK_OMEGAS,
                          "--alphas", "0.005,0.01", "--taus", "10"]},
        "chi-large": {"kind": "susceptibility", "slips": ("large", 2.0, 1), "leads": "8,32",
                      "args": ["--slips", "large", "--min-size", "2", "--alphas", "0.005,0.01"]},
    },
    "standard": {
        "fig9": {"kind": "response", "slips": ("large", 2.0, 3), "leads": "0.1:40:10",
                 "args": [*_FIG9, "--alphas", "0.005,0.01", "--taus", "10,10/omega_af,1/omega_af"]},
        "linearity": {"kind": "response", "slips": ("large", 2.0, 1), "leads": "0.1:40:10",
                      "args": [*_FIG9, "--alphas", "0.02,0.05", "--taus", "10"]},
        "far": {"kind": "response", "slips": ("large", 2.0, 3), "leads": "60,100,150,200",
                "args": [*_FIG9, "--alphas", "0.005,0.01", "--taus", "10"]},
        "chi-large": {"kind": "susceptibility", "slips": ("large", 2.0, 2), "leads": "1:128:8",
                      "args": ["--slips", "large", "--min-size", "2", "--alphas", "0.0025,0.005,0.01,0.02"]},
        "chi-micro": {"kind": "susceptibility", "slips": ("micro", 0.0, 2), "leads": "0.5:32:7",
                      "args": ["--slips", "micro", "--alphas", "0.0025,0.005,0.01,0.02"]},
    },
}
SCANS["full"] = {name: {**s, "slips": (s["slips"][0], s["slips"][1], 2 * s["slips"][2])}
                 for name, s in SCANS["standard"].items()}

#: Which base runs a level scans (quick: seed 1 only, to stay within its CPU budget).
SEEDS_SCANNED = {"quick": 1, "standard": None, "full": None}

#: The series of Fig. 9 bottom (``granfault scan omega-max series --until 3500 --seeds 1 --leads
#: 10,40,100,200 --alphas 0.005 --kinds P-,P+ --max-slips 2``): (W, k_n) of the seven faults.
SERIES = ((5.0, 2000.0), (7.0, 2000.0), (10.0, 2000.0), (20.0, 2000.0), (10.0, 200.0), (10.0, 8000.0),
          (10.0, 20000.0))
SERIES_ARGS: dict[str, Any] = {"until": 3500.0, "leads": "10,40,100,200", "alphas": "0.005", "kinds": "P-,P+",
                               "taus": "10", "max_slips": 2}
SERIES_SEEDS: dict[str, tuple[int, ...]] = {"quick": (), "standard": (1,), "full": (1, 2)}

#: CPU seconds on one thread: one τ = 10 replica (2000 steps of 1546 particles, measured on the
#: page's scans: 4.3 equivalents/s on 2 cores, plus the per-branch overhead), one χ pair (the page:
#: 128 pairs in 642 s on 2 cores), the fault per time unit (the quick base run: 4000 in ~85 s).
CPU_REPLICA = 0.45
CPU_CHI_PAIR = 10.0
CPU_PER_TIME = 1 / 40


# -- tasks ----------------------------------------------------------------------------------
def _n_values(text: str) -> int:
    from granfault.replicas.cli import parse_values

    return len(parse_values(text, "values"))


def _option(args: Sequence[str], name: str, default: str) -> str:
    return args[list(args).index(name) + 1] if name in args else default


def _scan_cost(spec: dict[str, Any]) -> float:
    """Estimated CPU seconds of one scan of one base run (see :data:`CPU_REPLICA`)."""
    n_slips, n_leads = spec["slips"][2], _n_values(spec["leads"])
    args = spec["args"]
    n_alpha = _n_values(_option(args, "--alphas", "0.01"))
    if spec["kind"] == "susceptibility":
        return n_slips * n_leads * n_alpha * CPU_CHI_PAIR
    taus = [t for t in _option(args, "--taus", "10").split(",") if t]
    tau_units = sum(10.0 if t == "10" else (2.4 if t.startswith("10/") else 0.3) for t in taus) / 10
    n_omega = _n_values(_option(args, "--omegas", "0.2pi:20pi:15"))
    kinds = 4
    return n_slips * n_leads * (kinds * n_alpha * n_omega + len(taus)) * max(tau_units, 0.1) * CPU_REPLICA


def tasks(level: str) -> list[Task]:
    """The tasks of ``level`` (see the module docstring)."""
    runs = base_runs(level)
    if SEEDS_SCANNED[level] is not None:
        runs = runs[:SEEDS_SCANNED[level]]
    scans = SCANS[level]
    out: list[Task] = []
    for run in runs:
        tag = run.rsplit("seed", 1)[1]
        states = f"response/states-seed{tag}"
        plan = {name: {"slips": list(s["slips"]), "leads": s["leads"]} for name, s in scans.items()}
        out.append(Task(states, f"{__name__}:states_task", {"run": run, "scans": plan}, needs=(run,),
                        cost=_states_cost(level)))
        for name, s in scans.items():
            out.append(Task(f"response/{name}-seed{tag}", f"{__name__}:scan_task",
                            {"kind": s["kind"], "run": run, "states": states,
                             "args": [*s["args"], "--max-slips", str(s["slips"][2]), "--leads", s["leads"]]},
                            needs=(run, states), cost=_scan_cost(s)))
    # ω_AF far from slips: t = 1000 of a fresh run (the first large slip comes after t ≈ 1300) and
    # the end of each base run scanned (quick: seed 1 only)
    out.append(Task("response/omega-af", f"{__name__}:omega_af_task", {"runs": runs, "early": 1000.0},
                    needs=tuple(runs), cost=len(runs) * (1000 * CPU_PER_TIME + 10)))
    for seed in SERIES_SEEDS[level]:
        for w, kn in SERIES:
            scale = (w + 2) / 12 * max(1.0, math.sqrt(kn / 2000))
            out.append(Task(f"response/series-W{w:g}-kn{kn:g}-seed{seed}", f"{__name__}:series_task",
                            {"width": w, "kn": kn, "seed": seed, **SERIES_ARGS},
                            cost=2 * SERIES_ARGS["until"] * CPU_PER_TIME * scale + 250 * CPU_REPLICA))
    return out


def _states_cost(level: str) -> float:
    """The re-run to the last branch time (quick: slip 3 of seed 1 at t ≈ 2360; standard: the
    second microslip of seed 2 at t ≈ 6300)."""
    return {"quick": 2400, "standard": 6300, "full": 12000}[level] * CPU_PER_TIME


def _targets(run_dir: Path, which: str, min_size: float, max_slips: int, *, leads: str) -> list[float]:
    """The branch times that ``granfault scan ... --slips WHICH --min-size --max-slips --leads`` of
    ``run_dir`` uses (the selection of :mod:`granfault.replicas.cli`)."""
    from granfault.cli import rundir
    from granfault.replicas.cli import parse_values, slips_of
    from granfault.replicas.scan import branch_times, select_slips, slip_info

    out_dir, info = rundir.read_run(run_dir)
    values = parse_values(leads, "--leads")
    slips = slips_of(out_dir, info)
    chosen = select_slips(slips, which, max_lead=max(values), t_max=float(info.get("time", math.inf)),
                          min_size=min_size)[:max_slips]
    return [t for k in chosen for t in branch_times(slip_info(slips, k)["t_s"], values, t_min=0.0)]


def states_task(out: Path, inputs: Mapping[str, Path], threads: int, *, run: str,
                scans: Mapping[str, Mapping[str, Any]]) -> None:
    """Re-run the base run ``run`` once through the branch times of all ``scans`` and keep the
    states in ``out/seed<k>/`` (the cache layout of ``granfault scan --cache-dir``)."""
    from granfault.cli import rundir
    from granfault.replicas.scan import states_from_run

    times = sorted({t for s in scans.values() for t in _targets(inputs[run], *s["slips"], leads=s["leads"])})
    seed = rundir.read_run(inputs[run])[1]["params"]["seed"]
    states_from_run(inputs[run], times, threads=threads, progress=False, cache_dir=out / f"seed{seed}")


def scan_task(out: Path, inputs: Mapping[str, Path], threads: int, *, kind: str, run: str, states: str,
              args: Sequence[str]) -> None:
    """``granfault scan KIND RUN ARGS... --out out/KIND.parquet`` on the states of ``states``
    (linked into a private cache, removed afterwards; a state missing there is computed)."""
    cache = out / "cache"
    for d in inputs[states].glob("seed*"):
        (cache / d.name).mkdir(parents=True, exist_ok=True)
        for f in d.glob("*.gfs"):
            (cache / d.name / f.name).symlink_to(f.resolve())
    try:
        argv = ["scan", kind, inputs[run], *args, "--cache-dir", cache, "--threads", threads, "--processes", 1,
                "--quiet", "--out", out / f"{kind}.parquet"]
        command([str(a) for a in argv])
    finally:
        import shutil

        shutil.rmtree(cache, ignore_errors=True)


def omega_af_task(out: Path, inputs: Mapping[str, Path], threads: int, *, runs: Sequence[str],
                  early: float | None) -> None:
    """ω_AF of the paper fault from its ringing (``benches/omega_af_paper_fault.py``): after a
    δt = 0.1 drop of α = 0.01 (drive stopped), the peak of the spectrum within [1/4, 4] ×
    Eq. 4.1 (measured gap), at the end of each base run and, unless ``early`` is None, at
    t = ``early`` of a fresh run of the same seed (far from slips). Writes ``omega_af.parquet``."""
    from granfault.cli import rundir
    from granfault.fault.scene import Fault, params_from_dict
    from granfault.replicas.protocol import branch_from_bytes
    from granfault.tables import write_parquet

    rows = []
    for run in runs:
        _, info = rundir.read_run(inputs[run])
        params = params_from_dict(info["params"])
        cp = rundir.open_checkpoint(inputs[run])
        f = branch_from_bytes(cp.state, params, info["preparation"], stop_drive=False)
        rows.append(_ringing(f, "end of run", threads))
        if early is not None:
            fresh = Fault.from_params(params, threads=threads)
            fresh.run(until=early)
            rows.append(_ringing(fresh, f"t = {early:g}", threads))
    write_parquet(pl.DataFrame(rows), out / "omega_af.parquet", kind="response_omega_af",
                  metadata={"runs": list(runs), "alpha": 0.01, "duration": 0.1})


def _ringing(f, label: str, threads: int) -> dict[str, Any]:
    from granfault.replicas.protocol import ringing_spectrum
    from granfault.replicas.response import omega_af_eq41, peak_frequency

    gap = float(f.gap())
    eq = omega_af_eq41(width=gap, kn=f.params.kn)
    spec = ringing_spectrum(f, alpha=0.01, threads=threads)
    measured = peak_frequency(spec["omega"], spec["power"], band=(eq / 4, eq * 4))
    return {"branch": label, "seed": int(f.params.seed), "t": float(f.time), "width": float(f.params.width),
            "kn": float(f.params.kn), "gap": gap, "omega_af_eq41_gap": eq,
            "omega_af_eq41": omega_af_eq41(width=f.params.width, kn=f.params.kn), "omega_af_measured": measured,
            "resolved": _resolved(measured, eq, at_band_edge=not eq / 4 * 1.25 < measured < eq * 4 / 1.25)}


#: A ringing peak more than this factor from Eq. 4.1 is not the acoustic mode (the slow drift of
#: a pair during a slip; the page's seed-1 end of run at 0.38π against 1.16π) and counts as unresolved.
RESOLVED_FACTOR = 2.0


def _resolved(measured: float, eq41: float, *, at_band_edge: bool) -> bool:
    """Whether a ringing measurement resolved the mode: its peak is not at the edge of the search
    band (the scan's own test) and within :data:`RESOLVED_FACTOR` of Eq. 4.1 (measured gap)."""
    return not at_band_edge and 1 / RESOLVED_FACTOR <= measured / eq41 <= RESOLVED_FACTOR


def series_task(out: Path, inputs: Mapping[str, Path], threads: int, *, width: float, kn: float, seed: int,
                until: float, leads: str, alphas: str, kinds: str, taus: str, max_slips: int) -> None:
    """One fault of ``granfault scan omega-max``: the quick preset at (W, k_n) with its dt
    (:func:`granfault.replicas.series.series_params`), run to ``until``, then ``granfault scan
    response DIR --slips large --omegas auto`` (15 ω around its measured ω_AF) into
    ``out/response.parquet``."""
    from granfault.fault.cli import PRESETS
    from granfault.fault.scene import FaultParams
    from granfault.replicas.series import run_series, series_params

    base = FaultParams(**PRESETS["quick"]["params"])
    params = [p for p in series_params(base, seeds=[seed]) if (p.width, p.kn) == (width, kn)]
    (run_dir,) = run_series(out / "runs", params, until=until, threads=threads, progress=False)
    argv = ["scan", "response", run_dir, "--slips", "large", "--leads", leads, "--alphas", alphas, "--kinds", kinds,
            "--taus", taus, "--omegas", "auto", "--max-slips", max_slips, "--threads", threads, "--processes", 1,
            "--quiet", "--no-cache", "--out", out / "response.parquet"]
    command([str(a) for a in argv])


# -- reading the task outputs ---------------------------------------------------------------
def _tables(ctx: Context, stem: str, kind: str) -> list[tuple[pl.DataFrame, dict[str, Any]]]:
    """The tables ``response/<stem>-seed<k>/<kind>.parquet`` of every seed that ran."""
    from granfault.tables import read_parquet

    out = []
    for name in sorted(ctx.outputs):
        if name.startswith(f"response/{stem}-seed"):
            path = ctx.path(name) / f"{kind}.parquet"
            if path.is_file():
                out.append(read_parquet(path))
    return out


def _pooled(parts: list[tuple[pl.DataFrame, dict[str, Any]]]) -> tuple[pl.DataFrame | None, dict[str, Any]]:
    if not parts:
        return None, {}
    return pl.concat([d for d, _ in parts], how="vertical_relaxed"), dict(parts[0][1])


def _response(ctx: Context) -> tuple[pl.DataFrame | None, dict[str, Any]]:
    """The main response scan of the level (quick: ``scan``, else ``fig9``), pooled over seeds."""
    return _pooled(_tables(ctx, "scan" if ctx.level == "quick" else "fig9", "response"))


def _source_meta(meta: Mapping[str, Any]) -> dict[str, Any]:
    keep = ("params", "preparation", "slips", "grid", "tau_readings", "omega_af_used", "omega_af_measured", "gap",
            "alphas", "rest", "duration")
    return {k: meta[k] for k in keep if k in meta}


def _n_slips(df: pl.DataFrame) -> int:
    return df.select(["seed", "slip"]).n_unique()


def _sem(values: np.ndarray) -> float:
    return float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.nan


def _num(value: Any) -> float:
    """A polars scalar (``Series.min()``, ``.median()`` ...) as a float (NaN for None)."""
    return math.nan if value is None else float(value)


def _err(value: float) -> float | None:
    """An error for :class:`Number`: None when it is unknown (one sample)."""
    return value if math.isfinite(value) else None


def _plain_ticks(ax) -> None:
    """Plain numbers on a log x axis, without the crowded minor labels."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


# -- A1: the acoustic mode ------------------------------------------------------------------
#: |measured / Eq. 4.1 − 1| within which Eq. 4.1 (with the measured gap as W) counts as holding:
#: the page's faults agree to 0–4 % except k_n = 200 (16 %); 10 % is twice the largest spread of
#: the paper fault's own measurements (1.20–1.27π).
A1_TOL = 0.10
#: The review's value for W = 10, k_n = 2000, in units of π.
A1_REVIEW = (1.4, 1.5)


def rule_a1(ratios: Sequence[float], paper: Sequence[float], n_faults: int) -> str:
    """A1 from the ratios measured/Eq. 4.1 (measured gap) of every resolved measurement, the paper
    fault's measured ω_AF/π and the number of distinct (W, k_n) faults. Reproduced: every ratio
    within :data:`A1_TOL`, the paper fault in the review's 1.4–1.5π and at least 3 faults (the
    scaling tested); partly: at least half the ratios within the tolerance; else not reproduced."""
    if not ratios:
        return "undecided"
    ok = sum(abs(r - 1) <= A1_TOL for r in ratios)
    in_range = bool(paper) and all(A1_REVIEW[0] <= p <= A1_REVIEW[1] for p in paper)
    if ok == len(ratios) and in_range and n_faults >= 3:
        return "reproduced"
    return "partly" if ok >= len(ratios) / 2 else "not reproduced"


def _a1_rows(ctx: Context) -> pl.DataFrame:
    """Every ω_AF measurement: the ringing task's, each response scan's first branch point and the
    series' faults (columns source, width, kn, gap, omega_af_measured, omega_af_eq41_gap,
    omega_af_eq41, resolved)."""
    from granfault.replicas.response import omega_af_eq41
    from granfault.tables import read_parquet

    cols = ["source", "width", "kn", "gap", "omega_af_measured", "omega_af_eq41_gap", "omega_af_eq41", "resolved"]
    rows = []
    if "response/omega-af" in ctx.outputs:
        df = read_parquet(ctx.path("response/omega-af") / "omega_af.parquet")[0]
        for r in df.iter_rows(named=True):
            rows.append({**r, "source": f"seed {r['seed']}, {r['branch']} (t = {r['t']:.0f})"})
    scans = [("scan", p) for p in _tables(ctx, "scan", "response")]
    scans += [(name.removeprefix("response/"), read_parquet(ctx.path(name) / "response.parquet"))
              for name in sorted(ctx.outputs) if name.startswith("response/series-")]
    for label, (_, meta) in scans:
        if "omega_af_measured" not in meta or not math.isfinite(meta.get("omega_af_measured", math.nan)):
            continue
        p = meta["params"]
        rows.append({"source": f"{label}: first branch point (t = {meta.get('omega_af_t', math.nan):.0f})",
                     "width": float(p["width"]), "kn": float(p["kn"]), "gap": float(meta["gap"]),
                     "omega_af_measured": float(meta["omega_af_measured"]),
                     "omega_af_eq41_gap": float(meta["omega_af_eq41_gap"]),
                     "omega_af_eq41": omega_af_eq41(width=p["width"], kn=p["kn"]),
                     "resolved": _resolved(float(meta["omega_af_measured"]), float(meta["omega_af_eq41_gap"]),
                                           at_band_edge=bool(meta.get("omega_af_at_band_edge", False)))})
    if not rows:
        return pl.DataFrame(schema=dict.fromkeys(cols, pl.Float64) | {"source": pl.String, "resolved": pl.Boolean})
    return pl.DataFrame([{c: r[c] for c in cols} for r in rows]).with_columns(
        (pl.col("omega_af_measured") / pl.col("omega_af_eq41_gap")).alias("ratio_gap"),
        (pl.col("omega_af_measured") / pl.col("omega_af_eq41")).alias("ratio_nominal"))


def _verdict_a1(ctx: Context) -> Verdict:
    rows = _a1_rows(ctx)
    ok = rows.filter(pl.col("resolved"))
    paper = ok.filter((pl.col("width") == 10) & (pl.col("kn") == 2000))
    n_faults = ok.select(["width", "kn"]).n_unique() if ok.height else 0
    ratios = ok["ratio_gap"].to_list()
    verdict = rule_a1(ratios, (paper["omega_af_measured"] / math.pi).to_list(), n_faults)
    pv = paper["omega_af_measured"].to_numpy() / math.pi
    numbers = [Number("resolved measurements", ok.height, n=ok.height), Number("faults (W, k_n)", n_faults)]
    if paper.height:
        numbers += [Number("paper fault ω_AF measured", _num(pv.mean()), _err(_sem(pv)), "π", paper.height),
                    Number("paper fault Eq. 4.1, nominal W = 10", float(paper["omega_af_eq41"][0] / math.pi),
                           unit="π")]
    if ok.height:
        numbers += [Number("measured / Eq. 4.1 (measured gap), min", float(min(ratios))),
                    Number("measured / Eq. 4.1 (measured gap), max", float(max(ratios))),
                    Number("measured / Eq. 4.1 (nominal W), min", _num(ok["ratio_nominal"].min())),
                    Number("measured / Eq. 4.1 (nominal W), max", _num(ok["ratio_nominal"].max()))]
    summary = (f"{ok.height} resolved ringing measurement(s) on {n_faults} fault(s): measured / Eq. 4.1 (measured "
               f"gap) = {min(ratios):.2f}–{max(ratios):.2f}" if ratios else "no resolved ringing measurement")
    if paper.height:
        summary += f"; the paper fault rings at {pv.min():.2f}–{pv.max():.2f}π (the review: 1.4–1.5π)"
    details = (f"Rule: Eq. 4.1 holds where |measured / Eq. 4.1 − 1| ≤ {A1_TOL:g}, W taken as the measured gap "
               "between the plates and ρ = 6/π (the grains' density, m = d = 1). Reproduced when every resolved "
               "measurement agrees, the paper fault (W = 10, k_n = 2000) rings within the review's 1.4–1.5π and at "
               "least 3 faults test the scaling; partly when at least half of them agree; not reproduced "
               "otherwise. A measurement whose peak lies at the edge of the search band [1/4, 4] × Eq. 4.1, or more "
               f"than ×{RESOLVED_FACTOR:g} from it (the slow drift of a pair in a slip, not the mode), is unresolved "
               "and left out.",
               "The ringing: a δt = 0.1 pressure drop of α = 0.01 with the drive stopped, the spectrum of the "
               "z-velocity difference of the two replicas over 40 time units (`replicas.protocol."
               "ringing_spectrum`). " + ("At quick only the paper fault is measured (t = 1000 of a fresh run, the "
                                         "end of the base run and the scan's first branch point), so the scaling "
                                         "over W and k_n is not tested."
                                         if n_faults < 3 else "The series faults are measured at their first "
                                         "branch point, 200 before their first large slip."))
    figs = (_figure_a1(ctx, rows),) if rows.height else ()
    return Verdict("A1", verdict, summary, tuple(numbers), details, figs)


def _figure_a1(ctx: Context, rows: pl.DataFrame):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.6, 4.0))
    for res, marker in ((True, "o"), (False, "x")):
        g = rows.filter(pl.col("resolved") == res)
        if g.height:
            ax.plot(g["omega_af_eq41_gap"] / math.pi, g["omega_af_measured"] / math.pi, marker, ls="none",
                    label="measured gap" + ("" if res else " (unresolved)"))
    ax.plot(rows["omega_af_eq41"] / math.pi, rows["omega_af_measured"] / math.pi, "s", mfc="none", ls="none",
            label="nominal W")
    lim = [0, 1.15 * max(_num(rows["omega_af_measured"].max()), _num(rows["omega_af_eq41"].max())) / math.pi]
    ax.plot(lim, lim, "k-", lw=0.8)
    ax.axhspan(*A1_REVIEW, color="0.85", zorder=0, label="review, W = 10")
    ax.set(xlabel="Eq. 4.1 [π]", ylabel="ω_AF measured [π]", xlim=lim, ylim=lim)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return ctx.figure(fig, "omega_af", rows, "ω_AF measured from the ringing against Eq. 4.1 with the measured gap "
                      "(circles) and with the nominal W (squares); the grey band is the review's 1.4–1.5π.")


# -- R1, R2: the response Π / Σ ---------------------------------------------------------------
#: A difference counts when it exceeds this many combined standard errors over slips (the
#: page's peak test).
SIGMAS = 2.0
#: The review's linear regime is α < 0.05; the largest α of the page's grid below it.
LINEAR_CLAIM_ALPHA = 0.02
#: Fewer slips than this give no standard error, so no difference can be established.
MIN_SLIPS = 2
#: Leads up to this are "close to the slip" for R2 (the duration of one τ = 10 pulse).
NEAR_LEAD = 10.0


def _per_lead(df: pl.DataFrame, kind: str, column: str = "response") -> pl.DataFrame:
    """Per lead: the mean ± s.e. over slips of the median over ω of ``column`` for ``kind``, at the
    smallest α and τ = 10 (the text's)."""
    g = df.filter((pl.col("kind") == kind) & (pl.col("alpha") == df["alpha"].min()) & (pl.col("tau") == 10.0))
    per = g.group_by(["seed", "slip", "lead"]).agg(pl.col(column).median().alias("v"))
    return (per.group_by("lead").agg(pl.col("v").mean().alias("mean"),
                                     (pl.col("v").std(ddof=1) / pl.len().sqrt()).alias("sem"), pl.len().alias("n"))
            .with_columns(pl.col("sem").fill_null(math.nan)).sort("lead"))


def rule_r1(*, n_slips: int, grows: bool, advanced: bool, linear: bool) -> str:
    """R1: reproduced when Π₋ grows towards the slip, a slip is advanced and Π is linear up to
    :data:`LINEAR_CLAIM_ALPHA`; partly when some of the three hold; undecided below
    :data:`MIN_SLIPS` slips."""
    if n_slips < MIN_SLIPS:
        return "undecided"
    held = sum((grows, advanced, linear))
    return "reproduced" if held == 3 else ("partly" if held else "not reproduced")


def _verdict_r1(ctx: Context, df: pl.DataFrame | None, meta: dict[str, Any]) -> Verdict:
    from granfault.replicas.plots import figure_pi
    from granfault.replicas.response import advance_by_slip, linear_alphas, linearity_table

    if df is None:
        return Verdict("R1", "undecided", "no response scan ran")
    n = _n_slips(df)
    curve = _per_lead(df, "P-")
    near, far = curve.row(0, named=True), curve.row(-1, named=True)
    err = math.hypot(near["sem"], far["sem"])
    grows = bool(near["mean"] - far["mean"] > SIGMAS * err) if math.isfinite(err) else False
    adv = advance_by_slip(df.filter(pl.col("kind") == "P-"))
    advanced = bool((adv["dt_a"] > 0).any())
    lin_src = df.filter(pl.col("tau") == 10.0)
    extra = _pooled(_tables(ctx, "linearity", "response"))[0]
    if extra is not None:
        slips = extra.select("seed", "slip").unique()
        lin_src = pl.concat([lin_src.join(slips, on=["seed", "slip"], how="semi"), extra], how="vertical_relaxed")
    lin = linear_alphas(linearity_table(lin_src))
    a_lin = float(lin.filter(pl.col("kind") == "P-")["alpha_linear"][0])
    a_max = _num(lin_src["alpha"].max())
    linear = a_lin >= min(LINEAR_CLAIM_ALPHA, a_max)
    verdict = rule_r1(n_slips=n, grows=grows, advanced=advanced, linear=linear)
    numbers = (Number("Π₋ at the smallest lead", near["mean"], _err(near["sem"]), "d/P0", near["n"]),
               Number("Π₋ at the largest lead", far["mean"], _err(far["sem"]), "d/P0", far["n"]),
               Number("smallest lead", near["lead"]), Number("largest lead", far["lead"]),
               Number("largest α linear at every ω (P−)", a_lin, n=int(lin_src["alpha"].n_unique())),
               Number("P− cells with Δt_a > 0", int((adv["dt_a"] > 0).sum()), n=adv.height))
    summary = (f"{n} slip(s): Π₋ = {near['mean']:.2f} ± {near['sem']:.2f} at lead {near['lead']:g} against "
               f"{far['mean']:.2f} ± {far['sem']:.2f} at lead {far['lead']:g} ({'grows' if grows else 'no growth'}); "
               f"linear up to α = {a_lin:g} (tested to {a_max:g}); "
               f"{int((adv['dt_a'] > 0).sum())} of {adv.height} P− cells advance the slip")
    details = (f"Rule: three parts. Growth: the mean over slips of Π₋ (median over ω, smallest α, τ = 10) at the "
               f"smallest lead exceeds that at the largest by more than {SIGMAS:g} combined standard errors. "
               "Advance: some slip has Δt_a > 0 under P− (`replicas.response.advance_by_slip`, Δx(t_s − Δt_a) = "
               "0.2 Δx_slip, Δx read at t + τ). Linearity: `linear_alphas` (median deviation from the smallest α "
               f"≤ 20 % at every ω) reaches {LINEAR_CLAIM_ALPHA:g}, the largest α of the page's grid below the "
               "review's 0.05 (or the largest α tested, when smaller). Reproduced when all three hold, partly when "
               f"one or two do, not reproduced when none; undecided with fewer than {MIN_SLIPS} slips (no "
               "standard error).",)
    fig = ctx.figure(figure_pi(df, meta=meta, tau=10.0), "pi_tau10", curve,
                     "Π±, Σ± against t_s − t at τ = 10 for every ω (Fig. 8); the table is Π₋ per lead, mean over "
                     "slips of the median over ω.", metadata=_source_meta(meta))
    return Verdict("R1", verdict, summary, numbers, details, (fig,))


def rule_r2(signs: Mapping[str, int], n_slips: int) -> str:
    """R2 from the sign (+1 forward, −1 back, 0 within the scatter) of the stabilising P+ and σ−
    near the slip: reproduced when both push forward, not reproduced when both push back, partly
    when one pushes forward; otherwise (within the scatter) undecided."""
    if n_slips < MIN_SLIPS:
        return "undecided"
    fwd, back = sum(s > 0 for s in signs.values()), sum(s < 0 for s in signs.values())
    if fwd == len(signs):
        return "reproduced"
    if back == len(signs):
        return "not reproduced"
    return "partly" if fwd else "undecided"


def _near_dx(df: pl.DataFrame, kind: str) -> tuple[float, float, int]:
    """Mean ± s.e. over slips of the signed Δx (median over ω, mean over the leads ≤ NEAR_LEAD)."""
    g = df.filter((pl.col("kind") == kind) & (pl.col("alpha") == df["alpha"].min()) & (pl.col("tau") == 10.0)
                  & (pl.col("lead") <= NEAR_LEAD))
    per = (g.group_by(["seed", "slip", "lead"]).agg(pl.col("dx").median().alias("v"))
           .group_by(["seed", "slip"]).agg(pl.col("v").mean()))
    v = per["v"].to_numpy()
    return (_num(v.mean()) if len(v) else math.nan), _sem(v), len(v)


def _verdict_r2(ctx: Context, df: pl.DataFrame | None, meta: dict[str, Any]) -> Verdict:
    import matplotlib.pyplot as plt

    if df is None:
        return Verdict("R2", "undecided", "no response scan ran")
    n = _n_slips(df)
    numbers: list[Number] = []
    signs: dict[str, int] = {}
    rows: list[dict[str, Any]] = []
    for kind in ("P+", "P-", "sigma+", "sigma-"):
        m, s, k = _near_dx(df, kind)
        sign = 0 if not math.isfinite(s) or abs(m) <= SIGMAS * s else int(np.sign(m))
        if kind in ("P+", "sigma-"):
            signs[kind] = sign
        numbers.append(Number(f"Δx under {kind}, leads ≤ {NEAR_LEAD:g}", m, _err(s), "d", k))
        rows += [{"kind": kind, **r} for r in _per_lead(df, kind, "dx").iter_rows(named=True)]
    verdict = rule_r2(signs, n)
    word = {1: "forward", -1: "back", 0: "within the scatter"}
    summary = (f"{n} slip(s), α = {_num(df['alpha'].min()):g}, τ = 10, leads ≤ {NEAR_LEAD:g}: P+ moves the plate "
               f"{word[signs['P+']]} ({numbers[0].text()}), σ− {word[signs['sigma-']]} ({numbers[3].text()}); "
               f"P− {numbers[1].text()}, σ+ {numbers[2].text()}")
    details = ("Rule: for the stabilising P+ and σ−, the signed Δx = x_α − x_0 at t + τ (median over ω, mean over "
               f"the leads ≤ {NEAR_LEAD:g}, smallest α, τ = 10), mean ± s.e. over slips, is forward (+) or back (−) "
               f"when it is more than {SIGMAS:g} s.e. from 0. Reproduced (like P−, they advance the slip) when both "
               "move the plate forward; not reproduced when both push it back (a response that follows the sign of "
               "the load); partly when one does; undecided when neither is outside its scatter or with fewer than "
               f"{MIN_SLIPS} slips. The ω-selective forward excess of the page (10³ times smaller) is not what this "
               "rule reads: it is part of R3's selectivity numbers.",)
    table = pl.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    for name in table["kind"].unique(maintain_order=True):
        g = table.filter(pl.col("kind") == name)
        ax.errorbar(g["lead"], g["mean"], yerr=g["sem"].fill_nan(0), marker="o", ms=3, capsize=2, label=name)
    ax.axhline(0, color="k", lw=0.6)
    ax.set(xscale="log", xlabel="t_s − t", ylabel="Δx at t + τ [d] (median over ω)")
    _plain_ticks(ax)
    ax.legend(fontsize=7)
    fig.tight_layout()
    ref = ctx.figure(fig, "dx_by_kind", table, "Signed Δx against t_s − t for each kind (smallest α, τ = 10), "
                     "mean ± s.e. over slips of the median over ω: P+ and σ− below 0 push the plate back.",
                     metadata=_source_meta(meta))
    return Verdict("R2", verdict, summary, tuple(numbers), details, (ref,))


# -- R3, R4: the time advance Δt_a(ω) and its τ-dependence -----------------------------------
#: A peak of Δt_a(ω) is "at ω_AF" when its ω is within one step of the dense ω grid (ratio 1.26)
#: of the measured ω_AF.
AF_WINDOW = 1.26
#: Δt_a "depends weakly" on τ when its ω-mean varies by less than this factor over the τ.
TAU_SPREAD = 1.5


def rule_r3(*, all_zero: bool, n_slips: int, kinds_with_peak: int, n_kinds: int) -> str:
    """R3: not reproduced when Δt_a = 0 at every ω (nothing to peak); otherwise undecided below
    :data:`MIN_SLIPS` slips (the peak test needs errors), reproduced when every kind peaks at
    ω_AF, partly when some do."""
    if all_zero:
        return "not reproduced"
    if n_slips < MIN_SLIPS:
        return "undecided"
    if kinds_with_peak == n_kinds:
        return "reproduced"
    return "partly" if kinds_with_peak else "not reproduced"


def _omega_af_ref(ctx: Context, meta: dict[str, Any]) -> float:
    """The paper fault's measured ω_AF: the mean of the resolved ringing measurements, else the
    scan's."""
    rows = _a1_rows(ctx).filter(pl.col("resolved") & (pl.col("width") == 10) & (pl.col("kn") == 2000))
    if rows.height:
        return _num(rows["omega_af_measured"].mean())
    return float(meta.get("omega_af_used", math.nan))


def _verdict_r3(ctx: Context, df: pl.DataFrame | None, meta: dict[str, Any]) -> Verdict:
    from granfault.replicas.plots import figure_time_advance
    from granfault.replicas.response import advance_by_slip, advance_stats, peaks, pi_selectivity

    if df is None:
        return Verdict("R3", "undecided", "no response scan ran")
    n = _n_slips(df)
    adv = advance_by_slip(df)
    all_zero = bool((adv["dt_a"] == 0).all())
    w_af = _omega_af_ref(ctx, meta)
    near_af = (pl.col("omega") / w_af).log().abs() <= math.log(AF_WINDOW) + 1e-9
    st = peaks(advance_stats(adv)) if n >= MIN_SLIPS else adv.with_columns(pl.lit(False).alias("is_peak"))
    kinds = sorted(df["kind"].unique().to_list())
    with_peak = st.filter(pl.col("is_peak") & near_af)["kind"].unique().to_list()
    verdict = rule_r3(all_zero=all_zero, n_slips=n, kinds_with_peak=len(with_peak), n_kinds=len(kinds))
    reach = (adv["max_dx"] / adv["threshold"]).to_numpy()
    sel = pi_selectivity(df.filter(pl.col("tau") == 10.0), bands=((0.0, math.inf, "all"),))
    sel_af = sel.filter(near_af & (pl.col("alpha") == sel["alpha"].min())).sort("omega")
    numbers = [Number("(slip, kind, α, ω, τ) cells", adv.height, n=n),
               Number("cells with Δt_a > 0", int((adv["dt_a"] > 0).sum()), n=adv.height),
               Number("largest Δx / (0.2 Δx_slip)", _num(reach.max())),
               Number("ω_AF used (measured)", w_af / math.pi, unit="π"),
               Number("kinds with a Δt_a peak at ω_AF", len(with_peak), n=len(kinds))]
    for r in sel_af.iter_rows(named=True):
        numbers.append(Number(f"q = |Π| / mean_ω |Π| of {r['kind']} at {r['omega'] / math.pi:.3g}π", r["mean"],
                              _err(r["sem"]), n=r["n"]))
    summary = (f"Δt_a = 0 in all {adv.height} cells ({n} slip(s)); the largest Δx reaches "
               f"{reach.max():.3g} of 0.2 Δx_slip" if all_zero else
               f"{int((adv['dt_a'] > 0).sum())} of {adv.height} cells have Δt_a > 0; {len(with_peak)} of "
               f"{len(kinds)} kinds peak within ×{AF_WINDOW:g} of ω_AF = {w_af / math.pi:.3g}π")
    details = ("Rule: Δt_a by Δx(t_s − Δt_a) = 0.2 Δx_slip on the lead grid, Δx read at t + τ (the review's "
               "definition as printed, `replicas.response.time_advance`). When Δt_a = 0 at every ω, kind, α and τ "
               "there is no Δt_a(ω) to peak: not reproduced. Otherwise a kind peaks at ω_AF when the mean Δt_a over "
               f"slips at an ω within ×{AF_WINDOW:g} of the measured ω_AF exceeds both neighbours by more than "
               f"{SIGMAS:g} combined standard errors (`peaks`); reproduced when all four kinds do, partly when "
               f"some do, not reproduced when none; undecided with fewer than {MIN_SLIPS} slips.",
               "The numbers q are the frequency selectivity of Π itself (`pi_selectivity`, all leads pooled): "
               "q ≈ 1 is a flat response, the review's picture is q(ω_AF) ≫ 1.")
    fig = ctx.figure(figure_time_advance(df, meta=meta), "time_advance", adv,
                     "Δt_a(ω) for each kind, α and τ (Fig. 9 top), mean over slips; the table is Δt_a per slip.",
                     metadata=_source_meta(meta))
    return Verdict("R3", verdict, summary, tuple(numbers), details, (fig,))


def rule_r4(*, n_taus: int, all_zero: bool, spread: float) -> str:
    """R4: undecided with one τ; not reproduced when Δt_a ≡ 0 (no dependence to judge) or when its
    ω-mean varies by more than :data:`TAU_SPREAD` over the τ; reproduced otherwise."""
    if n_taus < 2:
        return "undecided"
    if all_zero:
        return "not reproduced"
    return "reproduced" if spread <= TAU_SPREAD else "not reproduced"


def _verdict_r4(ctx: Context, df: pl.DataFrame | None, meta: dict[str, Any]) -> Verdict:
    import matplotlib.pyplot as plt

    from granfault.replicas.response import advance_by_slip

    if df is None:
        return Verdict("R4", "undecided", "no response scan ran")
    adv = advance_by_slip(df)
    per_tau = (df.group_by("tau").agg(pl.col("dx").abs().median().alias("median_abs_dx"))
               .join(adv.group_by("tau").agg(pl.col("dt_a").mean().alias("mean_dt_a"), pl.len().alias("cells")),
                     on="tau").sort("tau"))
    m = per_tau["mean_dt_a"].to_numpy()
    all_zero = bool((adv["dt_a"] == 0).all())
    spread = _num(m.max() / m.min()) if (m > 0).all() else math.inf
    verdict = rule_r4(n_taus=per_tau.height, all_zero=all_zero, spread=spread)
    numbers = tuple(x for r in per_tau.iter_rows(named=True)
                    for x in (Number(f"τ = {r['tau']:.3g}: mean Δt_a", r["mean_dt_a"], n=r["cells"]),
                              Number(f"τ = {r['tau']:.3g}: median |Δx|", r["median_abs_dx"], unit="d")))
    taus = ", ".join(f"{t:.3g}" for t in per_tau["tau"])
    summary = (f"one τ ({taus}) scanned: the τ-dependence is not tested" if per_tau.height < 2 else
               f"τ = {taus}: Δt_a = 0 at every τ" if all_zero else
               f"τ = {taus}: the ω-mean Δt_a varies by ×{spread:.2f}")
    details = (f"Rule: with at least 2 τ, Δt_a depends weakly on τ when its mean over ω, kinds, α and slips varies "
               f"by at most ×{TAU_SPREAD:g} between the τ: reproduced; a larger spread, or Δt_a ≡ 0 (there is no "
               "Δt_a whose τ-dependence could be weak), is not reproduced; one τ is undecided. The review is "
               "ambiguous on τ (text: τ = 10; caption: 10/ω_AF and 1/ω_AF): the standard level scans all three, "
               "with ω_AF = 1.34π as on the page.",)
    fig, ax = plt.subplots(figsize=(4.4, 3.4))
    ax.plot(per_tau["tau"], per_tau["median_abs_dx"], "o-")
    ax.set(xscale="log", yscale="log", xlabel="τ", ylabel="median |Δx| at t + τ [d]")
    _plain_ticks(ax)
    fig.tight_layout()
    ref = ctx.figure(fig, "tau_dependence", per_tau, "Median |Δx| and mean Δt_a per τ.", metadata=_source_meta(meta))
    return Verdict("R4", verdict, summary, numbers, details, (ref,))


# -- R5: ω_max over W and k_n --------------------------------------------------------------
#: Fewer faults than this do not test ω_max against ω_AF over W and k_n.
MIN_FAULTS = 3
#: A hit count counts as above chance when its binomial tail probability is below this.
P_CHANCE = 0.01
#: ω_max (of Δt_a) agrees with ω_AF within this factor (one dense grid step); for "reproduced"
#: at least this share of the (fault, kind) cases must agree.
R5_SHARE = 2 / 3


def binomial_tail(k: int, n: int, p: float) -> float:
    """P(X ≥ k) for X ~ Binomial(n, p)."""
    return float(sum(math.comb(n, j) * p**j * (1 - p) ** (n - j) for j in range(k, n + 1)))


def rule_r5(*, n_faults: int, n_defined: int, hits_dta: int, hits_q: int, n_cases: int, n_omega: int) -> str:
    """R5: undecided below :data:`MIN_FAULTS` faults. When ω_max of Δt_a is defined, reproduced
    when at least :data:`R5_SHARE` of the cases sit at ω_AF. When Δt_a = 0 everywhere (ω_max
    undefined), partly when the ω of the largest relative response q(ω) sits at the fault's ω_AF
    more often than chance (1/n_ω per case, tail < :data:`P_CHANCE`), else not reproduced."""
    if n_faults < MIN_FAULTS:
        return "undecided"
    if n_defined and hits_dta >= R5_SHARE * n_defined:
        return "reproduced"
    if binomial_tail(hits_q, n_cases, 1 / n_omega) < P_CHANCE:
        return "partly"
    return "not reproduced"


def _verdict_r5(ctx: Context) -> Verdict:
    from granfault.replicas.plots import figure_omega_max
    from granfault.replicas.response import omega_max_vs_af
    from granfault.tables import read_parquet

    tables = [read_parquet(ctx.path(n) / "response.parquet") for n in sorted(ctx.outputs)
              if n.startswith("response/series-") and (ctx.path(n) / "response.parquet").is_file()]
    if not tables:
        return Verdict("R5", "undecided", f"0 faults of the W, k_n series scanned at {ctx.level} (need ≥ "
                       f"{MIN_FAULTS})", (Number("faults scanned", 0),),
                       (f"Rule: needs at least {MIN_FAULTS} faults of the series (the standard level runs its "
                        "seven); see the standard report.",))
    wm = omega_max_vs_af(tables)
    ratio_q = wm["omega_max_q"] / wm["omega_af_measured"]
    hit_q = int((ratio_q.log().abs() <= math.log(AF_WINDOW) / 2).sum())
    defined = wm.filter(pl.col("omega_max").is_finite())
    hits_dta = int(((defined["omega_max"] / defined["omega_af_measured"]).log().abs()
                    <= math.log(AF_WINDOW)).sum())
    n_omega = int(tables[0][0]["omega"].n_unique())
    n_faults = wm.select(["width", "kn"]).n_unique()
    verdict = rule_r5(n_faults=n_faults, n_defined=defined.height, hits_dta=hits_dta, hits_q=hit_q,
                      n_cases=wm.height, n_omega=n_omega)
    numbers = (Number("faults", n_faults), Number("(fault, kind) cases with ω_max of Δt_a defined", defined.height,
                                                  n=wm.height),
               Number("cases with ω_max(Δt_a) within ×1.26 of ω_AF", hits_dta, n=defined.height),
               Number("cases with the largest q at the ω_AF grid point", hit_q, n=wm.height),
               Number("chance of that many hits", binomial_tail(hit_q, wm.height, 1 / n_omega)),
               Number("cases whose largest q passes the peak test", int(wm["q_max_is_peak"].sum()), n=wm.height))
    summary = (f"{n_faults} faults: ω_max of Δt_a defined in {defined.height} of {wm.height} (fault, kind) cases; "
               f"the largest relative response q(ω) sits at the fault's measured ω_AF in {hit_q} of {wm.height} "
               f"(chance 1/{n_omega} each)")
    details = (f"Rule: ω_max is the ω of the largest mean Δt_a (`omega_max`); it agrees with ω_AF within ×"
               f"{AF_WINDOW:g}. Reproduced when it is defined and agrees in at least {R5_SHARE:.2g} of the cases. "
               "Where Δt_a = 0 at every ω, ω_max is undefined and the rule reads the ω of the largest relative "
               "response q(ω) (`omega_max_q`): partly when it falls on the grid point of the fault's own measured "
               f"ω_AF more often than chance (binomial tail < {P_CHANCE:g}), not reproduced otherwise. Undecided "
               f"with fewer than {MIN_FAULTS} faults.",)
    fig = ctx.figure(figure_omega_max(tables), "omega_max", wm, "ω_max (Δt_a and largest q) against ω_AF over W and "
                     "k_n (Fig. 9 bottom).", metadata={"faults": [_source_meta(m) for _, m in tables]})
    return Verdict("R5", verdict, summary, numbers, details, (fig,))


# -- S1, S2: the susceptibility χ_α -----------------------------------------------------------
#: |slope of log Δr against log α − 1| within which χ_α is a linear response.
SLOPE_TOL = 0.3
#: χ "grows" before a large slip when its largest value near the slip is this many times its
#: value at the largest lead (a decade).
GROWTH = 10.0
#: A jump with a median slope below this is the replicas slipping apart (Δr independent of α), not
#: a response.
SLIPPING_SLOPE = 0.5


def rule_s1(*, n_slips: int, near_slope: float, size_tested: bool, after_tested: bool) -> str:
    """S1: undecided below :data:`MIN_SLIPS` microslips; not reproduced when χ is not a linear
    response near them (median slope off 1 by more than :data:`SLOPE_TOL`); partly when it is but
    ∝ size or the drop after re-jamming is not tested; reproduced when all are."""
    if n_slips < MIN_SLIPS or not math.isfinite(near_slope):
        return "undecided"
    if abs(near_slope - 1) > SLOPE_TOL:
        return "not reproduced"
    return "reproduced" if size_tested and after_tested else "partly"


def _chi(ctx: Context, stem: str) -> tuple[pl.DataFrame | None, dict[str, Any]]:
    return _pooled(_tables(ctx, stem, "susceptibility"))


def _verdict_s1(ctx: Context) -> Verdict:
    from granfault.replicas.plots import figure_chi
    from granfault.replicas.response import chi_alpha_slope

    df, meta = _chi(ctx, "chi-micro")
    if df is None:
        return Verdict("S1", "undecided", f"0 microslips scanned at {ctx.level} (need ≥ {MIN_SLIPS})",
                       (Number("microslips", 0),),
                       ("Rule: needs at least 2 microslips with 2 α each; the standard level scans 2 per seed.",))
    n = _n_slips(df)
    slopes = chi_alpha_slope(df)
    near = slopes.filter(pl.col("lead") <= 16)
    near_slope = _num(near["slope"].median()) if near.height else math.nan
    far_lead = _num(df["lead"].max())
    a0 = _num(df["alpha"].min())
    chi_far = _num(df.filter((pl.col("lead") == far_lead) & (pl.col("alpha") == a0))["chi"].median())
    chi_near = _num(df.filter((pl.col("lead") <= 16) & (pl.col("alpha") == a0))["chi"].median())
    sizes = df.group_by(["seed", "slip"]).agg(pl.col("slip_size").first())["slip_size"]
    size_tested = n >= 3 and _num(sizes.max()) / _num(sizes.min()) >= 2
    verdict = rule_s1(n_slips=n, near_slope=near_slope, size_tested=size_tested, after_tested=False)
    numbers = (Number("microslips", n), Number("median slope of log Δr vs log α, leads ≤ 16", near_slope,
                                               n=near.height),
               Number(f"median χ at lead {far_lead:g}, α = {a0:g}", chi_far, unit="d/P0"),
               Number(f"median χ at leads ≤ 16, α = {a0:g}", chi_near, unit="d/P0"),
               Number("largest / smallest microslip size", _num(sizes.max()) / _num(sizes.min()), n=n))
    summary = (f"{n} microslip(s): χ {chi_far:.3g} at lead {far_lead:g} → {chi_near:.3g} within 16 (α = {a0:g}); "
               f"slope of log Δr against log α near them {near_slope:.2f} (1 = linear)")
    details = (f"Rule: χ_α is a linear response near microslips when the median over slips and leads ≤ 16 of the "
               f"slope of log Δr against log α (`chi_alpha_slope`) is within {SLOPE_TOL:g} of 1; not reproduced "
               f"otherwise. '∝ the microslip size' is tested only with ≥ 3 microslips spanning a factor ≥ 2 in "
               "size, and the drop after re-jamming only with leads after the slip (none are scanned): with either "
               f"untested the best verdict is partly. Undecided with fewer than {MIN_SLIPS} microslips.",
               "Protocol: `granfault scan susceptibility` (δt = 0.1 drop, drive stopped, compared at rest by the "
               "largest backbone speed < 10⁻⁴, rattlers out).")
    fig = ctx.figure(figure_chi(df), "chi_micro", df, "χ_α against t_s − t before microslips.",
                     metadata=_source_meta(meta))
    return Verdict("S1", verdict, summary, numbers, details, (fig,))


def rule_s2(*, n_slips: int, grows_all: bool, slipping: bool, sooner: bool) -> str:
    """S2: undecided below :data:`MIN_SLIPS` large slips; not reproduced when χ does not grow by
    :data:`GROWTH` before every slip; reproduced when it grows as a response (not slipping apart)
    and sooner for larger α; partly when it grows but not so."""
    if n_slips < MIN_SLIPS:
        return "undecided"
    if not grows_all:
        return "not reproduced"
    return "reproduced" if (not slipping and sooner) else "partly"


def _onset(g: pl.DataFrame, far: float) -> float:
    """The largest lead at which χ reaches GROWTH × ``far`` (NaN: never)."""
    up = g.filter(pl.col("chi") >= GROWTH * far)
    return _num(up["lead"].max()) if up.height else math.nan


def _verdict_s2(ctx: Context) -> Verdict:
    from granfault.replicas.plots import figure_chi
    from granfault.replicas.response import chi_alpha_slope

    df, meta = _chi(ctx, "chi-large")
    if df is None:
        return Verdict("S2", "undecided", "no susceptibility scan ran")
    n = _n_slips(df)
    alphas = sorted(df["alpha"].unique().to_list())
    growth, sooner_votes, jump_rows = [], [], []
    slopes = chi_alpha_slope(df)
    for (seed, slip), g in df.group_by(["seed", "slip"], maintain_order=True):
        far_lead = _num(g["lead"].max())
        onsets = {}
        for a in alphas:
            ga = g.filter(pl.col("alpha") == a)
            far = float(ga.filter(pl.col("lead") == far_lead)["chi"][0])
            near = ga.filter(pl.col("lead") < far_lead)
            growth.append(_num(near["chi"].max()) / far if near.height else math.nan)
            onsets[a] = _onset(near, far)
        if all(math.isfinite(v) for v in onsets.values()):
            sooner_votes.append(onsets[alphas[-1]] > onsets[alphas[0]])
        on = max((v for v in onsets.values() if math.isfinite(v)), default=math.nan)
        if math.isfinite(on):
            mine = (pl.col("seed") == seed) & (pl.col("slip") == slip) & (pl.col("lead") <= on)
            jump_rows.append(slopes.filter(mine))
    growth_arr = np.array(growth)
    grows_all = bool(len(growth_arr) and np.all(growth_arr >= GROWTH))
    jump = pl.concat(jump_rows) if jump_rows else slopes.clear()
    jump_slope = _num(jump["slope"].median()) if jump.height else math.nan
    slipping = bool(math.isfinite(jump_slope) and jump_slope < SLIPPING_SLOPE)
    sooner = bool(sooner_votes) and sum(sooner_votes) > len(sooner_votes) / 2
    verdict = rule_s2(n_slips=n, grows_all=grows_all, slipping=slipping, sooner=sooner)
    at_rest = _num(df.filter(pl.col("lead") < df["lead"].max())["at_rest"].mean())
    numbers = (Number("large slips", n), Number("smallest growth max χ(near) / χ(largest lead)",
                                                float(np.nanmin(growth_arr)) if len(growth_arr) else math.nan,
                                                n=len(growth_arr)),
               Number("median slope of log Δr vs log α after the jump", jump_slope, n=jump.height),
               Number("share of pairs at rest at the nearer leads", at_rest),
               Number("slips where the largest α jumps sooner", sum(sooner_votes), n=len(sooner_votes)))
    jump_text = ("no jump" if not math.isfinite(jump_slope) else
                 f"slope of log Δr against log α after the jump {jump_slope:.2f} "
                 f"({'replicas slipping apart' if slipping else 'a response'})")
    summary = (f"{n} large slip(s), α = {', '.join(f'{a:g}' for a in alphas)}: the smallest growth of χ towards "
               f"the slip is ×{np.nanmin(growth_arr):.3g} ({'≥' if grows_all else '<'} ×{GROWTH:g}); {jump_text}; "
               f"larger α sooner in {sum(sooner_votes)} of {len(sooner_votes)} slips")
    details = (f"Rule: χ grows before a slip when its largest value at the nearer leads is ≥ {GROWTH:g} × its value "
               f"at the largest lead, for every slip and α. Where it has jumped, a median slope of log Δr against "
               f"log α below {SLIPPING_SLOPE:g} means Δr no longer depends on α (χ ∝ 1/α): the replicas slip apart, "
               "not a diverging response. 'Sooner for larger α': the largest lead at which χ has grown is larger "
               "for the largest α than for the smallest, in most slips. Reproduced when χ grows as a response and "
               f"sooner for larger α; partly when it grows otherwise; not reproduced when it does not grow before "
               f"every slip; undecided with fewer than {MIN_SLIPS} slips.",)
    fig = ctx.figure(figure_chi(df), "chi_large", df, "χ_α against t_s − t before large slips.",
                     metadata=_source_meta(meta))
    return Verdict("S2", verdict, summary, numbers, details, (fig,))


# -- the study ----------------------------------------------------------------------------
def verdicts(ctx: Context) -> list[Verdict]:
    """One verdict per claim of the study, from the task outputs of ``ctx``."""
    df, meta = _response(ctx)
    return [_verdict_a1(ctx), _verdict_r1(ctx, df, meta), _verdict_r2(ctx, df, meta), _verdict_r3(ctx, df, meta),
            _verdict_r4(ctx, df, meta), _verdict_r5(ctx), _verdict_s1(ctx), _verdict_s2(ctx)]


STUDY = Study("response", "Replica response, time advance, ω_AF and susceptibility (§2b, §4a–c)", CLAIMS, tasks,
              verdicts)
