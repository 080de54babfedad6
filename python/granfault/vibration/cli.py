"""Command line of the vibrated scenes (review §3b–c).

    granfault bed scan --preset review --out DIR        frequency scan of the shaken bed
    granfault bed figure DIR [DIR ...] --out DIR        Fig. 6 (+ inset), energy rates, vane ω(f)
    granfault vibrated-fault scan --out DIR             μ(f) of the vibrated fault
    granfault vibrated-fault figure DIR                 μ(f) with f1, f2 marked

A scan directory holds ``scan.parquet`` (schema in :mod:`granfault.vibration.scan`),
``transitions.parquet`` (f1, f2 per curve) and ``run.json`` (what ran, wall time).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from granfault.cli.options import float_list, parse_overrides, preset, say
from granfault.errors import InvalidParameterError

__all__ = [
    "BED_PRESETS",
    "FAULT_PRESETS",
    "cmd_bed_figure",
    "cmd_bed_scan",
    "cmd_fault_figure",
    "cmd_fault_scan",
    "register_cli",
]

#: The f/f1 grid of the bed scans (a choice: ≈ √2 steps from 2 f1 on, up to 80 f1, where the
#: stiffest contacts still recover).
_R = (0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0, 3.0, 4.0, 5.5, 7.5, 10.0, 14.0, 20.0, 28.0, 40.0, 56.0, 80.0)
_SAME_E = ((0.5, 0.5), (0.7, 0.7), (0.8, 0.8), (0.9, 0.9))

#: Bed scan presets: (bed parameters, ScanSpec keywords). Each is a choice sized for 2 cores;
#: every one runs the default bed (lid at φ = 0.50, μ = 0.2, probe contacts at e_g).
BED_PRESETS: dict[str, dict[str, Any]] = {
    # seconds: smoke test of the whole chain
    "quick": {"bed": {}, "spec": {"ratios": (0.7, 1.5, 4.0), "amplitudes": (0.05,), "pairs": ((0.8, 0.8),),
                                  "seeds": (0,), "transient": 10.0, "window": 30.0}},
    # Fig. 6 and its inset: two amplitudes, e_g = e_b in {0.5, 0.7, 0.8, 0.9}, three beds each
    "review": {"bed": {}, "spec": {"ratios": _R, "amplitudes": (0.025, 0.05), "pairs": _SAME_E,
                                   "seeds": (0, 1, 2)}},
    # Fig. 6's mixed pairs: (e_g, e_b) swapped about each other, A = 0.05
    "mixed": {"bed": {}, "spec": {"ratios": _R, "amplitudes": (0.05,),
                                  "pairs": ((0.9, 0.5), (0.5, 0.9), (0.9, 0.7), (0.7, 0.9)), "seeds": (0, 1, 2)}},
    # stiffness against dissipation: run with --kn 2e4 and --kn 2e5 (the automatic dt follows)
    "stiffness": {"bed": {}, "spec": {"ratios": _R + (113.0, 160.0), "amplitudes": (0.05,),
                                      "pairs": ((0.5, 0.5), (0.8, 0.8), (0.9, 0.9)), "seeds": (0, 1)}},
    # the experiment's vane under a constant torque
    "vane": {"bed": {"probe": "vane"}, "spec": {"ratios": _R[:15], "amplitudes": (0.025, 0.05), "pairs": ((0.8, 0.8),),
                                                "seeds": (0, 1, 2)}},
}

#: Vibrated-fault presets: fault keywords, amplitude, frequencies (choices).
FAULT_PRESETS: dict[str, dict[str, Any]] = {
    "quick": {"amplitude": 0.1, "frequencies": (0.2, 0.6), "transient": 10.0, "window": 40.0},
    "demo": {"amplitude": 0.1,
             "frequencies": (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0, 11.0,
                             16.0, 22.0, 32.0),
             "transient": 50.0, "window": 300.0},
}


def register_cli(sub: argparse._SubParsersAction) -> None:
    bed = sub.add_parser("bed", help="the shaken bed with a probe (review §3c)")
    bs = bed.add_subparsers(dest="bed_cmd", required=True, metavar="ACTION")
    s = bs.add_parser("scan", help="frequency scan (probe velocity, energy rates) -> Parquet")
    s.add_argument("--preset", default="quick", help=f"one of {sorted(BED_PRESETS)} (default quick)")
    s.add_argument("--out", required=True, help="output directory (new or empty)")
    s.add_argument("--ratios", default=None, help="f/f1 values, comma-separated (overrides the preset)")
    s.add_argument("--amplitudes", default=None, help="A values, comma-separated")
    s.add_argument("--restitution", default=None,
                   help="e_g:e_b pairs, comma-separated, e.g. 0.8:0.8,0.9:0.6")
    s.add_argument("--seeds", type=int, default=None, help="number of beds (seeds 0..N-1)")
    s.add_argument("--window", type=float, default=None, help="measurement window (time units)")
    s.add_argument("--transient", type=float, default=None, help="discarded transient (time units)")
    s.add_argument("--probe", choices=("cross", "vane"), default=None)
    s.add_argument("--kn", type=float, default=None, help="contact stiffness k_n (default: the preset's)")
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                   help="override a BedParams field (repeatable), e.g. --set mu=0 --set packing_fraction=none")
    s.add_argument("--backend", choices=("local", "dask"), default="local")
    s.add_argument("--scheduler", default=None, help="dask scheduler address (default: a local cluster)")
    s.add_argument("--threads", type=int, default=2, help="worker threads (default 2)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_bed_scan)

    fg = bs.add_parser("figure", help="figures from one or more scan directories")
    fg.add_argument("dirs", nargs="+", help="scan directories written by `granfault bed scan`")
    fg.add_argument("--out", required=True, help="directory for the PNGs")
    fg.set_defaults(func=cmd_bed_figure)

    vf = sub.add_parser("vibrated-fault", help="the fault with a vibrating bottom plate (review §3b)")
    vs = vf.add_subparsers(dest="vf_cmd", required=True, metavar="ACTION")
    s = vs.add_parser("scan", help="friction μ(f) -> Parquet")
    s.add_argument("--preset", default="quick", help=f"one of {sorted(FAULT_PRESETS)} (default quick)")
    s.add_argument("--out", required=True)
    s.add_argument("--amplitude", type=float, default=None)
    s.add_argument("--frequencies", default=None, help="f values, comma-separated")
    s.add_argument("--seed", type=int, default=3)
    s.add_argument("--damping", type=float, default=0.0,
                   help="Capozza's viscous bath η on the grains (1/time, default 0: none)")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_fault_scan)
    fg = vs.add_parser("figure", help="μ(f) figure of a scan directory")
    fg.add_argument("dir")
    fg.add_argument("--out", default=None, help="PNG path (default DIR/mu_f.png)")
    fg.set_defaults(func=cmd_fault_figure)




def cmd_bed_scan(args: argparse.Namespace) -> int:
    from granfault.cli import rundir
    from granfault.sweep import close_client, dask_client
    from granfault.tables import write_parquet
    from granfault.vibration.bed import BedParams
    from granfault.vibration.scan import ScanSpec, timed_scan, transitions_table, write_scan

    if args.threads < 1 or args.threads > 2:
        raise InvalidParameterError(f"invalid parameter `--threads`: use 1 or 2 on this machine, got {args.threads}")
    pre = preset(BED_PRESETS, args.preset)
    bed_kw = dict(pre["bed"])
    if args.probe:
        bed_kw["probe"] = args.probe
    if args.kn is not None:
        bed_kw["kn"] = args.kn
    bed_kw.update(parse_overrides(args.overrides, BedParams, exclude=("seed", "probe", "kn"),
                                  hint="the seed is --seeds, the probe --probe, k_n --kn"))
    base = BedParams(**bed_kw)
    base.validate()
    spec_kw = dict(pre["spec"])
    if args.ratios:
        spec_kw["ratios"] = float_list(args.ratios, "--ratios", gt=0, nonempty=True)
    if args.amplitudes:
        spec_kw["amplitudes"] = float_list(args.amplitudes, "--amplitudes", ge=0, nonempty=True)
    if args.restitution:
        try:
            spec_kw["pairs"] = tuple(tuple(float(x) for x in p.split(":")) for p in args.restitution.split(","))
        except ValueError:
            raise InvalidParameterError("invalid parameter `--restitution`: expected e_g:e_b pairs") from None
    if args.seeds is not None:
        spec_kw["seeds"] = tuple(range(args.seeds))
    for k in ("window", "transient"):
        if getattr(args, k) is not None:
            spec_kw[k] = getattr(args, k)
    spec = ScanSpec(**spec_kw)
    spec.validate()
    out = rundir.create(args.out)
    client = dask_client(args.scheduler, n_workers=args.threads) if args.backend == "dask" else None
    say(args, f"granfault: bed scan {args.preset} -> {out}")
    try:
        df, wall = timed_scan(base, spec, workers=1 if client else args.threads, client=client,
                              progress=not args.quiet)
    finally:
        close_client(client)
    write_scan(df, out / "scan.parquet", base=base, spec=spec, wall_seconds=wall, backend=args.backend,
               extra={"preset": args.preset})
    tr = transitions_table(df)
    write_parquet(tr, out / "transitions.parquet", kind="vibration_transitions",
                  metadata={"preset": args.preset, "base": asdict(base)})
    rundir.write_json(out / rundir.RUN_JSON, {"scene": "shaken_bed_scan", "preset": args.preset,
                                              "base": asdict(base), "spec": asdict(spec), "wall_seconds": wall,
                                              "threads": args.threads, "backend": args.backend,
                                              "points": df.height})
    say(args, f"granfault: {df.height} rows in {wall:.1f} s")
    if not args.quiet:
        print(tr)
    return 0


def cmd_bed_figure(args: argparse.Namespace) -> int:
    import polars as pl

    from granfault.tables import read_parquet
    from granfault.vibration.plots import bed_figures

    frames = []
    for d in args.dirs:
        p = Path(d) / "scan.parquet"
        if not p.is_file():
            raise InvalidParameterError(f"invalid parameter `dirs`: {d} has no scan.parquet")
        frame, meta = read_parquet(p)
        if "kn" not in frame.columns:  # tables written before the kn column: take it from the metadata
            frame = frame.with_columns(pl.lit(float(meta.get("base", {}).get("kn", 2000.0))).alias("kn"))
        frames.append(frame)
    df = pl.concat(frames, how="diagonal_relaxed")
    paths = bed_figures(df, Path(args.out))
    from granfault.tables import write_parquet
    from granfault.vibration.scan import DETECT_LEVEL, ONSET_LEVEL, transitions_table

    cross = df.filter(pl.col("probe") == "cross")
    if cross.height:
        tr = transitions_table(cross)
        paths.append(write_parquet(tr, Path(args.out) / "transitions.parquet", kind="vibration_transitions",
                                   metadata={"sources": list(args.dirs), "onset_level": ONSET_LEVEL,
                                             "detect_level": DETECT_LEVEL}))
        with pl.Config(tbl_cols=20, tbl_width_chars=200):
            print(tr)
    for p in paths:
        print(p)
    return 0


def cmd_fault_scan(args: argparse.Namespace) -> int:
    from granfault.cli import rundir
    from granfault.fault.scene import FaultParams
    from granfault.tables import write_parquet
    from granfault.vibration.vibrated_fault import SMALL_FAULT, detect_friction_drop, scan_fault

    pre = preset(FAULT_PRESETS, args.preset)
    amp = pre["amplitude"] if args.amplitude is None else args.amplitude
    freqs = (pre["frequencies"] if args.frequencies is None
             else float_list(args.frequencies, "--frequencies", gt=0, nonempty=True))
    params = FaultParams(**SMALL_FAULT, seed=args.seed, damping=args.damping)
    out = rundir.create(args.out)
    say(args, f"granfault: vibrated-fault scan {args.preset} (A = {amp}, {len(freqs)} frequencies) -> {out}")
    t0 = time.perf_counter()
    df = scan_fault(params, freqs, amplitude=amp, transient=pre["transient"], window=pre["window"],
                    workers=args.threads, progress=not args.quiet)
    wall = time.perf_counter() - t0
    import polars as pl

    ok = df.filter(pl.col("status") == "ok")
    det = detect_friction_drop(ok.get_column("f").to_numpy(), ok.get_column("mu").to_numpy())
    meta = {"scene": "vibrated_fault", "params": asdict(params), "amplitude": amp, "wall_seconds": wall,
            "detected": det, "preset": args.preset}
    write_parquet(df, out / "mu_scan.parquet", kind="vibrated_fault_scan", metadata=meta)
    rundir.write_json(out / rundir.RUN_JSON, meta)
    say(args, f"granfault: {df.height} points in {wall:.1f} s; detected {det}")
    return 0


def cmd_fault_figure(args: argparse.Namespace) -> int:
    from granfault.figures import save_figure
    from granfault.tables import read_parquet
    from granfault.vibration.plots import plot_mu_f

    p = Path(args.dir) / "mu_scan.parquet"
    if not p.is_file():
        raise InvalidParameterError(f"invalid parameter `dir`: {args.dir} has no mu_scan.parquet")
    df, meta = read_parquet(p)
    out = Path(args.out) if args.out else Path(args.dir) / "mu_f.png"
    fig = plot_mu_f(df, meta.get("detected"))
    fig.tight_layout()
    print(save_figure(fig, out))
    return 0
