"""``granfault scan response|susceptibility RUN_DIR`` and ``granfault figure ...``.

Examples::

    granfault run fault --preset quick --seed 1 --until 2500 --out runs/q1
    granfault scan response runs/q1 --slip 1 --leads 3,6,10,15 --omegas 0.2pi:20pi:12 --alphas 0.05
    granfault scan susceptibility runs/q1 --slip 1 --leads 2,5,10,20,50 --alphas 0.005,0.01,0.02
    granfault figure response runs/q1/scans/response_slip1.parquet
    granfault figure susceptibility runs/q1/scans/susceptibility_slip1.parquet
    granfault figure omega-max a.parquet b.parquet ... --out omega_max.png

Frequencies accept a ``pi`` suffix (``1.4pi``) and ``LO:HI:N`` for N geometric values.
``--dask local`` runs the scan on a ``LocalCluster`` (``--workers``), ``--dask ADDRESS`` on a
running scheduler; the table is bitwise the one a local run writes.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from granfault.cli.options import say
from granfault.errors import InvalidParameterError

__all__ = [
    "cmd_figure_omega_max", "cmd_figure_response", "cmd_figure_susceptibility", "cmd_scan_response",
    "cmd_scan_susceptibility", "parse_values", "register_cli",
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
    """``"1,2,3"``, ``"0.2pi,1.4pi"`` or ``"LO:HI:N"`` (N geometric values), items joined by commas."""
    from granfault.replicas.scan import geometric_omegas

    out: list[float] = []
    for item in text.split(","):
        if not item.strip():
            continue
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 3:
                raise InvalidParameterError(f"invalid parameter `{name}`: expected LO:HI:N, got {item!r}")
            out += geometric_omegas(_number(parts[0], name), _number(parts[1], name), int(parts[2]))
        else:
            out.append(_number(item, name))
    if not out:
        raise InvalidParameterError(f"invalid parameter `{name}`: no values in {text!r}")
    return tuple(out)


def register_cli(sub: argparse._SubParsersAction) -> None:
    scan = sub.add_parser("scan", help="replica scans before a slip of a run directory")
    kinds = scan.add_subparsers(dest="scan", required=True, metavar="SCAN")

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("dir", help="run directory written by `granfault run fault`")
        p.add_argument("--slip", type=int, required=True, help="index of the target slip in slips.parquet")
        p.add_argument("--leads", default=None, help="times before the slip, t_s - t (comma list)")
        p.add_argument("--states", default=None, metavar="STATE_DIR",
                       help="branch from the saved states *.gfs in STATE_DIR instead of re-running to --leads")
        p.add_argument("--alphas", default="0.01", help="relative amplitudes α (comma list, default 0.01)")
        p.add_argument("--threads", type=int, default=2, help="engine threads per branch point (default 2)")
        p.add_argument("--dask", default=None, metavar="ADDRESS|local",
                       help="run on Dask: a scheduler address, or `local` for a LocalCluster")
        p.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
        p.add_argument("--out", default=None, help="output table (default DIR/scans/<scan>_slip<K>.parquet)")
        p.add_argument("--no-cache", action="store_true", help="do not keep branch states in DIR/branch_states")
        p.add_argument("--quiet", action="store_true")

    r = kinds.add_parser("response", help="Π/Σ responses to P± and σ± perturbations on a grid")
    common(r)
    r.add_argument("--kinds", default="P+,P-,sigma+,sigma-", help="perturbation kinds (default all four)")
    r.add_argument("--omegas", required=True, help="angular frequencies, e.g. 0.2pi:20pi:12,1.4pi")
    r.add_argument("--taus", default="10", help="durations τ (default 10)")
    r.add_argument("--t-obs", type=float, default=0.0,
                   help="observation delay after the perturbation: Δx read at t+τ+t_obs (default 0, the review's)")
    r.add_argument("--no-measure-af", action="store_true",
                   help="skip measuring ω_AF from the ringing spectrum at the earliest branch point")
    r.set_defaults(func=cmd_scan_response)

    s = kinds.add_parser("susceptibility", help="χ_α(t) from the δt = 0.1 pressure drop")
    common(s)
    s.add_argument("--duration", type=float, default=0.1, help="duration δt of the drop (default 0.1)")
    s.add_argument("--v-rest", type=float, default=1e-4, help="at-rest speed threshold (default 1e-4)")
    s.add_argument("--max-time", type=float, default=100.0, help="longest wait for rest (default 100)")
    s.set_defaults(func=cmd_scan_susceptibility)

    fig = sub.add_parser("figure", help="figures from response and susceptibility tables")
    figs = fig.add_subparsers(dest="figure", required=True, metavar="FIGURE")
    fr = figs.add_parser("response", help="Π(t) for several ω (Fig. 8) and Δt_a(ω) (Fig. 9 top)")
    fr.add_argument("tables", nargs="+")
    fr.add_argument("--out", default=None, help="output directory (default: beside the table)")
    fr.add_argument("--fraction", type=float, default=0.2, help="threshold fraction of Δx_slip (default 0.2)")
    fr.add_argument("--combine", default=None, metavar="NAME",
                    help="concatenate the tables (scans of the same slip) into one figure pair NAME_*.png")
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



def _setup(args, scan: str):
    from granfault.cli import rundir
    from granfault.fault.scene import params_from_dict
    from granfault.replicas.scan import branch_times, slip_info, states_from_run
    from granfault.tables import read_parquet

    out_dir, info = rundir.read_run(args.dir)
    slips_path = out_dir / "slips.parquet"
    if slips_path.is_file():
        slips = read_parquet(slips_path)[0]
    else:
        from granfault.fault.slips import detect_slips

        slips = detect_slips(rundir.read_timeseries(out_dir),
                             drive_velocity=info["params"]["v_drive"] or 0.01)
    slip = slip_info(slips, args.slip)
    if args.threads < 1:
        raise InvalidParameterError(f"invalid parameter `--threads`: must be >= 1, got {args.threads}")
    if (args.leads is None) == (args.states is None):
        raise InvalidParameterError("invalid parameter `--leads`/`--states`: give exactly one of them")
    if args.states is not None:
        from granfault.replicas.scan import load_states

        points = load_states(sorted(Path(args.states).glob("*.gfs")))
        late = [p.t for p in points if p.t >= slip["t_s"]]
        if late:
            raise InvalidParameterError(f"invalid parameter `--states`: states at t = {late} are not before the "
                                        f"slip at t_s = {slip['t_s']}")
    else:
        times = branch_times(slip["t_s"], parse_values(args.leads, "--leads"), t_min=0.0)
        points, info = states_from_run(out_dir, times, threads=args.threads, cache=not args.no_cache,
                                       progress=not args.quiet)
    params = params_from_dict(info["params"])
    out = Path(args.out) if args.out else out_dir / "scans" / f"{scan}_slip{args.slip}.parquet"
    return out_dir, info, params, slip, points, out


def _client(args):
    from granfault.sweep import dask_client

    return None if args.dask is None else dask_client(args.dask, n_workers=args.workers)


def cmd_scan_response(args: argparse.Namespace) -> int:
    from granfault.replicas.scan import ResponseGrid, scan_response
    from granfault.sweep import close_client
    from granfault.tables import write_parquet

    grid = ResponseGrid(kinds=tuple(k.strip() for k in args.kinds.split(",") if k.strip()),
                        alphas=parse_values(args.alphas, "--alphas"), omegas=parse_values(args.omegas, "--omegas"),
                        taus=parse_values(args.taus, "--taus"), t_obs=args.t_obs)
    for p in grid.perturbations():
        p.check_resolution(_dt(args))  # refuse before any work
    out_dir, info, params, slip, points, out = _setup(args, "response")
    meta_extra = {}
    if not args.no_measure_af:
        meta_extra = _measure_af(points[0], params, info, args)
    client = _client(args)
    say(args, f"granfault: {len(points)} branch points × {len(grid.perturbations())} perturbations")
    t0 = time.perf_counter()
    try:
        df = scan_response(points, params=params, preparation=info["preparation"], grid=grid, slip=slip,
                           threads=args.threads, client=client, progress=not args.quiet)
    finally:
        close_client(client)
    wall = time.perf_counter() - t0
    meta = {"scene": "fault", "params": info["params"], "seed": params.seed, "preparation": info["preparation"],
            "slip": slip, "grid": grid.as_dict(), "threads": args.threads, "backend": "dask" if args.dask else "local",
            "wall_seconds": wall, "run_dir": str(out_dir), **meta_extra}
    write_parquet(df, out, kind="response_scan", metadata=meta)
    say(args, f"granfault: {df.height} replicas in {wall:.1f} s -> {out}")
    return 0


def _dt(args) -> float:
    from granfault.cli import rundir

    _, info = rundir.read_run(args.dir)
    return float(info["params"]["dt"])


def _measure_af(point, params, info, args) -> dict:
    from granfault.replicas.protocol import branch_from_bytes, ringing_spectrum
    from granfault.replicas.response import omega_af_eq41, peak_frequency

    f = branch_from_bytes(point.state, params, info["preparation"], stop_drive=False)
    spec = ringing_spectrum(f, threads=args.threads)
    w_af = peak_frequency(spec["omega"], spec["power"])
    eq = omega_af_eq41(width=params.width, kn=params.kn)
    say(args, f"granfault: measured ω_AF = {w_af / math.pi:.3f}π at t = {point.t:.1f} (Eq. 4.1: {eq / math.pi:.3f}π)")
    return {"omega_af_measured": w_af, "omega_af_eq41": eq, "omega_af_t": point.t}


def cmd_scan_susceptibility(args: argparse.Namespace) -> int:
    from granfault.replicas.protocol import RestCriterion
    from granfault.replicas.scan import scan_susceptibility
    from granfault.sweep import close_client
    from granfault.tables import write_parquet

    alphas = parse_values(args.alphas, "--alphas")
    rest = RestCriterion(v_rest=args.v_rest, max_time=args.max_time)
    out_dir, info, params, slip, points, out = _setup(args, "susceptibility")
    client = _client(args)
    t0 = time.perf_counter()
    try:
        df = scan_susceptibility(points, params=params, preparation=info["preparation"], alphas=alphas,
                                 duration=args.duration, rest=rest, slip=slip, threads=args.threads,
                                 client=client, progress=not args.quiet)
    finally:
        close_client(client)
    wall = time.perf_counter() - t0
    meta = {"scene": "fault", "params": info["params"], "seed": params.seed, "preparation": info["preparation"],
            "slip": slip, "alphas": list(alphas), "duration": args.duration, "rest": rest.as_dict(),
            "threads": args.threads, "backend": "dask" if args.dask else "local", "wall_seconds": wall,
            "run_dir": str(out_dir)}
    write_parquet(df, out, kind="susceptibility_scan", metadata=meta)
    say(args, f"granfault: {df.height} replica pairs in {wall:.1f} s -> {out}")
    return 0


def cmd_figure_response(args: argparse.Namespace) -> int:
    import polars as pl

    from granfault.figures import save_figure
    from granfault.replicas.plots import figure_pi, figure_time_advance
    from granfault.tables import read_parquet

    loaded = [(Path(t), *read_parquet(t)) for t in args.tables]
    if args.combine:
        slips = {(m.get("slip") or {}).get("t_s") for _, _, m in loaded}
        if len(slips) != 1:
            raise InvalidParameterError("invalid parameter `--combine`: the tables are scans of different slips")
        df = pl.concat([d for _, d, _ in loaded])
        loaded = [(Path(args.tables[0]).with_name(args.combine + ".parquet"), df, loaded[0][2])]
    for t, df, meta in loaded:
        out = Path(args.out) if args.out else t.parent
        a = save_figure(figure_pi(df, meta=meta), out / f"{t.stem}_pi.png", bbox_inches="tight")
        b = save_figure(figure_time_advance(df, meta=meta, fraction=args.fraction), out / f"{t.stem}_time_advance.png",
                        bbox_inches="tight")
        print(f"granfault: wrote {a} and {b}")
    return 0


def cmd_figure_susceptibility(args: argparse.Namespace) -> int:
    import polars as pl

    from granfault.figures import save_figure
    from granfault.replicas.plots import figure_chi
    from granfault.tables import read_parquet

    frames = [read_parquet(t)[0] for t in args.tables]
    df = pl.concat(frames)
    out = Path(args.out) if args.out else Path(args.tables[0]).parent
    p = save_figure(figure_chi(df), out / "susceptibility.png", bbox_inches="tight")
    print(f"granfault: wrote {p}")
    return 0


def cmd_figure_omega_max(args: argparse.Namespace) -> int:
    from granfault.figures import save_figure
    from granfault.replicas.plots import figure_omega_max
    from granfault.replicas.response import RHO_GRAIN
    from granfault.tables import read_parquet

    tables = [read_parquet(t) for t in args.tables]
    p = save_figure(figure_omega_max(tables, rho=args.rho or RHO_GRAIN), args.out, bbox_inches="tight")
    print(f"granfault: wrote {p}")
    return 0
