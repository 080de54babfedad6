"""``granfault block ...`` sub-commands.

* ``granfault block phase-diagram --model C --out DIR`` — φ over an (f, A) grid; writes
  ``DIR/phase_<model>.parquet`` and ``DIR/phase_<model>.png``.
* ``granfault block accuracy --out DIR`` — work-precision table ``DIR/accuracy.parquet`` and
  figure ``DIR/accuracy.png``.
* ``granfault block velocity-scan --model B --vib 2:0.05 --out DIR`` — φ against V_d, unvibrated
  and for each ``--vib F:A``; writes ``DIR/vscan_<model>[_<tag>].parquet`` and ``.png``.
* ``granfault block stiffness-scan --model A --stiffness 1e3 --stiffness 1e5 --amp-scaled 0.1
  --out DIR`` — φ against f/f0 at A = C m g/k_n for each k_n (γ_n rescaled, same restitution);
  writes ``DIR/stiffness_<model>[_<tag>].parquet`` and ``.png``.
* ``granfault block compare FIRST.parquet SECOND.parquet [--scaled]`` — the points where two phase
  diagrams differ (and how many stick-slip points lie above the detachment line in each);
  ``--scaled`` matches them in f/f0 and A k_n/(m g), for diagrams at different k_n.
* ``granfault block run --model A --amp 0.03 --freq 1 --out DIR`` — one run; writes
  ``DIR/run_<model>[_<tag>].parquet`` (trajectory) and ``.png``, prints φ.

Parameters other than f and A are changed with ``--set NAME=VALUE`` (repeatable), e.g.
``--set v_d=0.05 --set k_n=2000``. ``--set k_n=...`` changes the stiffness alone (and so the
restitution); ``--kn K`` instead sets k_n = K and scales γ_n by sqrt(K/k_n) so that the
restitution stays that of the base parameters (e ≈ 0.605 at the defaults; γ_n = 100 at
K = 1e5). ``--plate-tangential friction|friction+drag`` switches on an alternative reading of
Eqs. 3.4–3.7 (the surface's tangential velocity Ż sin α in F, or in F and γ_t; see
:class:`BlockParams`). Without ``--dt-max`` the largest step is 2e-3 · sqrt(1000 m/k_n)
(≈ 100 steps per contact period).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import polars as pl

from granfault.errors import InvalidParameterError

__all__ = ["register_cli"]


def _params(args, **extra):
    from granfault.block.params import BlockParams
    from granfault.cli.options import parse_overrides

    changes = parse_overrides(args.set or [], BlockParams, exclude=("model", "plate_tangential"),
                              hint="the model is --model, the reading --plate-tangential")
    changes.update(extra)
    params = BlockParams(model=args.model, plate_tangential=args.plate_tangential, **changes)
    return params if args.kn is None else params.with_stiffness(args.kn)


def _dt_max(args, params) -> float:
    """``--dt-max`` if given, else :func:`granfault.block.phase.default_dt_max` of ``params``."""
    from granfault.block.phase import default_dt_max

    return default_dt_max(params) if args.dt_max is None else args.dt_max


def _title(params) -> str:
    alt = "" if params.plate_tangential == "off" else f"\nplate tangential motion: {params.plate_tangential}"
    return f"model {params.model}, $k_n$={params.k_n:g}, $\\gamma_n$={params.gamma_n:.3g}: log10 φ{alt}"


def _stem(kind: str, params, tag: str) -> str:
    return f"{kind}_{params.model}" + (f"_{tag}" if tag else "")


def _cmd_phase(args) -> int:
    from granfault.block.phase import (
        REENTRY_MARGIN,
        PhaseProtocol,
        log_grid,
        phase_diagram,
        reentrance_frequency,
        reentrant_amplitudes,
        sliding_onset,
    )
    from granfault.block.plots import plot_phase_diagram
    from granfault.figures import save_figure

    params = _params(args)
    protocol = PhaseProtocol(t_transient=args.t_transient, t_avg=args.t_avg, dt_max=_dt_max(args, params),
                             steps_per_period=args.steps_per_period, threads=args.threads)
    freqs = log_grid(args.f_min, args.f_max, args.nf, "f")
    amps = log_grid(args.a_min, args.a_max, args.na, "A")
    from granfault.sweep import close_client, dask_client

    client = dask_client(args.scheduler, n_workers=args.workers) if args.backend == "dask" else None
    try:
        pd = phase_diagram(params, freqs, amps, protocol=protocol, workers=1 if client else args.workers,
                           client=client, progress=not args.quiet)
    finally:
        close_client(client)
    out = Path(args.out)
    stem = _stem("phase", params, args.tag)
    table_path = pd.write(out / f"{stem}.parquet")
    fig_path = save_figure(plot_phase_diagram(pd.table, title=_title(params)), out / f"{stem}.png")
    print(f"model {params.model}: k_n={params.k_n:g}, gamma_n={params.gamma_n:.4g} (e={params.restitution:.4f}), "
          f"dt_max={protocol.dt_max:.3g}, plate_tangential={params.plate_tangential}")
    print(f"  {args.nf}x{args.na} grid in {pd.wall_seconds:.1f} s -> {table_path}, {fig_path}")
    onset = sliding_onset(pd.table)
    for row in onset.iter_rows(named=True):
        a = row["amp_sliding_onset"]
        print(f"  f={row['freq']:.4g}: sliding from A={a if a is None else f'{a:.3g}'}"
              f"  (g/(2pi f)^2={row['a_detach']:.3g}, unloading={row['a_unload']:.3g})")
    re = reentrant_amplitudes(pd.table)
    print(f"  re-entrant (stick-slip -> sliding -> stick-slip with f) at {len(re)} amplitudes"
          + (f": {min(re):.3g} .. {max(re):.3g}" if re else ""))
    f_re = reentrance_frequency(pd.table)
    print(f"  lowest f with stick-slip at A >= {REENTRY_MARGIN:g} g/(2 pi f)^2: "
          + ("none" if f_re is None else f"{f_re:.4g} (f/f0 = {f_re / params.contact_frequency:.3g})"))
    return 0


def _cmd_accuracy(args) -> int:
    from granfault.block.accuracy import work_precision
    from granfault.block.plots import plot_work_precision
    from granfault.figures import save_figure
    from granfault.tables import write_parquet

    table, meta = work_precision(repeats=args.repeats)
    out = Path(args.out)
    path = write_parquet(table, out / "accuracy.parquet", kind="block_accuracy", metadata=meta)
    fig = save_figure(plot_work_precision(table), out / "accuracy.png")
    for row in table.iter_rows(named=True):
        print(f"{row['case']:<10} {row['scheme']:<9} dt={row['dt']:<7g} error={row['error']:.3e}"
              f"  wall={row['wall_seconds'] * 1e3:.2f} ms")
    print(f"-> {path}, {fig}")
    return 0


def _cmd_run(args) -> int:
    from granfault.block.plots import plot_trajectory
    from granfault.block.run import simulate
    from granfault.figures import save_figure
    from granfault.tables import write_parquet

    params = _params(args, amp=args.amp, freq=args.freq)
    run = simulate(params, dt=args.dt, t_end=args.t_end, t_transient=args.t_transient,
                   scheme=args.scheme, record_every=args.record_every)
    out = Path(args.out)
    stem = _stem("run", params, args.tag)
    path = write_parquet(run.trajectory, out / f"{stem}.parquet", kind="block_trajectory",
                         metadata={"params": params.to_dict(), "summary": run.summary, "dt": args.dt,
                                   "scheme": args.scheme})
    fig = save_figure(plot_trajectory(run.trajectory, v_d=params.v_d,
                                      title=f"model {params.model}, f={params.freq:g}, A={params.amp:g}, "
                                            f"phi={run.phi:.3g}"), out / f"{stem}.png")
    print(f"phi={run.phi:.4g}  " + "  ".join(f"{k}={v:.4g}" for k, v in run.summary.items() if k != "phi"))
    print(f"-> {path}, {fig}")
    return 0


def _vibration(text: str) -> tuple[float, float]:
    f, sep, a = text.partition(":")
    try:
        if not sep:
            raise ValueError(text)
        return float(f), float(a)
    except ValueError:
        raise InvalidParameterError(f"invalid --vib {text!r}: use F:A with F > 0, e.g. 2:0.05") from None


def _cmd_velocity(args) -> int:
    from granfault.block.phase import PhaseProtocol, log_grid
    from granfault.block.plots import plot_velocity_scan
    from granfault.block.scan import velocity_scan
    from granfault.figures import save_figure

    params = _params(args)
    vibrations = [(1.0, 0.0)] + [_vibration(v) for v in args.vib or []]
    protocol = PhaseProtocol(t_transient=args.t_transient, t_avg=args.t_avg, dt_max=_dt_max(args, params),
                             threads=args.threads)
    scan = velocity_scan(params, log_grid(args.vd_min, args.vd_max, args.nv, "V_d"), vibrations,
                         protocol=protocol, travel=args.travel)
    out = Path(args.out)
    stem = _stem("vscan", params, args.tag)
    path = scan.write(out / f"{stem}.parquet")
    v_bump = math.sqrt(params.k_d / params.mass) / params.k_x if params.amp_x > 0 else None
    fig = save_figure(plot_velocity_scan(scan.table, v_star=params.v_star, v_bump=v_bump), out / f"{stem}.png")
    print(f"model {params.model}: {scan.table.height} runs in {scan.wall_seconds:.1f} s -> {path}, {fig}")
    for row in scan.table.iter_rows(named=True):
        print(f"  V_d={row['v_d']:<9.4g} f={row['freq']:<6g} A={row['amp']:<8g} phi={row['phi']:.4g}"
              f"  stuck={row['stuck_fraction']:.2f}  flight={row['flight_fraction']:.2f}")
    return 0


def _cmd_stiffness(args) -> int:
    from granfault.block.phase import PhaseProtocol, log_grid
    from granfault.block.plots import plot_stiffness_scan
    from granfault.block.scan import stick_slip_above_line, stiffness_scan
    from granfault.figures import save_figure

    params = _params(args)
    protocol = PhaseProtocol(t_transient=args.t_transient, t_avg=args.t_avg, threads=args.threads)
    scan = stiffness_scan(params, args.stiffness, args.amp_scaled, log_grid(args.r_min, args.r_max, args.nf, "f/f0"),
                          protocol=protocol)
    out = Path(args.out)
    stem = _stem("stiffness", params, args.tag)
    path = scan.write(out / f"{stem}.parquet")
    fig = save_figure(plot_stiffness_scan(scan.table), out / f"{stem}.png")
    print(f"model {params.model}: {scan.table.height} runs in {scan.wall_seconds:.1f} s -> {path}, {fig}")
    for row in scan.table.iter_rows(named=True):
        print(f"  k_n={row['k_n']:<8g} A={row['amp_scaled']:g} mg/k_n  f/f0={row['f_over_f0']:<7.3g}"
              f" f={row['freq']:<8.4g} phi={row['phi']:.4g}  {'above' if row['above_line'] else 'below'} the line")
    print("stick-slip above the detachment line A = g/(2 pi f)^2:")
    for row in stick_slip_above_line(scan.table).iter_rows(named=True):
        span = ("none" if row["r_min"] is None else
                f"f/f0 = {row['r_min']:.3g} .. {row['r_max']:.3g} (f = {row['f_min']:.4g} .. {row['f_max']:.4g})")
        print(f"  A = {row['amp_scaled']:g} mg/k_n, k_n = {row['k_n']:g}: {row['n_stick_slip']}/{row['n_above']}"
              f" points, {span}")
    return 0


def _cmd_compare(args) -> int:
    from granfault.block.phase import REENTRY_MARGIN, STUCK_MIN, compare_phases
    from granfault.tables import read_parquet

    tables = [read_parquet(path) for path in (args.first, args.second)]
    first, second = (_scaled(df, meta) if args.scaled else df for df, meta in tables)
    if args.scaled:
        print("scaled units: f -> f/f0, A -> A k_n/(m g_eff)")
    cmp = compare_phases(first, second)
    diff = cmp.filter(pl.col("differs"))
    above = pl.col("amp") >= REENTRY_MARGIN * pl.col("a_detach")
    print(f"{cmp.height} common points, {diff.height} with different phases; "
          f"max |log10 phi_1 - log10 phi_2| = {_max_log_ratio(cmp):.3g}")
    for i, label in ((1, "first"), (2, "second")):
        ss = cmp.filter(above & (pl.col(f"phase_{i}") == "stick-slip"))
        stuck = ss.filter(pl.col(f"stuck_{i}") >= STUCK_MIN)
        fs = stuck["freq"].to_numpy()
        span = "" if fs.size == 0 else f" (f = {fs.min():.4g} .. {fs.max():.4g})"
        print(f"  stick-slip at A >= {REENTRY_MARGIN:g} g/(2 pi f)^2 in the {label}: {ss.height} points, "
              f"{stuck.height} of them stuck >= {STUCK_MIN:g} of the time{span}")
    for row in diff.iter_rows(named=True):
        print(f"  f={row['freq']:<8.4g} A={row['amp']:<9.3g} A/A_c={row['amp'] / row['a_detach']:<8.3g} "
              f"{row['phase_1']} (phi={row['phi_1']:.3g}) vs {row['phase_2']} (phi={row['phi_2']:.3g})")
    return 0


def _scaled(table, meta):
    """``table`` with f in units of f0 = sqrt(k_n/m)/2π and A, a_detach in units of m g_eff/k_n
    (the parameters are read from the table's metadata)."""
    from granfault.block.params import BlockParams

    params = BlockParams(**meta["params"])
    load = params.mass * params.g_eff / params.k_n
    return table.with_columns(pl.col("freq") / params.contact_frequency, pl.col("amp") / load,
                              pl.col("a_detach") / load)


def _max_log_ratio(cmp) -> float:
    import numpy as np

    lo = 1e-6
    a = np.log10(np.maximum(cmp["phi_1"].to_numpy(), lo))
    b = np.log10(np.maximum(cmp["phi_2"].to_numpy(), lo))
    return float(np.max(np.abs(a - b)))


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=["A", "B", "C"], default="A", help="block model (default A)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a BlockParams default (repeatable)")
    p.add_argument("--kn", type=float, default=None, metavar="K",
                   help="set k_n = K and scale gamma_n by sqrt(K/k_n) to keep the restitution")
    p.add_argument("--plate-tangential", choices=["off", "friction", "friction+drag"], default="off",
                   help="alternative readings: the surface's tangential velocity Z' sin(alpha) enters F "
                        "(friction) or F and gamma_t (friction+drag); default off (the printed equations)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--tag", default="", help="suffix of the output file names")


