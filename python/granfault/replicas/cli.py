"""``granfault scan response|susceptibility RUN_DIR`` and ``granfault figure ...``.

Examples::

    granfault run fault --preset quick --seed 1 --until 2500 --out runs/q1
    granfault scan response runs/q1 --slip 1 --leads 3,6,10,15 --omegas 0.2pi:20pi:12 --alphas 0.05
    granfault scan response runs/s1 runs/s2 --slips large --leads 2:40:12 --alphas 0.005,0.01,0.02,0.05 \
        --taus 10,10/omega_af,1/omega_af --out scans/fig9.parquet      # Fig. 9 top, the review's protocol
    granfault scan susceptibility runs/q1 --slip 1 --leads 2,5,10,20,50 --alphas 0.005,0.01,0.02
    granfault figure response runs/q1/scans/response_slip1.parquet
    granfault figure susceptibility runs/q1/scans/susceptibility_slip1.parquet
    granfault figure omega-max a.parquet b.parquet ... --out omega_max.png

(``granfault figure statistics DIR ...``, the slip statistics of run directories, lives in
:mod:`granfault.fault.stats_cli` and is registered here.)

Frequencies accept a ``pi`` suffix (``1.4pi``) and ``LO:HI:N`` for N geometric values; the
default ``--omegas auto`` is :func:`~granfault.replicas.scan.omega_grid` around the measured
ω_AF (15 values from 0.2π to 20π, 7 of them in [0.5, 2] ω_AF). ``--taus`` accepts the review's
three readings ``10``, ``10/omega_af``, ``1/omega_af``. The defaults follow the review: Δx read
at t + τ (``--t-obs 0``), τ = 10. A response scan also writes, beside its table, the linearity
check (``_linearity.csv``), the α selected from it (``_alpha_linear.csv``), Δt_a per slip
(``_advance.csv``) and its mean ± standard error with the peak test (``_advance_stats.csv``).
``--dask local`` runs the scan on a ``LocalCluster`` (``--workers``), ``--dask ADDRESS`` on a
running scheduler; the table is bitwise the one a local run writes.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from granfault.cli.options import say
from granfault.errors import InvalidParameterError

__all__ = [
    "cmd_figure_omega_max", "cmd_figure_response", "cmd_figure_susceptibility", "cmd_scan_response",
    "cmd_scan_susceptibility", "parse_values", "register_cli", "slips_of",
]


def _number(text: str, name: str) -> float:
    t = text.strip().lower()
    scale = 1.0
    if t.endswith("pi"):
        t, scale = t[:-2] or "1", math.pi
    try:
        return float(t) * scale
    except ValueError:
        raise InvalidParameterError(f"invalid parameter `{name}`: cannot read {text!r} as a number") from None


def parse_values(text: str, name: str) -> tuple[float, ...]:
    """``"1,2,3"``, ``"0.2pi,1.4pi"`` or ``"LO:HI:N"`` (N geometric values), items joined by commas.
    Every value of these grids (leads, α, ω, τ, widths, k_n factors) must be finite and > 0."""
    from granfault.checks import numbers
    from granfault.replicas.scan import geometric_omegas

    out: list[float] = []
    for item in text.split(","):
        if not item.strip():
            continue
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 3:
                raise InvalidParameterError(f"invalid parameter `{name}`: expected LO:HI:N, got {item!r}")
            lo, hi = numbers(name, (_number(parts[0], name), _number(parts[1], name)), gt=0.0)
            if not parts[2].strip().isdigit() or int(parts[2]) < 1:
                raise InvalidParameterError(f"invalid parameter `{name}`: N of LO:HI:N must be an integer >= 1, "
                                            f"got {parts[2]!r}")
            out += geometric_omegas(lo, hi, int(parts[2]))
        else:
            out.append(_number(item, name))
    if not out:
        raise InvalidParameterError(f"invalid parameter `{name}`: no values in {text!r}")
    return numbers(name, out, gt=0.0)


def register_cli(sub: argparse._SubParsersAction) -> None:
    scan = sub.add_parser("scan", help="replica scans before a slip of a run directory")
    kinds = scan.add_subparsers(dest="scan", required=True, metavar="SCAN")

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories written by `granfault run fault`")
        p.add_argument("--slip", type=int, default=None, help="index of the target slip in slips.parquet")
        p.add_argument("--slips", default=None,
                       help="target slips of every DIR: large, micro, all or a comma list of indices "
                            "(complete slips with t_s >= the largest lead only)")
        p.add_argument("--max-slips", type=int, default=None, help="at most this many slips per DIR (the first)")
        p.add_argument("--min-size", type=float, default=0.0, help="only slips of at least this size (d)")
        p.add_argument("--min-gap", type=float, default=0.0,
                       help="drop a slip whose earliest branch time is less than this after the previous slip ends")
        p.add_argument("--leads", default=None, help="times before the slip, t_s - t (comma list or LO:HI:N)")
        p.add_argument("--cache-dir", default=None,
                       help="keep branch states here (default DIR/branch_states; use it for a DIR still being written)")
        p.add_argument("--states", default=None, metavar="STATE_DIR",
                       help="branch from the saved states *.gfs in STATE_DIR instead of re-running to --leads")
        p.add_argument("--alphas", default="0.01", help="relative amplitudes α (comma list, default 0.01)")
        p.add_argument("--threads", type=int, default=2, help="engine threads per branch point (default 2)")
        p.add_argument("--dask", default=None, metavar="ADDRESS|local",
                       help="run on Dask: a scheduler address, or `local` for a LocalCluster")
        p.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
        p.add_argument("--processes", type=int, default=1,
                       help="local worker processes without Dask (default 1: in this process)")
        p.add_argument("--out", default=None, help="output table (default DIR/scans/<scan>_slip<K>.parquet)")
        p.add_argument("--no-cache", action="store_true", help="do not keep branch states in DIR/branch_states")
        p.add_argument("--quiet", action="store_true")

    r = kinds.add_parser("response", help="Π/Σ responses to P± and σ± perturbations on a grid")
    common(r)
    r.add_argument("--kinds", default="P+,P-,sigma+,sigma-", help="perturbation kinds (default all four)")
    r.add_argument("--omegas", default="auto",
                   help="angular frequencies, e.g. 0.2pi:20pi:12,1.4pi; `auto` (default): 15 around ω_AF")
    r.add_argument("--taus", default="10", help="durations τ: numbers or 10/omega_af, 1/omega_af (default 10)")
    r.add_argument("--omega-af", default="measured",
                   help="ω_AF for --omegas auto and τ = C/omega_af: measured (from the ringing at the first "
                        "branch point, peak within [1/4, 4] × Eq. 4.1, default), eq41 (Eq. 4.1 with the measured "
                        "gap, ρ = 6/π) or a number")
    r.add_argument("--tol", type=float, default=0.2, help="linearity tolerance on Π (default 0.2)")
    r.add_argument("--t-obs", type=float, default=0.0,
                   help="observation delay after the perturbation: Δx read at t+τ+t_obs (default 0, the review's)")
    r.add_argument("--no-measure-af", action="store_true",
                   help="skip measuring ω_AF from the ringing spectrum (needs --omega-af eq41 or a number)")
    r.set_defaults(func=cmd_scan_response)

    s = kinds.add_parser("susceptibility", help="χ_α(t) from the δt = 0.1 pressure drop")
    common(s)
    s.add_argument("--duration", type=float, default=0.1, help="duration δt of the drop (default 0.1)")
    s.add_argument("--v-rest", type=float, default=1e-4, help="at-rest speed threshold (default 1e-4)")
    s.add_argument("--max-time", type=float, default=200.0, help="longest wait for rest (default 200)")
    s.add_argument("--statistic", default="backbone_max", choices=["backbone_max", "median"],
                   help="speed compared with --v-rest: the largest backbone grain speed (default) or the median")
    s.add_argument("--tighten", type=float, default=10.0,
                   help="convergence check: compare again at rest by v_rest/tighten (default 10)")
    s.set_defaults(func=cmd_scan_susceptibility)

    from granfault.replicas.series import register as register_series

    register_series(kinds)

    fig = sub.add_parser("figure", help="figures from scan tables (response, susceptibility, ω_max) and from run "
                                        "directories (slip statistics)")
    figs = fig.add_subparsers(dest="figure", required=True, metavar="FIGURE")
    fr = figs.add_parser("response", help="Π(t) for several ω (Fig. 8) and Δt_a(ω) (Fig. 9 top)")
    fr.add_argument("tables", nargs="+")
    fr.add_argument("--out", default=None, help="output directory (default: beside the table)")
    fr.add_argument("--fraction", type=float, default=0.2, help="threshold fraction of Δx_slip (default 0.2)")
    fr.add_argument("--combine", default=None, metavar="NAME",
                    help="pool the tables (scans of one ω grid, e.g. one per seed) into NAME.parquet with its "
                         "analysis CSVs (linearity, Δt_a per slip and over slips, Π selectivity) and figures")
    fr.add_argument("--tol", type=float, default=0.2, help="linearity tolerance on Π for --combine (default 0.2)")
    fr.set_defaults(func=cmd_figure_response)
    fs = figs.add_parser("susceptibility", help="χ_α(t) before microslips and large slips")
    fs.add_argument("tables", nargs="+")
    fs.add_argument("--out", default=None)
    fs.set_defaults(func=cmd_figure_susceptibility)
    fo = figs.add_parser("omega-max", help="ω_max against ω_AF (Eq. 4.1) over several faults (Fig. 9 bottom)")
    fo.add_argument("tables", nargs="+")
    fo.add_argument("--out", required=True, help="output PNG")
    fo.add_argument("--rho", type=float, default=None, help="density ρ in Eq. 4.1 (default 6/π, the grains')")
    fo.set_defaults(func=cmd_figure_omega_max)

    from granfault.fault.stats_cli import register as register_statistics

    register_statistics(figs)


def slips_of(out_dir: Path, info: dict):
    """The slip catalogue of fault run ``out_dir`` (run.json ``info``): its slips.parquet, or
    detected from its time series when the run wrote none."""
    from granfault.tables import read_parquet

    slips_path = out_dir / "slips.parquet"
    if slips_path.is_file():
        return read_parquet(slips_path)[0]
    from granfault.cli import rundir
    from granfault.fault.slips import detect_slips

    return detect_slips(rundir.read_timeseries(out_dir), drive_velocity=info["params"]["v_drive"] or 0.01)


def _jobs(args, scan: str) -> tuple[list[dict], Path]:
    """One job per (run directory, target slip): its branch points, params, preparation, slip."""
    from granfault.cli import rundir
    from granfault.fault.scene import params_from_dict
    from granfault.replicas.scan import branch_times, load_states, select_slips, slip_info, states_from_run

    if args.threads < 1:
        raise InvalidParameterError(f"invalid parameter `--threads`: must be >= 1, got {args.threads}")
    if (args.slip is None) == (args.slips is None):
        raise InvalidParameterError("invalid parameter `--slip`/`--slips`: give exactly one of them")
    if (args.leads is None) == (args.states is None):
        raise InvalidParameterError("invalid parameter `--leads`/`--states`: give exactly one of them")
    if args.states is not None and len(args.dirs) != 1:
        raise InvalidParameterError("invalid parameter `--states`: saved states go with one DIR")
    leads = None if args.leads is None else parse_values(args.leads, "--leads")
    jobs = []
    for d in args.dirs:
        out_dir, info = rundir.read_run(d)
        slips = slips_of(out_dir, info)
        if args.slip is not None:
            chosen = [slip_info(slips, args.slip)["slip"]]
        else:
            chosen = select_slips(slips, args.slips, max_lead=max(leads) if leads else 0.0,
                                  t_max=float(info.get("time", math.inf)), min_size=args.min_size,
                                  min_gap=args.min_gap)
            if args.max_slips is not None:
                chosen = chosen[:args.max_slips]
        targets = [slip_info(slips, k) for k in chosen]
        if args.states is not None:
            for slip in targets:
                points = load_states(sorted(Path(args.states).glob("*.gfs")))
                late = [p.t for p in points if p.t >= slip["t_s"]]
                if late:
                    raise InvalidParameterError(f"invalid parameter `--states`: states at t = {late} are not "
                                                f"before the slip at t_s = {slip['t_s']}")
                jobs.append({"points": points, "params": params_from_dict(info["params"]),
                             "preparation": info["preparation"], "slip": slip, "info": info, "dir": out_dir})
            continue
        assert leads is not None
        # one re-run of the fault from its seed through the branch times of all its target slips
        times = {s["slip"]: branch_times(s["t_s"], leads, t_min=0.0) for s in targets}
        every = sorted({t for ts in times.values() for t in ts})
        if not every:
            continue
        cache = None if args.cache_dir is None else Path(args.cache_dir) / f"seed{info['params']['seed']}"
        points, run_info = states_from_run(out_dir, every, threads=args.threads, cache=not args.no_cache,
                                           progress=not args.quiet, cache_dir=cache)
        at = dict(zip(every, points))
        for slip in targets:
            jobs.append({"points": [at[t] for t in times[slip["slip"]]], "params": params_from_dict(run_info["params"]),
                         "preparation": run_info["preparation"], "slip": slip, "info": run_info, "dir": out_dir})
    if not jobs:
        raise InvalidParameterError(f"invalid parameter `--slips`: no {args.slips!r} slip of {args.dirs} fits "
                                    "(complete, t_s >= the largest lead, before the run's current time)")
    first = Path(args.dirs[0])
    tag = f"slip{args.slip}" if args.slip is not None else f"slips-{args.slips.replace(',', '-')}"
    out = Path(args.out) if args.out else first / "scans" / f"{scan}_{tag}.parquet"
    return jobs, out


def _client(args):
    from granfault.sweep import dask_client

    return None if args.dask is None else dask_client(args.dask, n_workers=args.workers)


def _omega_af(args, job: dict) -> dict:
    """ω_AF measured from the ringing at the job's first branch point (unless skipped), Eq. 4.1 with
    the nominal W and with the measured gap (ρ = 6/π), and the value the scan uses."""
    from granfault.replicas.protocol import branch_from_bytes, ringing_spectrum
    from granfault.replicas.response import RHO_GRAIN, omega_af_eq41, peak_frequency

    params, point = job["params"], job["points"][0]
    f = branch_from_bytes(point.state, params, job["preparation"], stop_drive=False)
    gap = float(f.gap())
    out = {"omega_af_eq41": omega_af_eq41(width=params.width, kn=params.kn),
           "omega_af_eq41_gap": omega_af_eq41(width=gap, kn=params.kn), "gap": gap, "rho": RHO_GRAIN,
           "omega_af_t": point.t}
    if not args.no_measure_af:
        # the peak within [1/4, 4] × Eq. 4.1 (measured gap): below it the spectrum of the replica
        # difference holds the slow drift of the pair near a slip (a choice; the full-band peak is kept)
        spec = ringing_spectrum(f, threads=args.threads)
        eq = out["omega_af_eq41_gap"]
        out["omega_af_measured"] = peak_frequency(spec["omega"], spec["power"], band=(eq / 4, eq * 4))
        out["omega_af_measured_fullband"] = peak_frequency(spec["omega"], spec["power"])
        if not eq / 4 * 1.25 < out["omega_af_measured"] < eq * 4 / 1.25:
            out["omega_af_at_band_edge"] = True  # no peak in the band: the ringing is not resolved here
    choice = args.omega_af.strip().lower()
    if choice == "measured":
        # with --no-measure-af: NaN, refused later only where ω_AF is needed (--omegas auto, τ = C/omega_af)
        out["omega_af_used"] = out.get("omega_af_measured", math.nan)
        if out.get("omega_af_at_band_edge"):
            say(args, "granfault: WARNING: the ringing spectrum has no peak within [1/4, 4] × Eq. 4.1 at this branch "
                      "point (near a slip the pair's slow drift dominates); using Eq. 4.1 with the measured gap")
            out["omega_af_used"] = out["omega_af_eq41_gap"]
    elif choice == "eq41":
        out["omega_af_used"] = out["omega_af_eq41_gap"]
    else:
        out["omega_af_used"] = _number(choice, "--omega-af")
    say(args, "granfault: ω_AF = " + ", ".join(
        f"{k.removeprefix('omega_af_')} {v / math.pi:.3f}π" for k, v in out.items()
        if k.startswith("omega_af_") and k != "omega_af_t" and not isinstance(v, bool)) + f" (gap {gap:.3f}, ρ = 6/π)")
    return out


def _grid(args, omega_af: float):
    from granfault.replicas.scan import ResponseGrid, omega_grid, resolve_tau

    omegas = omega_grid(omega_af) if args.omegas.strip().lower() == "auto" else parse_values(args.omegas, "--omegas")
    readings = [t.strip() for t in args.taus.split(",") if t.strip()]
    taus = {r: resolve_tau(r, omega_af) for r in readings}
    grid = ResponseGrid(kinds=tuple(k.strip() for k in args.kinds.split(",") if k.strip()),
                        alphas=parse_values(args.alphas, "--alphas"), omegas=omegas, taus=tuple(taus.values()),
                        t_obs=args.t_obs)
    return grid, taus


def cmd_scan_response(args: argparse.Namespace) -> int:
    from granfault.replicas.scan import ResponseGrid, scan_slips
    from granfault.sweep import close_client
    from granfault.tables import write_parquet

    if args.omegas.strip().lower() != "auto" and all("omega_af" not in t for t in args.taus.split(",")):
        grid0 = ResponseGrid(kinds=tuple(k.strip() for k in args.kinds.split(",") if k.strip()),
                             alphas=parse_values(args.alphas, "--alphas"),
                             omegas=parse_values(args.omegas, "--omegas"),
                             taus=tuple(float(t) for t in parse_values(args.taus, "--taus")), t_obs=args.t_obs)
        for p in grid0.perturbations():
            p.check_resolution(_dt(args))  # refuse before any work
    jobs, out = _jobs(args, "response")
    af = _omega_af(args, jobs[0])
    grid, taus = _grid(args, af["omega_af_used"])
    client = _client(args)
    n_rep = sum(len(j["points"]) for j in jobs) * (len(grid.perturbations()) + len(grid.taus))
    say(args, f"granfault: {len(jobs)} slip(s), {sum(len(j['points']) for j in jobs)} branch points × "
              f"{len(grid.perturbations())} perturbations ({n_rep} replicas with the references)")
    t0 = time.perf_counter()
    try:
        df = scan_slips(jobs, grid=grid, threads=args.threads, workers=args.processes,
                        client=client, progress=not args.quiet)
    finally:
        close_client(client)
    wall = time.perf_counter() - t0
    info, params = jobs[0]["info"], jobs[0]["params"]
    meta = {"scene": "fault", "params": info["params"], "seed": params.seed, "preparation": info["preparation"],
            "slip": jobs[0]["slip"] if len(jobs) == 1 else None,
            "slips": [{"run_dir": str(j["dir"]), "seed": j["params"].seed, **j["slip"]} for j in jobs],
            "grid": grid.as_dict(), "tau_readings": taus, "threads": args.threads,
            "backend": "dask" if args.dask else "local",
            "workers": args.workers if args.dask else args.processes, "wall_seconds": wall,
            "replicas": n_rep, "replicas_per_second": n_rep / wall if wall > 0 else math.nan,
            "run_dir": str(jobs[0]["dir"]), **af}
    write_parquet(df, out, kind="response_scan", metadata=meta)
    say(args, f"granfault: {df.height} perturbed replicas ({n_rep} in all) in {wall:.1f} s "
              f"({n_rep / wall:.2f} replicas/s) -> {out}")
    _write_analysis(df, out, tol=args.tol, say_to=args)
    return 0


def _write_analysis(df, out: Path, *, tol: float, say_to=None) -> None:
    """The linearity table, the α selection, Δt_a per slip and its statistics with the peak test."""
    import polars as pl

    from granfault.replicas.response import (
        advance_by_slip,
        advance_stats,
        linear_alphas,
        linearity_table,
        peaks,
        pi_selectivity,
    )

    stem = out.with_suffix("")
    if df.filter(df["alpha"] > 0)["alpha"].n_unique() >= 2:
        lin = linearity_table(df, tol=tol)
        lin.write_csv(f"{stem}_linearity.csv")
        sel = linear_alphas(lin)
        sel.with_columns(pl.col("nonlinear_at").list.eval(pl.element().cast(pl.String)).list.join(";")
                         ).write_csv(f"{stem}_alpha_linear.csv")
    sizes = df["slip_size"].drop_nans()
    if sizes.len() == 0:
        return
    adv = advance_by_slip(df)
    adv.write_csv(f"{stem}_advance.csv")
    st = peaks(advance_stats(adv))
    st.write_csv(f"{stem}_advance_stats.csv")
    pi_selectivity(df).write_csv(f"{stem}_selectivity.csv")
    if say_to is not None:
        pk = st.filter(st["is_peak"])
        say(say_to, f"granfault: wrote {stem}_*.csv; peaks above 2 combined errors: "
                    + (", ".join(f"{r['kind']} α={r['alpha']:g} τ={r['tau']:.3g} at {r['omega'] / math.pi:.3g}π"
                                 for r in pk.iter_rows(named=True)) or "none"))


def _dt(args) -> float:
    from granfault.cli import rundir

    _, info = rundir.read_run(args.dirs[0])
    return float(info["params"]["dt"])


def cmd_scan_susceptibility(args: argparse.Namespace) -> int:
    import polars as pl

    from granfault.replicas.protocol import RestCriterion
    from granfault.replicas.scan import scan_susceptibility
    from granfault.sweep import close_client
    from granfault.tables import write_parquet

    alphas = parse_values(args.alphas, "--alphas")
    rest = RestCriterion(v_rest=args.v_rest, max_time=args.max_time, statistic=args.statistic,
                         tighten=args.tighten)
    jobs, out = _jobs(args, "susceptibility")
    client = _client(args)
    t0 = time.perf_counter()
    try:
        frames = [scan_susceptibility(j["points"], params=j["params"], preparation=j["preparation"], alphas=alphas,
                                      duration=args.duration, rest=rest, slip=j["slip"], threads=args.threads,
                                      workers=args.processes, client=client, progress=not args.quiet)
                  for j in jobs]
    finally:
        close_client(client)
    df = pl.concat(frames)
    wall = time.perf_counter() - t0
    info, params = jobs[0]["info"], jobs[0]["params"]
    meta = {"scene": "fault", "params": info["params"], "seed": params.seed, "preparation": info["preparation"],
            "slip": jobs[0]["slip"] if len(jobs) == 1 else None,
            "slips": [{"run_dir": str(j["dir"]), "seed": j["params"].seed, **j["slip"]} for j in jobs],
            "alphas": list(alphas), "duration": args.duration, "rest": rest.as_dict(),
            "threads": args.threads, "backend": "dask" if args.dask else "local", "wall_seconds": wall,
            "run_dir": str(jobs[0]["dir"])}
    write_parquet(df, out, kind="susceptibility_scan", metadata=meta)
    say(args, f"granfault: {df.height} replica pairs in {wall:.1f} s -> {out}")
    return 0


def _pool_scans(loaded) -> tuple[Any, dict]:
    """One response table of several scans (of the same grid): their rows, the union of their
    slips, and the first scan's metadata otherwise. The same (seed, slip) twice is refused (the
    statistics over slips would count it twice); so is a second ω grid (Δt_a(ω) would mix them)."""
    import numpy as np
    import polars as pl

    df = pl.concat([d for _, d, _ in loaded], how="vertical_relaxed")
    keys = df.select(["seed", "slip", "replica"])
    if keys.n_unique() != keys.height:
        raise InvalidParameterError("invalid parameter `--combine`: two tables hold the same (seed, slip, replica); "
                                    "pass each scan once")
    grids = {tuple(np.round(d["omega"].unique().sort().to_numpy(), 9)) for _, d, _ in loaded}
    if len(grids) != 1:
        raise InvalidParameterError("invalid parameter `--combine`: the tables use different ω grids; scan them "
                                    "with the same --omegas / --omega-af")
    meta = dict(loaded[0][2])
    meta["slips"] = [s for _, _, m in loaded for s in (m.get("slips") or [m.get("slip")]) if s]
    meta["slip"] = None
    meta["pooled_from"] = [str(t) for t, _, _ in loaded]
    return df, meta


def cmd_figure_response(args: argparse.Namespace) -> int:
    from granfault.figures import save_figure
    from granfault.replicas.plots import figure_pi, figure_selectivity, figure_time_advance
    from granfault.tables import read_parquet, write_parquet

    loaded = [(Path(t), *read_parquet(t)) for t in args.tables]
    if args.combine:
        df, meta = _pool_scans(loaded)
        target = Path(args.tables[0]).with_name(args.combine + ".parquet")
        write_parquet(df, target, kind="response_scan", metadata=meta)
        _write_analysis(df, target, tol=args.tol, say_to=args)
        loaded = [(target, df, meta)]
    for t, df, meta in loaded:
        out = Path(args.out) if args.out else t.parent
        written = [save_figure(figure_time_advance(df, meta=meta, fraction=args.fraction),
                               out / f"{t.stem}_time_advance.png", bbox_inches="tight")]
        taus = sorted(df["tau"].unique().to_list())
        for tau in taus:  # Π(t) and the selectivity per τ: their ω-dependence changes with τ
            tag = "" if len(taus) == 1 else f"_tau{tau:.3g}"
            written.append(save_figure(figure_pi(df, meta=meta, tau=tau), out / f"{t.stem}_pi{tag}.png",
                                       bbox_inches="tight"))
            written.append(save_figure(figure_selectivity(df, meta=meta, tau=tau),
                                       out / f"{t.stem}_selectivity{tag}.png", bbox_inches="tight"))
        print("granfault: wrote " + ", ".join(map(str, written)))
    return 0


def cmd_figure_susceptibility(args: argparse.Namespace) -> int:
    import polars as pl

    from granfault.figures import save_figure
    from granfault.replicas.plots import figure_chi, figure_chi_alpha
    from granfault.tables import read_parquet

    frames = [read_parquet(t)[0] for t in args.tables]
    df = pl.concat(frames)
    out = Path(args.out) if args.out else Path(args.tables[0]).parent
    p = save_figure(figure_chi(df), out / "susceptibility.png", bbox_inches="tight")
    q = save_figure(figure_chi_alpha(df), out / "susceptibility_alpha.png", bbox_inches="tight")
    print(f"granfault: wrote {p} and {q}")
    return 0


def cmd_figure_omega_max(args: argparse.Namespace) -> int:
    from granfault.figures import save_figure
    from granfault.replicas.plots import figure_omega_max
    from granfault.replicas.response import RHO_GRAIN, omega_max_vs_af
    from granfault.tables import read_parquet

    tables = [read_parquet(t) for t in args.tables]
    rho = args.rho or RHO_GRAIN
    p = save_figure(figure_omega_max(tables, rho=rho), args.out, bbox_inches="tight")
    csv = Path(args.out).with_suffix(".csv")
    omega_max_vs_af(tables, rho=rho).write_csv(csv)
    print(f"granfault: wrote {p} and {csv}")
    return 0
