"""``granfault endogenous run|figure``: V = 0 replicas before a slip (review Figs. 10–12).

    granfault endogenous run DIR --slip K --out OUT     tables (Parquet with metadata) + figures
    granfault endogenous figure OUT [--only NAME]       figures again from OUT's tables
    granfault endogenous pool OUT [OUT ...] --omega-af W --out POOLED
                                                        means ± errors over slips (CSV + pool.json + figures)
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import polars as pl

from granfault.cli.options import float_list

__all__ = ["FIGURES", "OFF_RESONANCE", "POOL_META", "TABLES", "cmd_figure", "cmd_pool", "cmd_run", "draw",
           "register_cli"]

#: Tables written by ``run`` and the figures drawn from each.
TABLES = ("correlation", "spectrum", "angles", "angle_fractions", "rattlers", "trajectories", "orbits")
FIGURES = ("spectrum", "angles", "trajectories", "orbits")
#: The metadata of each input that ``pool.json`` keeps.
POOL_META = ("run", "seed", "slip", "params", "leads", "after", "keep_drive", "perturbed_leads", "trajectory_leads",
             "window", "sample_every", "omega_p", "alpha_p", "high_pass", "wall_seconds")
#: The ω ≠ ω_AF at which ``pool`` reads |Ĉ| (label → rad per time unit): the top plate's shear
#: line (~0.6π), and π/2, 2π, 3π.
OFF_RESONANCE = {"ω = π/2": 0.5 * math.pi, "ω = 0.6π": 0.6 * math.pi, "ω = 2π": 2 * math.pi, "ω = 3π": 3 * math.pi}


def register_cli(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("endogenous", help="velocity correlations, spectra, P(θ), trajectories of V = 0 replicas")
    kinds = e.add_subparsers(dest="endogenous", required=True, metavar="ACTION")
    r = kinds.add_parser("run", help="replicas before a slip: tables and figures")
    r.add_argument("dir", help="fault run directory (granfault run fault)")
    r.add_argument("--slip", type=int, required=True, help="slip index in the catalogue")
    r.add_argument("--leads", default="1,2,3,4,5,6,8,10,12,14,17,20,25,30,40",
                   help="t_s − t of the unperturbed replicas, comma separated")
    r.add_argument("--after", default="",
                   help="delays t − t_e after the slip's end of further replicas, comma separated "
                        "(default none; e.g. 1,5,20,60)")
    r.add_argument("--perturbed-leads", default="20,5", help="leads of the P+ replicas for P(θ) (default 20,5)")
    r.add_argument("--trajectory-leads", default="30,20,5",
                   help="leads at which grain positions are recorded (default 30,20,5; '' for none)")
    r.add_argument("--omega-p", type=float, default=None, help="ω of P+ (default Eq. 4.1 of the run)")
    r.add_argument("--alpha-p", type=float, default=0.05, help="α of P+ (default 0.05)")
    r.add_argument("--keep-drive", action="store_true",
                   help="every replica keeps the drive V (the driven run) instead of V = 0")
    r.add_argument("--window", type=float, default=40.0, help="sampled time per replica (default 40)")
    r.add_argument("--sample-every", type=int, default=4, help="steps between samples (default 4)")
    r.add_argument("--threads", type=int, default=1)
    r.add_argument("--cache-dir", default=None,
                   help="where branch states are cached (default DIR/branch_states)")
    r.add_argument("--out", required=True, help="output directory (new or empty)")
    r.set_defaults(func=cmd_run)
    f = kinds.add_parser("figure", help="figures from the tables of `endogenous run`")
    f.add_argument("out", help="directory written by `granfault endogenous run`")
    f.add_argument("--only", choices=FIGURES, default=None, help="draw one figure group")
    f.set_defaults(func=cmd_figure)
    p = kinds.add_parser("pool", help="means and standard errors over slips of several `endogenous run` outputs")
    p.add_argument("dirs", nargs="+", metavar="OUT", help="outputs of `granfault endogenous run`, one per slip")
    p.add_argument("--omega-af", type=float, required=True,
                   help="the measured ω_AF (rad per time unit), e.g. from the ringing of the top plate")
    p.add_argument("--omega-gap", type=float, default=None,
                   help="ω_AF of Eq. 4.1 with the measured gap (default: not marked)")
    p.add_argument("--out", required=True, help="output directory (new or empty)")
    p.set_defaults(func=cmd_pool)


def cmd_run(args: argparse.Namespace) -> int:
    from granfault.cli import rundir
    from granfault.endogenous import protocol as endogenous
    from granfault.endogenous import rattlers, trajectories
    from granfault.replicas.response import omega_af_eq41
    from granfault.tables import write_parquet

    leads = float_list(args.leads, "--leads", gt=0)
    perturbed = float_list(args.perturbed_leads, "--perturbed-leads", gt=0)
    traj = float_list(args.trajectory_leads, "--trajectory-leads", gt=0)
    after = float_list(args.after, "--after", ge=0)
    _, info = rundir.read_run(args.dir)
    out = rundir.create(args.out)
    t0 = time.perf_counter()
    res = endogenous.endogenous_scan(args.dir, slip=args.slip, leads=leads, after=after, perturbed_leads=perturbed,
                                     trajectory_leads=traj, omega_p=args.omega_p, alpha_p=args.alpha_p,
                                     keep_drive=args.keep_drive, window=args.window,
                                     sample_every=args.sample_every, threads=args.threads, cache_dir=args.cache_dir)
    p = info["params"]
    meta = {"run": str(args.dir), "params": p, "seed": p["seed"], "slip": res["slip"], "leads": leads,
            "after": after, "keep_drive": args.keep_drive, "perturbed_leads": perturbed, "trajectory_leads": traj,
            "window": args.window,
            "sample_every": args.sample_every, "omega_af_measured": res["omega_af"],
            "omega_af_eq41": omega_af_eq41(width=p["width"], kn=p["kn"]), "omega_p": res["omega_p"],
            "alpha_p": res["alpha_p"], "angle_window": endogenous.ANGLE_WINDOW,
            "high_pass": trajectories.HIGH_PASS,
            "rattlers": {"min_contacts": rattlers.MIN_CONTACTS, "min_mean_contacts": rattlers.MIN_MEAN_CONTACTS,
                         "force_fraction": rattlers.FORCE_FRACTION,
                         "min_held_fraction": rattlers.MIN_HELD_FRACTION},
            "wall_seconds": time.perf_counter() - t0}
    for name in TABLES:
        if name in res:
            write_parquet(res[name], out / f"{name}.parquet", kind=f"endogenous_{name}", metadata=meta)
    draw(out)
    rat = res["rattlers"].filter(res["rattlers"]["perturbation"] == "none")
    peaks = ", ".join(f"{k} {v / math.pi:.2f}π" for k, v in res["omega_af"].items() if k.endswith("/raw"))
    print(f"granfault: |Ĉ| peaks (lead ≤ 20) {peaks} (Eq. 4.1: {meta['omega_af_eq41'] / math.pi:.2f}π); rattlers "
          f"{100 * rat['fraction_held'].mean():.1f} % (mean-contact criterion "
          f"{100 * rat['fraction_contacts'].mean():.1f} %); {meta['wall_seconds']:.0f} s; tables and figures in {out}")
    return 0


def draw(out: Path, only: str | None = None) -> list[Path]:
    """Draw the figures of the tables in ``out`` into ``out/figures`` (``only`` one group)."""
    from granfault.endogenous.plots import endogenous_figures
    from granfault.tables import read_parquet

    out = Path(out)
    tabs: dict[str, Any] = {}
    meta: dict[str, Any] = {}
    for name in TABLES:
        if (out / f"{name}.parquet").is_file():
            tabs[name], meta = read_parquet(out / f"{name}.parquet")
    return endogenous_figures(tabs, meta, out / "figures", only=only)


def cmd_figure(args: argparse.Namespace) -> int:
    paths = draw(Path(args.out), args.only)
    print(f"granfault: {len(paths)} figures in {Path(args.out) / 'figures'}")
    return 0


def cmd_pool(args: argparse.Namespace) -> int:
    """Write the pooled tables (CSV) and figures of :mod:`granfault.endogenous.pool`."""
    from granfault import checks
    from granfault.cli import rundir
    from granfault.endogenous import plots
    from granfault.endogenous import pool as P
    from granfault.figures import save_figure

    tabs, metas = P.load(args.dirs)
    omega_af = checks.number("--omega-af", args.omega_af, gt=0)
    marks = {"ω_AF measured": omega_af}
    if args.omega_gap is not None:
        marks["ω_AF Eq. 4.1 (gap)"] = checks.number("--omega-gap", args.omega_gap, gt=0)
    # Eq. 4.1 with the nominal W, from the first input's metadata (the same run parameters in all)
    marks["ω_AF Eq. 4.1 (W)"] = float(next(iter(metas.values()))["omega_af_eq41"])
    out = rundir.create(args.out)
    # the CSVs carry no metadata: pool.json says what they were pooled from
    rundir.write_json(out / "pool.json", {
        "inputs": [str(d) for d in args.dirs], "omega_marks": marks, "off_resonance": OFF_RESONANCE, "band": P.BAND,
        "line_window": P.LINE_WINDOW, "sources": {k: {key: m.get(key) for key in POOL_META} for k, m in metas.items()}})
    chat = P.chat_at(tabs["spectrum"], {**marks, **OFF_RESONANCE})
    written = []

    def csv(df, name):
        df.write_csv(out / name)
        written.append(name)

    csv(chat.sort("source", "component", "reference", "phase", "offset", "label"), "chat_per_slip.csv")
    csv(P.mean_se(chat, ["component", "reference", "phase", "offset", "label"], ["C_hat", "selectivity"]),
        "chat_pooled.csv")
    lines = P.spectral_lines(tabs["spectrum"])
    csv(lines, "lines_per_slip.csv")
    csv(P.mean_se(lines, ["component", "reference", "bucket"],
                  ["omega_peak", "omega_line", "line_height", "line_inside"])
        .with_columns((pl.col(f"omega_{c}_mean") / math.pi).alias(f"omega_{c}_over_pi") for c in ("peak", "line")),
        "lines_pooled.csv")
    csv(P.pooled_fractions(tabs["angle_fractions"]), "angle_fractions_pooled.csv")
    per, over = P.pooled_rattlers(tabs["rattlers"])
    csv(per, "rattlers_per_slip.csv")
    csv(over, "rattlers_pooled.csv")
    if "orbits" in tabs:
        per, over = P.pooled_orbits(tabs["orbits"], omega_af)
        csv(per, "orbits_per_slip.csv")
        csv(over, "orbits_pooled.csv")
    figs = [save_figure(plots.plot_pooled_chat(chat, spectrum=tabs["spectrum"], marks=[*marks, *OFF_RESONANCE]),
                        out / "chat_pooled.png", dpi=110),
            save_figure(plots.plot_spectra(tabs["spectrum"], omega_marks=marks), out / "spectra_pooled.png",
                        dpi=110),
            save_figure(plots.plot_angles(tabs["angles"]), out / "angles_pooled.png", dpi=110)]
    n = tabs["spectrum"]["source"].n_unique()
    print(f"granfault: {n} slips pooled; {len(written)} tables and {len(figs)} figures in {out}")
    return 0
