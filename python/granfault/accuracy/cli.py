"""``granfault accuracy`` (work-precision tables and figures) and ``granfault stability``."""

from __future__ import annotations

import argparse
import time

from granfault.cli import rundir

__all__ = ["cmd_accuracy", "cmd_stability", "register_cli"]


def register_cli(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("accuracy", help="error against run time: work-precision tables and figures")
    a.add_argument("--out", required=True, help="output directory (new or empty)")
    a.add_argument("--quick", action="store_true", help="collisions and the elastic packing only (seconds)")
    a.add_argument("--threads", type=int, default=2)
    a.set_defaults(func=cmd_accuracy)
    s = sub.add_parser("stability", help="the stability matrix over stiff and extreme parameters")
    s.add_argument("--out", required=True, help="output directory (new or empty)")
    s.add_argument("--quick", action="store_true", help="one extreme per axis and two corners")
    s.add_argument("--until", type=float, default=10.0, help="driven time per cell (default 10)")
    s.set_defaults(func=cmd_stability)


def cmd_accuracy(args: argparse.Namespace) -> int:
    from granfault.accuracy import integrator as acc
    from granfault.accuracy.plots import plot_work_precision
    from granfault.figures import save_figure
    from granfault.tables import to_markdown, write_parquet

    out = rundir.create(args.out)
    t0 = time.perf_counter()
    coll = acc.collisions()
    write_parquet(coll, out / "collisions.parquet", kind="accuracy_collisions",
                  metadata={"restitution": 0.8, "kn": 2000.0, "phases": 16})
    drift = acc.elastic_drift()
    write_parquet(drift, out / "elastic_drift.parquet", kind="accuracy_elastic_drift", metadata={"t_end": 20.0})
    save_figure(plot_work_precision(coll, drift), out / "work_precision.png", dpi=110)
    report = ["# Error against run time", "", "![work-precision](work_precision.png)", "",
              "## Binary collisions (e = 0.8, 16 onset phases)", "", to_markdown(coll), "",
              "## Elastic frictionless packing (216 grains, 20 time units)", "", to_markdown(drift)]
    print(coll)
    print(drift)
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


def cmd_stability(args: argparse.Namespace) -> int:
    from granfault.accuracy import stability
    from granfault.tables import write_parquet

    out = rundir.create(args.out)
    table = stability.matrix(stability.cells(quick=args.quick), until=args.until)
    write_parquet(table, out / "stability.parquet", kind="stability_matrix",
                  metadata={"until": args.until, "base": stability.BASE.__dict__})
    text = stability.render(table)
    (out / "stability.md").write_text(text + "\n")
    print(text)
    bad = table.filter(~table["status"].is_in(["stable", "refused"])).height
    return 1 if bad else 0
