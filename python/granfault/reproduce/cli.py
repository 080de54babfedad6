"""``granfault reproduce``: the review's figures and verdicts from one command."""

from __future__ import annotations

import argparse

__all__ = ["cmd_reproduce", "register_cli"]


def register_cli(sub: argparse._SubParsersAction) -> None:
    from granfault.checks import count_option
    from granfault.reproduce.plan import LEVELS, STUDY_MODULES

    names = [m.rsplit(".", 1)[1] for m in STUDY_MODULES]
    p = sub.add_parser("reproduce", help="every study of the review at one level: figures, tables and a report "
                                         "with a verdict per claim (resumable)")
    p.add_argument("--out", required=True, help="reproduction directory (finished tasks in it are reused)")
    p.add_argument("--level", choices=LEVELS, default="quick",
                   help="quick (default: minutes on 2 cores), standard (docs/results: hours) or full")
    p.add_argument("--only", nargs="+", choices=names, metavar="STUDY",
                   help=f"run only these studies (and the tasks they need): {', '.join(names)}")
    p.add_argument("--workers", type=count_option("--workers"), default=2,
                   help="local worker processes, one task and one engine thread each (default 2)")
    p.add_argument("--client", default=None, metavar="ADDRESS",
                   help="run the tasks on Dask: a scheduler address, or `local` for a LocalCluster of --workers")
    p.add_argument("--publish", default=None, metavar="DOCS",
                   help="also write the report as results pages into DOCS (docs/results: index.md and one page "
                        "per study, figures copied beside them)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=cmd_reproduce)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from granfault.reproduce import reproduce
    from granfault.sweep import close_client, dask_client

    client = dask_client(args.client, n_workers=args.workers) if args.client else None
    try:
        report = reproduce(args.out, level=args.level, only=args.only, workers=1 if client else args.workers,
                           client=client, progress=not args.quiet, publish=args.publish)
    finally:
        close_client(client)
    counts: dict[str, int] = {}
    for v in report.verdicts.values():
        counts[v.verdict] = counts.get(v.verdict, 0) + 1
    print(f"granfault: report in {args.out}/report.md and report.html: "
          + ", ".join(f"{n} {k}" for k, n in counts.items()))
    return 0