def register_cli(subparsers) -> None:
    """Add ``block`` with its sub-commands to the top-level ``granfault`` parser."""
    block = subparsers.add_parser("block", help="single-block models A, B, C under vibration")
    sub = block.add_subparsers(dest="block_command", required=True, metavar="SUBCOMMAND")

    ph = sub.add_parser("phase-diagram", help="phi over an (f, A) grid, Parquet + PNG")
    _model_args(ph)
    ph.add_argument("--f-min", type=float, default=0.05)
    ph.add_argument("--f-max", type=float, default=50.0)
    ph.add_argument("--nf", type=int, default=25)
    ph.add_argument("--a-min", type=float, default=1e-5)
    ph.add_argument("--a-max", type=float, default=10.0)
    ph.add_argument("--na", type=int, default=25)
    ph.add_argument("--t-transient", type=float, default=100.0)
    ph.add_argument("--t-avg", type=float, default=400.0, help="averaging time t_a of phi")
    ph.add_argument("--dt-max", type=float, default=None, help="default 2e-3 sqrt(1000 m/k_n)")
    ph.add_argument("--steps-per-period", type=float, default=40.0)
    ph.add_argument("--threads", type=int, default=0, help="engine threads with one worker (0 = all cores)")
    ph.add_argument("--workers", type=int, default=1,
                    help="worker processes, one frequency column each, one engine thread each (default 1)")
    ph.add_argument("--backend", choices=("local", "dask"), default="local")
    ph.add_argument("--scheduler", default=None, help="dask scheduler address (default: a local cluster)")
    ph.add_argument("--quiet", action="store_true", help="no progress line")
    ph.set_defaults(func=_cmd_phase)

    ac = sub.add_parser("accuracy", help="error vs run time, fixed-step vs event-located RK4")
    ac.add_argument("--out", required=True, help="output directory")
    ac.add_argument("--repeats", type=int, default=3, help="timing repeats (best is kept)")
    ac.set_defaults(func=_cmd_accuracy)

    vs = sub.add_parser("velocity-scan", help="phi against the drive velocity V_d, with and without vibration")
    _model_args(vs)
    vs.add_argument("--vd-min", type=float, default=2e-3)
    vs.add_argument("--vd-max", type=float, default=2.0)
    vs.add_argument("--nv", type=int, default=25)
    vs.add_argument("--vib", action="append", metavar="F:A",
                    help="a vibration (f, A) besides the unvibrated curve (repeatable)")
    vs.add_argument("--travel", type=float, default=10.0,
                    help="drive travel V_d t_a of the averaging window (t_a >= --t-avg)")
    vs.add_argument("--t-transient", type=float, default=100.0, help="at least; stretched to travel/(4 V_d)")
    vs.add_argument("--t-avg", type=float, default=400.0, help="at least; stretched to travel/V_d")
    vs.add_argument("--dt-max", type=float, default=None, help="default 2e-3 sqrt(1000 m/k_n)")
    vs.add_argument("--threads", type=int, default=0, help="0 = all cores")
    vs.set_defaults(func=_cmd_velocity)

    st = sub.add_parser("stiffness-scan",
                        help="phi against f/f0 at A fixed in units of m g/k_n, for several k_n at fixed restitution")
    _model_args(st)
    st.add_argument("--stiffness", type=float, action="append", required=True, metavar="K",
                    help="a k_n (repeatable); gamma_n is scaled to keep the restitution of the base parameters")
    st.add_argument("--amp-scaled", type=float, action="append", required=True, metavar="C",
                    help="an amplitude A = C m g/k_n (repeatable)")
    st.add_argument("--r-min", type=float, default=0.2, help="smallest f/f0")
    st.add_argument("--r-max", type=float, default=20.0, help="largest f/f0")
    st.add_argument("--nf", type=int, default=30)
    st.add_argument("--t-transient", type=float, default=100.0)
    st.add_argument("--t-avg", type=float, default=400.0)
    st.add_argument("--threads", type=int, default=0, help="0 = all cores")
    st.set_defaults(func=_cmd_stiffness)

    cp = sub.add_parser("compare", help="compare two phase-diagram tables point by point")
    cp.add_argument("first", help="a phase_*.parquet")
    cp.add_argument("second", help="another phase_*.parquet on a grid sharing points with the first")
    cp.add_argument("--scaled", action="store_true",
                    help="match points in f/f0 and A k_n/(m g) (diagrams at different k_n on scaled grids)")
    cp.set_defaults(func=_cmd_compare)

    rn = sub.add_parser("run", help="one run: trajectory Parquet + PNG, prints phi")
    _model_args(rn)
    rn.add_argument("--amp", type=float, default=0.0)
    rn.add_argument("--freq", type=float, default=1.0)
    rn.add_argument("--dt", type=float, default=2e-3)
    rn.add_argument("--t-end", type=float, default=500.0)
    rn.add_argument("--t-transient", type=float, default=100.0)
    rn.add_argument("--scheme", choices=["event", "fixed"], default="event")
    rn.add_argument("--record-every", type=int, default=10)
    rn.set_defaults(func=_cmd_run)
