"""``granfault accuracy`` (work-precision tables and figures) and ``granfault stability``."""

from __future__ import annotations

import argparse
import time

from granfault.cli import rundir

__all__ = ["PHASES", "cmd_accuracy", "cmd_stability", "register_cli"]

#: Onset phases per collision in the report: enough to sample the band of contacts whose end
#: the onset scheme cannot judge (a few percent of the phases at t_c/dt = 10).
PHASES = 64


def register_cli(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("accuracy", help="error against run time: work-precision tables and figures")
    a.add_argument("--out", required=True, help="output directory (new or empty)")
    a.add_argument("--quick", action="store_true", help="collisions and the elastic packing only (seconds)")
    a.add_argument("--threads", type=int, default=2)
    a.set_defaults(func=cmd_accuracy)
    s = sub.add_parser("stability", help="the stability matrix over stiff and extreme parameters (~600 cells)")
    s.add_argument("--out", required=True, help="output directory (new or empty)")
    s.add_argument("--quick", action="store_true", help="a subset of 13 cells holding every status (seconds)")
    s.add_argument("--until", type=float, default=3.0, help="driven time per cell, finite and > 0 (default 3)")
    s.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    s.add_argument("--scheduler", default=None,
                   help="run on Dask: a scheduler address, or `local` for a LocalCluster of --workers workers")
    s.add_argument("--wall-limit", type=float, default=None,
                   help="wall-time bound of one cell in s (default 120); a cell past it is a defect")
    s.add_argument("--quiet", action="store_true", help="no progress line")
    s.set_defaults(func=cmd_stability)


def cmd_accuracy(args: argparse.Namespace) -> int:
    from granfault.accuracy import integrator as acc
    from granfault.accuracy.plots import plot_work_precision
    from granfault.figures import save_figure
    from granfault.tables import to_markdown, write_parquet

    out = rundir.create(args.out)
    t0 = time.perf_counter()
    coll = acc.collisions(phases=PHASES)
    write_parquet(coll, out / "collisions.parquet", kind="accuracy_collisions",
                  metadata={"restitution": 0.8, "kn": 2000.0, "phases": PHASES})
    coll_wall = acc.collisions(wall=True, phases=PHASES)
    write_parquet(coll_wall, out / "collisions_wall.parquet", kind="accuracy_collisions",
                  metadata={"restitution": 0.8, "kn": 2000.0, "phases": PHASES, "wall": True})
    elastic = acc.collisions(restitution=1.0, phases=PHASES)
    write_parquet(elastic, out / "collisions_elastic.parquet", kind="accuracy_collisions",
                  metadata={"restitution": 1.0, "kn": 2000.0, "phases": PHASES})
    hertz = acc.collisions(law="hertz", v0=0.1, schemes=("verlet",), phases=PHASES)
    write_parquet(hertz, out / "collisions_hertz.parquet", kind="accuracy_collisions",
                  metadata={"restitution": 0.8, "kn": 2000.0, "phases": PHASES, "law": "hertz", "v0": 0.1})
    drift = acc.elastic_drift()
    write_parquet(drift, out / "elastic_drift.parquet", kind="accuracy_elastic_drift", metadata={"t_end": 20.0})
    cost = acc.step_cost()
    write_parquet(cost, out / "step_cost.parquet", kind="accuracy_step_cost", metadata={"steps_per_contact": 10.0})
    save_figure(plot_work_precision(coll, drift, cost=cost), out / "work_precision.png", dpi=110)
    ratios = _ratios(acc, {"collision, e = 0.8": coll, "collision with a wall, e = 0.8": coll_wall,
                           "collision, e = 1": elastic}, drift, cost)
    report = ["# Error against run time", "", "![work-precision](work_precision.png)", "",
              "## Cost per step (elastic packing, schemes alternated, median of 7 blocks)", "", to_markdown(cost), "",
              "## Wall time of onset over Verlet at Verlet's error at t_c/dt = 10", "", to_markdown(ratios), "",
              f"## Binary collisions (e = 0.8, {PHASES} onset phases)", "", to_markdown(coll), "",
              f"## Grain-wall collisions (e = 0.8, {PHASES} onset phases)", "", to_markdown(coll_wall), "",
              f"## Elastic binary collisions (e = 1, {PHASES} onset phases)", "", to_markdown(elastic), "",
              "## Hertz–Mindlin collisions (Verlet; e = 0.8 at v0 = v_ref = 0.1)", "", to_markdown(hertz), "",
              "## Elastic frictionless packing (216 grains, 20 time units)", "", to_markdown(drift)]
    print(coll)
    print(drift)
    print(ratios)
    if not args.quick:
        obs = acc.fault_observables(threads=args.threads)
        write_parquet(obs, out / "fault_observables.parquet", kind="accuracy_fault", metadata={"until": 1500.0})
        print(obs)
        div = acc.divergence(threads=args.threads)
        rate = acc.lyapunov_rate(div)
        write_parquet(div, out / "divergence.parquet", kind="accuracy_divergence",
                      metadata={"nudge": 1e-12, "lyapunov_rate": rate})
        print(div.tail(5))
        print(f"growth rate of the separation: {rate:.3g} per time unit")
        report += ["", "## The fault's observables against the smallest dt", "", to_markdown(obs), "",
                   "## Two clones, one nudged by 1e-12 d", "",
                   f"Growth rate of the rms separation: {rate:.3g} per time unit.", "",
                   to_markdown(div.gather_every(max(1, div.height // 12)))]
    (out / "accuracy.md").write_text("\n".join(report) + "\n")
    print(f"granfault: accuracy tables in {out} ({time.perf_counter() - t0:.0f} s)")
    return 0


def _ratios(acc, collisions: dict, drift, cost):
    """The ratio of wall time at equal error (onset over Verlet, at Verlet's error at t_c/dt =
    10) per observable. The wall time of a point is its number of steps per unit time (1/dt)
    times the scheme's cost per step (``cost``, measured alternated): the same cost model for
    the collisions and the packing, free of the noise of single timings."""
    import polars as pl

    per_step = dict(zip(cost["scheme"].to_list(), cost["wall_per_step"].to_list()))
    wall = pl.col("scheme").replace_strict(per_step, return_dtype=pl.Float64) / pl.col("dt")
    rows = []
    tables = {**collisions, "elastic packing": drift}
    cols = {"elastic packing": ("max_error", "drift_per_time")}
    for name, t in tables.items():
        costed = t.with_columns(wall.alias("cost"), *[pl.col(c).abs() for c in ("tc_mean_error",) if c in t.columns])
        for col in cols.get(name, ("e_spread", "e_max_error", "tc_mean_error")):
            ratio, relation = acc.equal_error_ratio(costed, col, "cost")
            rows.append({"observable": f"{name}: {col}", "relation": relation, "ratio": ratio})
    return pl.DataFrame(rows)


def _check_stability_args(args: argparse.Namespace) -> None:
    """Refuse nonsense options before anything runs. The parser already refused non-finite or
    out-of-range numbers (:func:`granfault.cli.options.harden`); what is left is the matrix's own
    consistency (:func:`granfault.accuracy.stability.check_options`)."""
    from granfault.accuracy import stability

    stability.check_options(until=args.until, wall_limit=args.wall_limit or stability.WALL_LIMIT)


def cmd_stability(args: argparse.Namespace) -> int:
    import platform
    from dataclasses import asdict

    from granfault import guard
    from granfault.accuracy import stability
    from granfault.sweep import close_client, dask_client
    from granfault.tables import write_parquet

    _check_stability_args(args)
    out = rundir.create(args.out)
    wall_limit = args.wall_limit or stability.WALL_LIMIT
    client = None if args.scheduler is None else dask_client(args.scheduler, n_workers=args.workers)
    t0 = time.perf_counter()
    try:
        table = stability.matrix(stability.cells(quick=args.quick), until=args.until, wall_limit=wall_limit,
                                 workers=1 if client is not None else args.workers, client=client,
                                 progress=not args.quiet)
    finally:
        close_client(client)
    wall = time.perf_counter() - t0
    meta = {"until": args.until, "quick": bool(args.quick), "cells": table.height,
            "workers": args.workers, "backend": "dask" if client is not None else "local",
            "wall_seconds": round(wall, 1), "cpu_count": __import__("os").cpu_count(),
            "machine": platform.machine(), "energy_residual_limit": guard.ENERGY_RESIDUAL_LIMIT,
            "guard_check_every": guard.CHECK_EVERY, "cell_wall_limit": wall_limit}
    write_parquet(table, out / "stability.parquet", kind="stability_matrix",
                  metadata={**meta, "axes": stability.axis_values(), "baseline": stability.BASELINE,
                            "packing": {k: list(v) for k, v in stability.PACKING.items()},
                            "base": asdict(stability.BASE)})
    text = stability.page(table, meta={k: meta[k] for k in ("until", "workers", "backend", "wall_seconds",
                                                            "cpu_count")})
    (out / "stability.md").write_text(text)
    counts = stability.summary(table)["counts"]
    print("granfault: stability matrix of " + str(table.height) + " cells in " + f"{wall:.0f} s: "
          + ", ".join(f"{k} {v}" for k, v in counts.items()) + f"; table in {out}")
    bad = stability.defects(table)
    for row in bad.iter_rows(named=True):
        print(f"DEFECT {row['label']}: {row['reason']}")
    return 1 if bad.height else 0
