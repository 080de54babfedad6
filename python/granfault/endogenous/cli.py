"""``granfault endogenous run|figure``: V = 0 replicas before a slip (review Figs. 10–12).

    granfault endogenous run DIR --slip K --out OUT     tables (Parquet with metadata) + figures
    granfault endogenous figure OUT [--only NAME]       figures again from OUT's tables
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from granfault.cli.options import float_list

__all__ = ["FIGURES", "TABLES", "cmd_figure", "cmd_run", "draw", "register_cli"]

#: Tables written by ``run`` and the figures drawn from each.
TABLES = ("correlation", "spectrum", "angles", "rattlers", "trajectories", "orbits")
FIGURES = ("spectrum", "angles", "trajectories", "orbits")


def register_cli(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("endogenous", help="velocity correlations, spectra, P(θ), trajectories of V = 0 replicas")
    kinds = e.add_subparsers(dest="endogenous", required=True, metavar="ACTION")
    r = kinds.add_parser("run", help="replicas before a slip: tables and figures")
    r.add_argument("dir", help="fault run directory (granfault run fault)")
    r.add_argument("--slip", type=int, required=True, help="slip index in the catalogue")
    r.add_argument("--leads", default="1,2,3,4,5,6,8,10,12,14,17,20,25,30,40",
                   help="t_s − t of the unperturbed replicas, comma separated")
    r.add_argument("--perturbed-leads", default="20,5", help="leads of the P+ replicas for P(θ) (default 20,5)")
    r.add_argument("--trajectory-leads", default="30,20,5",
                   help="leads at which grain positions are recorded (default 30,20,5; '' for none)")
    r.add_argument("--omega-p", type=float, default=None, help="ω of P+ (default Eq. 4.1 of the run)")
    r.add_argument("--alpha-p", type=float, default=0.05, help="α of P+ (default 0.05)")
    r.add_argument("--window", type=float, default=40.0, help="sampled time per replica (default 40)")
    r.add_argument("--sample-every", type=int, default=4, help="steps between samples (default 4)")
    r.add_argument("--threads", type=int, default=1)
    r.add_argument("--out", required=True, help="output directory (new or empty)")
    r.set_defaults(func=cmd_run)
    f = kinds.add_parser("figure", help="figures from the tables of `endogenous run`")
    f.add_argument("out", help="directory written by `granfault endogenous run`")
    f.add_argument("--only", choices=FIGURES, default=None, help="draw one figure group")
    f.set_defaults(func=cmd_figure)


def cmd_run(args: argparse.Namespace) -> int:
    from granfault.cli import rundir
    from granfault.endogenous import protocol as endogenous
    from granfault.endogenous import rattlers
    from granfault.replicas.response import omega_af_eq41
    from granfault.tables import write_parquet

    leads = float_list(args.leads, "--leads", gt=0)
    perturbed = float_list(args.perturbed_leads, "--perturbed-leads", gt=0)
    traj = float_list(args.trajectory_leads, "--trajectory-leads", gt=0)
    _, info = rundir.read_run(args.dir)
    out = rundir.create(args.out)
    t0 = time.perf_counter()
    res = endogenous.endogenous_scan(args.dir, slip=args.slip, leads=leads, perturbed_leads=perturbed,
                                     trajectory_leads=traj, omega_p=args.omega_p, alpha_p=args.alpha_p,
                                     window=args.window, sample_every=args.sample_every, threads=args.threads)
    p = info["params"]
    meta = {"run": str(args.dir), "params": p, "seed": p["seed"], "slip": res["slip"], "leads": leads,
            "perturbed_leads": perturbed, "trajectory_leads": traj, "window": args.window,
            "sample_every": args.sample_every, "omega_af_measured": res["omega_af"],
            "omega_af_eq41": omega_af_eq41(width=p["width"], kn=p["kn"]), "omega_p": res["omega_p"],
            "alpha_p": res["alpha_p"], "angle_window": endogenous.ANGLE_WINDOW,
            "rattlers": {"min_contacts": rattlers.MIN_CONTACTS, "min_mean_contacts": rattlers.MIN_MEAN_CONTACTS,
                         "force_fraction": rattlers.FORCE_FRACTION,
                         "min_held_fraction": rattlers.MIN_HELD_FRACTION},
            "wall_seconds": time.perf_counter() - t0}
    for name in TABLES:
        if name in res:
            write_parquet(res[name], out / f"{name}.parquet", kind=f"endogenous_{name}", metadata=meta)
    draw(out)
    rat = res["rattlers"].filter(res["rattlers"]["perturbation"] == "none")
    peaks = ", ".join(f"{k} {v / math.pi:.2f}π" for k, v in res["omega_af"].items())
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
