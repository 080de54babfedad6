"""``granfault block ...`` sub-commands.

* ``granfault block phase-diagram --model C --out DIR`` — φ over an (f, A) grid; writes
  ``DIR/phase_<model>.parquet`` and ``DIR/phase_<model>.png``.
* ``granfault block accuracy --out DIR`` — work-precision table ``DIR/accuracy.parquet`` and
  figure ``DIR/accuracy.png``.
* ``granfault block run --model A --amp 0.03 --freq 1 --out DIR`` — one run; writes
  ``DIR/run_<model>[_<tag>].parquet`` (trajectory) and ``.png``, prints φ.

Parameters other than f and A are changed with ``--set NAME=VALUE`` (repeatable), e.g.
``--set v_d=0.05 --set k_n=2000``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from granfault.errors import InvalidParameterError

__all__ = ["register_cli"]


def _params(args, **extra):
    from granfault.block.params import BlockParams

    names = {f.name for f in dataclasses.fields(BlockParams)} - {"model"}
    changes = {}
    for item in args.set or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in names:
            raise InvalidParameterError(
                f"invalid --set {item!r}: use NAME=VALUE with NAME one of {sorted(names)}")
        try:
            changes[key] = float(value)
        except ValueError:
            raise InvalidParameterError(f"invalid --set {item!r}: VALUE must be a number") from None
    changes.update(extra)
    return BlockParams(model=args.model, **changes)


def _cmd_phase(args) -> int:
    from granfault.block.phase import PhaseProtocol, log_grid, phase_diagram, reentrant_amplitudes, sliding_onset
    from granfault.block.plots import plot_phase_diagram
    from granfault.figures import save_figure

    params = _params(args)
    protocol = PhaseProtocol(t_transient=args.t_transient, t_avg=args.t_avg, dt_max=args.dt_max,
                             steps_per_period=args.steps_per_period, threads=args.threads)
    freqs = log_grid(args.f_min, args.f_max, args.nf, "f")
    amps = log_grid(args.a_min, args.a_max, args.na, "A")
    pd = phase_diagram(params, freqs, amps, protocol=protocol)
    out = Path(args.out)
    table_path = pd.write(out / f"phase_{params.model}.parquet")
    fig_path = save_figure(plot_phase_diagram(pd.table), out / f"phase_{params.model}.png")
    print(f"model {params.model}: {args.nf}x{args.na} grid in {pd.wall_seconds:.1f} s -> {table_path}, {fig_path}")
    onset = sliding_onset(pd.table)
    for row in onset.iter_rows(named=True):
        a = row["amp_sliding_onset"]
        print(f"  f={row['freq']:.4g}: sliding from A={a if a is None else f'{a:.3g}'}"
              f"  (g/(2pi f)^2={row['a_detach']:.3g}, unloading={row['a_unload']:.3g})")
    re = reentrant_amplitudes(pd.table)
    print(f"  re-entrant (stick-slip -> sliding -> stick-slip with f) at {len(re)} amplitudes"
          + (f": {min(re):.3g} .. {max(re):.3g}" if re else ""))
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
    stem = f"run_{params.model}" + (f"_{args.tag}" if args.tag else "")
    path = write_parquet(run.trajectory, out / f"{stem}.parquet", kind="block_trajectory",
                         metadata={"params": params.to_dict(), "summary": run.summary, "dt": args.dt,
                                   "scheme": args.scheme})
    fig = save_figure(plot_trajectory(run.trajectory, v_d=params.v_d,
                                      title=f"model {params.model}, f={params.freq:g}, A={params.amp:g}, "
                                            f"phi={run.phi:.3g}"), out / f"{stem}.png")
    print(f"phi={run.phi:.4g}  " + "  ".join(f"{k}={v:.4g}" for k, v in run.summary.items() if k != "phi"))
    print(f"-> {path}, {fig}")
    return 0


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=["A", "B", "C"], default="A", help="block model (default A)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a BlockParams default (repeatable)")
    p.add_argument("--out", required=True, help="output directory")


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
    ph.add_argument("--dt-max", type=float, default=2e-3)
    ph.add_argument("--steps-per-period", type=float, default=40.0)
    ph.add_argument("--threads", type=int, default=0, help="0 = all cores")
    ph.set_defaults(func=_cmd_phase)

    ac = sub.add_parser("accuracy", help="error vs run time, fixed-step vs event-located RK4")
    ac.add_argument("--out", required=True, help="output directory")
    ac.add_argument("--repeats", type=int, default=3, help="timing repeats (best is kept)")
    ac.set_defaults(func=_cmd_accuracy)

    rn = sub.add_parser("run", help="one run: trajectory Parquet + PNG, prints phi")
    _model_args(rn)
    rn.add_argument("--amp", type=float, default=0.0)
    rn.add_argument("--freq", type=float, default=1.0)
    rn.add_argument("--dt", type=float, default=2e-3)
    rn.add_argument("--t-end", type=float, default=500.0)
    rn.add_argument("--t-transient", type=float, default=100.0)
    rn.add_argument("--scheme", choices=["event", "fixed"], default="event")
    rn.add_argument("--record-every", type=int, default=10)
    rn.add_argument("--tag", default="", help="suffix of the output file names")
    rn.set_defaults(func=_cmd_run)
