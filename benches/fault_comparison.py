#!/usr/bin/env python
"""Two groups of fault runs compared seed by seed: Hooke against Hertz–Mindlin contacts (issue
28), Verlet against the onset scheme (issue 30), or any two settings.

Usage::

    python benches/fault_comparison.py --group A DIR [DIR ...] --group B DIR [DIR ...] --out OUTDIR
                                       [--until T] [--bootstrap N]

Each DIR is a run directory of ``granfault run fault`` (one seed); each ``--group`` gives a
label and its runs. ``--until T`` keeps only the slips that end by T (runs of different length
compared over the same time). Nothing is written into the run directories.
Every number is over the complete slips of each run's catalogue
(:func:`granfault.fault.stats_cli.run_catalogue`; the first event, the release of the
pre-stretch, and a slip open at the end are left out, as in
:func:`granfault.fault.statistics.slip_statistics`). Large slips are ≥ 0.5 d.

Writes to OUTDIR:

- ``seeds.csv``: one row per run: group, seed, k_n, dt, time covered, complete slips (micro and
  large), large slips per 10³ time units, and over its large slips the mean friction before
  (the peak static level) and after (the dynamic floor), the mean and median size, the mean
  stress drop, the mean interval between large slips, and the wall time per time unit;
- ``groups.csv``: per group, each of those quantities as the mean over seeds ± its standard error
  (n seeds), and the pooled bump (:func:`granfault.fault.statistics.large_slip_bump`, bootstrap
  error);
- ``tests.csv``: the second group against the first, per quantity: the difference of the seed means with its
  standard error (errors added in quadrature), Welch's t and p on the seed means, and the
  two-sample Kolmogorov–Smirnov p on the pooled large slips (for the per-slip quantities);
- ``runs.json``: every run's run.json;
- ``comparison.png``: friction before and after each large slip against its size, and the
  survival function of the large-slip sizes, for both laws.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import polars as pl
from scipy import stats

from granfault import System
from granfault.cli import rundir
from granfault.fault.statistics import large_slip_bump
from granfault.fault.stats_cli import run_catalogue
from granfault.figures import figure_or_new, save_figure

LARGE = 0.5
#: Per-slip quantities of the large slips (column of the catalogue → name in the tables).
PER_SLIP = {"friction_before": "friction_before", "friction_after": "friction_after", "size": "size",
            "stress_drop": "stress_drop"}


def _complete(cat: pl.DataFrame) -> pl.DataFrame:
    return cat.filter(pl.col("complete") & (pl.col("size") > 0))


def seed_row(group: str, path: Path, until: float | None) -> tuple[dict, pl.DataFrame, dict]:
    """One run's row of ``seeds.csv``, its complete slips (ending by ``until`` if given; tagged
    with group and seed), its run.json."""
    cat, _ = run_catalogue(path)
    _, info = rundir.read_run(path)
    done = _complete(cat)
    t_end = float(info["time"])
    if until is not None:
        if until > t_end + 1e-6:
            raise SystemExit(f"{path} ends at t = {t_end:g}, before --until {until:g}")
        done, t_end = done.filter(pl.col("t_end") <= until), until
    large = done.filter(pl.col("size") >= LARGE)
    starts = large["t_start"].to_numpy()
    p = info["params"]
    dt = p.get("dt") or System.from_bytes(rundir.open_checkpoint(path).state).dt  # the automatic dt: the state's
    row = {
        "group": group, "seed": int(p["seed"]), "kn": float(p["kn"]), "dt": float(dt),
        "scheme": p.get("scheme", "verlet"), "law": p.get("law", "hooke"),
        "t_end": t_end, "slips": done.height, "micro": done.height - large.height, "large": large.height,
        "large_per_1000": 1e3 * large.height / t_end,
        "friction_before": float(large["friction_before"].mean()),
        "friction_after": float(large["friction_after"].mean()),
        "size": float(large["size"].mean()), "size_median": float(large["size"].median()),
        "stress_drop": float(large["stress_drop"].mean()),
        "interval": float(np.diff(starts).mean()) if len(starts) > 1 else math.nan,
        # the whole run's wall time per time unit (NaN when cut by --until or resumed)
        "wall_per_time": (float(info.get("wall_seconds_last_leg", math.nan)) / t_end
                          if until is None else math.nan),
    }
    tag = [pl.lit(group).alias("group"), pl.lit(row["seed"]).alias("seed")]
    return row, done.with_columns(*tag), info


QUANTITIES = ("large_per_1000", "friction_before", "friction_after", "size", "size_median", "stress_drop",
              "interval", "wall_per_time")


def mean_se(x: np.ndarray) -> tuple[float, float]:
    """The mean of the finite values of ``x`` and its standard error (NaN with fewer than two)."""
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--group", nargs="+", action="append", required=True, metavar=("LABEL", "DIR"),
                    help="a label and its run directories; give exactly two groups")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--until", type=float, default=None, help="compare the slips that end by this time")
    ap.add_argument("--bootstrap", type=int, default=2000)
    a = ap.parse_args()
    if len(a.group) != 2 or any(len(g) < 2 for g in a.group):
        ap.error("give --group LABEL DIR [DIR ...] exactly twice")
    labels = [g[0] for g in a.group]
    rows, cats, infos = [], [], {}
    for label, *dirs in a.group:
        for d in map(Path, dirs):
            r, cat, info = seed_row(label, d, a.until)
            rows.append(r)
            cats.append(cat)
            infos[f"{label}/{d.name}"] = info
    seeds = pl.DataFrame(rows)
    slips = pl.concat(cats, how="vertical_relaxed")
    large = slips.filter(pl.col("size") >= LARGE)
    a.out.mkdir(parents=True, exist_ok=True)
    seeds.write_csv(a.out / "seeds.csv")
    (a.out / "runs.json").write_text(json.dumps(infos, indent=1, default=str))

    groups = []
    for label in labels:
        s = seeds.filter(pl.col("group") == label)
        row: dict = {"group": label, "seeds": s.height, "time": float(s["t_end"].sum()),
                     "large_slips": int(s["large"].sum()), "micro_slips": int(s["micro"].sum())}
        for q in QUANTITIES:
            row[q], row[q + "_se"] = mean_se(s[q].to_numpy())
        bump = large_slip_bump(slips.filter(pl.col("group") == label)["size"].to_numpy(), large_size=LARGE,
                               n_bootstrap=a.bootstrap)
        row["bump"], row["bump_err"] = bump.position, bump.position_err
        groups.append(row)
    pl.DataFrame(groups).write_csv(a.out / "groups.csv")

    tests = []
    first, second = (seeds.filter(pl.col("group") == label) for label in labels)
    for q in QUANTITIES:
        x, y = first[q].to_numpy(), second[q].to_numpy()
        (mx, ex), (my, ey) = mean_se(x), mean_se(y)
        t = stats.ttest_ind(y, x, equal_var=False, nan_policy="omit")
        row = {"quantity": q, labels[0]: mx, f"{labels[0]}_se": ex, labels[1]: my, f"{labels[1]}_se": ey,
               "difference": my - mx, "difference_se": math.hypot(ex, ey), "welch_t": float(t.statistic),
               "welch_p": float(t.pvalue), "ks_p_pooled_slips": math.nan}
        col = "size" if q == "size_median" else q
        if col in PER_SLIP:
            ks = stats.ks_2samp(large.filter(pl.col("group") == labels[1])[col].to_numpy(),
                                large.filter(pl.col("group") == labels[0])[col].to_numpy())
            row["ks_p_pooled_slips"] = float(ks.pvalue)
        tests.append(row)
    pl.DataFrame(tests).write_csv(a.out / "tests.csv")

    fig = figure_or_new(size=(13, 4))
    axes = fig.subplots(1, 3, gridspec_kw={"wspace": 0.32})
    for label, color in zip(labels, ("C0", "C3")):
        lg = large.filter(pl.col("group") == label)
        axes[0].scatter(lg["size"], lg["friction_before"], s=10, color=color, label=f"{label}: before")
        axes[1].scatter(lg["size"], lg["friction_after"], s=10, color=color, label=f"{label}: after")
        sz = np.sort(lg["size"].to_numpy())
        axes[2].step(sz, 1.0 - np.arange(len(sz)) / len(sz), where="post", color=color,
                     label=f"{label} ({len(sz)} large slips)")
    axes[0].set(xlabel="large-slip size [d]", ylabel="friction before the slip")
    axes[1].set(xlabel="large-slip size [d]", ylabel="friction after the slip")
    axes[2].set(xlabel="size s [d]", ylabel="fraction of large slips ≥ s", yscale="log")
    for ax in axes:
        ax.legend(fontsize=8)
    save_figure(fig, a.out / "comparison.png", bbox_inches="tight")
    with pl.Config(tbl_cols=-1, tbl_width_chars=250, float_precision=4):
        print(seeds)
        print(pl.DataFrame(groups))
        print(pl.DataFrame(tests))


if __name__ == "__main__":
    main()
