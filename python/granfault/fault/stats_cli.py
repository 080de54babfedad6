"""``granfault figure statistics DIR [DIR ...]``: slip statistics of run directories (review §2a–b).

Examples::

    granfault figure statistics runs/s1 runs/s2 --label "seed 1" --label "seed 2" --pool --out stats
    granfault figure statistics runs/s1 --min-tail 10 --bootstrap 2000 --out stats
    granfault figure statistics runs/kd3 runs/kd1 --s-min 0.1 --out stats   # one fitted range for all

For every ``DIR`` (and, with ``--pool``, for all of them pooled: events concatenated, inter-event
times within each directory, :func:`~granfault.fault.statistics.slip_statistics`) the command
writes into ``OUTDIR/<label>/``:

- ``summary.csv``: one row, :meth:`~granfault.fault.statistics.SlipStatistics.row` (counts, the
  microslip power law with its error, range, bootstrap p and likelihood-ratio tests, the bump);
- ``tails.csv``: one row per quantity (size, waiting_time, waiting_time_large, stress_drop),
  :meth:`~granfault.fault.statistics.SlipStatistics.tails_table`;
- ``statistics.png``: :func:`~granfault.fault.plots.plot_slip_statistics`;

and ``OUTDIR/summary.csv`` and ``OUTDIR/tails.csv`` with the rows of every group, in the order of
the directories, the pool last. ``<label>`` is the group's label with every run of characters
other than letters, digits, ``.``, ``_`` and ``-`` replaced by ``-`` (the pool: ``pooled``).

The catalogue of a directory (:func:`run_catalogue`) is the one a run writes: for a format-2
directory the slips settled in its checkpoints (:func:`~granfault.cli.rundir.read_slips`)
followed by those of the carry-over rows (the last one possibly open, ``complete`` False);
for a format-1 directory (``state.gfs`` + ``timeseries.parquet``) the slips detected from its
time series. Both use the default criterion (:func:`~granfault.fault.slips.slip_criterion`) at
the run's drive velocity. Nothing is written into the run directories.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import polars as pl

from granfault import checks
from granfault.cli.options import say
from granfault.errors import InvalidParameterError

__all__ = ["POOL_LABEL", "cmd_figure_statistics", "register", "run_catalogue"]

#: Label (and sub-directory) of the pooled group.
POOL_LABEL = "pooled"


def register(figs: argparse._SubParsersAction) -> None:
    """Add ``statistics`` to the ``granfault figure`` sub-commands ``figs``."""
    from granfault.checks import count_option
    from granfault.fault.gutenberg import DEFAULT_MIN_TAIL
    from granfault.fault.statistics import DEFAULT_N_BOOTSTRAP

    p = figs.add_parser("statistics", help="slip statistics of run directories: sizes with the power-law fit "
                                           "and the bump, inter-event times, stress drops (tables and figure)")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run directories written by `granfault run fault`")
    p.add_argument("--label", action="append", default=None, metavar="NAME",
                   help="name of a DIR's rows and sub-directory, once per DIR in order (default: the "
                        "directory's name)")
    p.add_argument("--pool", action="store_true",
                   help=f"also analyse all DIRs pooled (needs two or more; written as `{POOL_LABEL}`)")
    p.add_argument("--min-tail", type=count_option("--min-tail", ge=2), default=DEFAULT_MIN_TAIL, metavar="N",
                   help=f"fewest values the KS choice of s_min may leave in a fitted tail (>= 2, default "
                        f"{DEFAULT_MIN_TAIL}); fewer values than N give no fit and a note")
    p.add_argument("--s-min", type=float, default=None, metavar="D",
                   help="lower cutoff of the size fit, d, the same for every group (default: the KS choice per "
                        "group); a fixed range compares exponents across parameter sets")
    p.add_argument("--bootstrap", type=count_option("--bootstrap", ge=0), default=DEFAULT_N_BOOTSTRAP, metavar="N",
                   help=f"bootstrap samples of the goodness-of-fit p and of the bump errors (0 skips them, "
                        f"default {DEFAULT_N_BOOTSTRAP})")
    p.add_argument("--out", required=True, metavar="OUTDIR", help="output directory (created)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_figure_statistics)


def run_catalogue(path: str | Path) -> tuple[pl.DataFrame, str]:
    """The slip catalogue of run directory ``path`` and how it was obtained (module docstring).

    Raises :class:`InvalidParameterError` when ``path`` is no run directory and
    :class:`~granfault.errors.RunDirectoryError` when it is damaged.
    """
    from granfault.cli import rundir
    from granfault.fault.slips import (
        DEFAULT_DRIVE_VELOCITY,
        detect_slips,
        empty_catalogue,
        settled_slips,
        slip_criterion,
    )

    p, info = rundir.read_run(path)
    v_drive = (info.get("params") or {}).get("v_drive") or DEFAULT_DRIVE_VELOCITY
    crit = slip_criterion(drive_velocity=float(v_drive))
    if (p / rundir.MANIFEST).is_file():
        rd = rundir.RunDir(p)
        series = rundir.open_checkpoint(p, from_row=rd.carry_from).series
        rest = (settled_slips(series, crit, first_event=rd.events, final=True)[0] if series is not None
                else empty_catalogue())
        settled = rundir.read_slips(p)
        return pl.concat([settled, rest]), (f"format 2: {settled.height} settled slips + {rest.height} from the "
                                            f"rows after the last settled one")
    cat = detect_slips(rundir.read_timeseries(p), **crit.as_dict())
    return cat, "format 1: detected from timeseries.parquet"


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", label).strip("-") or "group"


def _labels(args: argparse.Namespace) -> list[str]:
    dirs = [Path(d) for d in args.dirs]
    resolved = [d.resolve() for d in dirs]
    for i, d in enumerate(resolved):
        if d in resolved[:i]:
            raise InvalidParameterError(f"invalid parameter `DIR`: {dirs[i]} is given twice; pooling would count "
                                        f"its slips twice")
    if args.label is None:
        labels = [d.name or str(d) for d in resolved]
    elif len(args.label) != len(dirs):
        raise InvalidParameterError(f"invalid parameter `--label`: {len(args.label)} label(s) for {len(dirs)} "
                                    f"director{'y' if len(dirs) == 1 else 'ies'}; give one --label per DIR, in order")
    else:
        labels = list(args.label)
    if args.pool and len(dirs) < 2:
        raise InvalidParameterError("invalid parameter `--pool`: it needs two or more DIRs (one directory pooled "
                                    "is the directory itself)")
    names = labels + ([POOL_LABEL] if args.pool else [])
    slugs = [_slug(n) for n in names]
    for i, s in enumerate(slugs):
        if s in slugs[:i]:
            j = slugs.index(s)
            raise InvalidParameterError(
                f"invalid parameter `--label`: {names[j]!r} and {names[i]!r} would share the output directory "
                f"{s!r}; give distinct labels" + (f" (and none called {POOL_LABEL!r} with --pool)"
                                                  if POOL_LABEL in (slugs[i], slugs[j]) and args.pool else ""))
    return labels


def cmd_figure_statistics(args: argparse.Namespace) -> int:
    """Write the tables and figures of the module docstring; returns 0."""
    from granfault.cli import rundir
    from granfault.fault.plots import plot_slip_statistics
    from granfault.fault.statistics import slip_statistics
    from granfault.figures import save_figure

    min_tail = checks.integer("--min-tail", args.min_tail, ge=2)
    n_bootstrap = checks.integer("--bootstrap", args.bootstrap, ge=0)
    s_min = None if args.s_min is None else checks.number("--s-min", args.s_min, gt=0)
    labels = _labels(args)
    for d in args.dirs:  # every DIR is a run directory, before anything is written
        rundir.read_run(d)
    out = checks.writable_dir(args.out, "--out")
    cats: dict[str, pl.DataFrame] = {}
    for label, d in zip(labels, args.dirs):
        cats[label], how = run_catalogue(d)
        say(args, f"granfault: {d}: {cats[label].height} slips ({how})")
    groups: dict[str, list[pl.DataFrame]] = {label: [cat] for label, cat in cats.items()}
    if args.pool:
        groups[POOL_LABEL] = list(cats.values())
    summaries, tails = [], []
    for label, group in groups.items():
        st = slip_statistics(group, s_min=s_min, min_tail=min_tail, n_bootstrap=n_bootstrap)
        sub = out / _slug(label)
        sub.mkdir(parents=True, exist_ok=True)
        row, tail = st.row(label), st.tails_table(label)
        row.write_csv(sub / "summary.csv")
        tail.write_csv(sub / "tails.csv")
        save_figure(plot_slip_statistics(st), sub / "statistics.png", bbox_inches="tight")
        summaries.append(row)
        tails.append(tail)
        fit = st.sizes.fit
        size = (f"tau = {fit.tau:.2f} ± {fit.tau_err:.2f} on [{fit.s_min:.3g}, {fit.s_max:.3g}] ({fit.n_tail} slips)"
                if fit is not None else f"no size fit ({st.sizes.note})")
        say(args, f"granfault: {label}: {st.n_events} complete slips, {st.bump.n_large} large; {size}; wrote {sub}")
    pl.concat(summaries, how="vertical").write_csv(out / "summary.csv")
    pl.concat(tails, how="vertical").write_csv(out / "tails.csv")
    say(args, f"granfault: wrote {out / 'summary.csv'} and {out / 'tails.csv'}")
    return 0
