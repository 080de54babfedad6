#!/usr/bin/env python
"""Slip statistics across parameter sets (issue 26, review §2a–b): what moves the exponent and the bump.

Usage::

    python benches/statistics_series.py LABEL=DIR[,DIR...] [LABEL=DIR ...] --out OUTDIR [--bootstrap N]

Each LABEL names one parameter set and its run directories (several seeds are pooled). Nothing is
written into the run directories. Writes to OUTDIR:

- ``series.csv``: one row per set, its parameters from run.json (k_d, Lx, Ly, W, μ, k_n, dt), the
  run time covered, the particle-steps per second of its last leg where run.json records it, and
  the statistics of :func:`granfault.fault.statistics.slip_statistics` twice: with the KS choice
  of s_min (``ks_*``, min_tail 10) and on the fixed range 0.1–0.5 d (``fix_*``), so that the
  exponents of all sets are fitted on the same sizes (left empty with fewer than 10 sizes there);
- ``series.json``: the run.json (parameters, preparation, status, end time) of every run of
  every set, the metadata the CSVs cannot carry;
- ``collapse.csv``: per set, Lx·Ly/k_d and L/k_d and the bump's position with its error, and the
  ratio of the position to the default set's (label ``default``) beside the ratios the two
  hypotheses predict if the bump is proportional to the variable (the review: it is set by k_d
  relative to the system size);
- ``collapse.png``: the bump position against Lx·Ly/k_d and against L/k_d;
- ``<label>/statistics.png``: each set's distributions with their fits
  (:func:`granfault.fault.plots.plot_slip_statistics`, KS choice).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import polars as pl

from granfault.fault.plots import plot_slip_statistics
from granfault.fault.statistics import slip_statistics, tail_statistics
from granfault.fault.stats_cli import run_catalogue
from granfault.figures import figure_or_new, save_figure

#: Fixed fitted range of the microslip power law, d (the same for every set).
FIXED_RANGE = (0.1, 0.5)
#: Fewest sizes in FIXED_RANGE for a reported fixed-range exponent (fewer: its columns are empty).
MIN_FIXED_FIT = 10


def _params(d: Path) -> dict:
    info = json.loads((d / "run.json").read_text())
    p = info["params"]
    return {"k_drive": p["k_drive"], "lx": p["lx"], "ly": p["ly"], "width": p["width"], "mu": p["mu"],
            "kn": p["kn"], "dt": p["dt"], "t_end": info.get("time"), "status": info.get("status"),
            "n_spheres": sum(info["preparation"]["n_plate_spheres"]) + info["preparation"]["n_grains"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sets", nargs="+", metavar="LABEL=DIR[,DIR...]")
    ap.add_argument("--out", required=True)
    ap.add_argument("--bootstrap", type=int, default=500)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, runs = [], {}
    for item in args.sets:
        label, _, dirs = item.partition("=")
        paths = [Path(x) for x in dirs.split(",")]
        params = [_params(p) for p in paths]
        runs[label] = {str(p): json.loads((p / "run.json").read_text()) for p in paths}
        cats = [run_catalogue(p)[0] for p in paths]
        st = slip_statistics(cats, min_tail=10, n_bootstrap=args.bootstrap)
        (out / label).mkdir(exist_ok=True)
        save_figure(plot_slip_statistics(st), out / label / "statistics.png", bbox_inches="tight")
        ks = st.row(label)
        # the same microslips on the fixed range: only the size fit again (not the bump or the tails)
        micro = np.concatenate([c.filter(pl.col("complete") & (pl.col("size") > 0) & (pl.col("size") < st.large_size))
                                ["size"].to_numpy() for c in cats])
        fix = tail_statistics(micro, quantity="size", s_min=FIXED_RANGE[0], s_max=st.large_size, min_tail=5,
                              n_bootstrap=args.bootstrap).row()
        row = {"label": label, "runs": len(paths), **{k: v for k, v in params[0].items() if k != "t_end"},
               "t_covered": sum(p["t_end"] or 0.0 for p in params)}
        row |= {f"ks_{k}": v for k, v in ks.row(0, named=True).items() if k != "label"}
        row |= {f"fix_{k}": fix[k] for k in ("tau", "tau_err", "s_min", "s_max", "n_fit", "p_bootstrap",
                                                "lr_exp_R", "lr_exp_p", "lr_lognormal_R", "lr_lognormal_p")}
        if (row["fix_n_fit"] or 0) < MIN_FIXED_FIT:  # an exponent of a handful of sizes is no measurement
            row |= {k: None for k in row if k.startswith("fix_") and k not in ("fix_s_min", "fix_s_max", "fix_n_fit")}
        rows.append(row)
        print(f"{label}: {ks['n_events'][0]} slips ({ks['n_micro'][0]} micro) over t = {row['t_covered']:.0f}; "
              f"tau (0.1–0.5 d) = {row['fix_tau'] or float('nan'):.2f} ± {row['fix_tau_err'] or float('nan'):.2f} "
              f"({fix['n_fit']} slips); "
              f"bump {ks['bump_position'][0]:.2f} ± {ks['bump_position_err'][0]:.2f} d", flush=True)
    series = pl.DataFrame(rows)
    series.write_csv(out / "series.csv")
    (out / "series.json").write_text(json.dumps(runs, indent=2, sort_keys=True))
    col = series.select(
        "label", "k_drive", "lx", "ly", "ks_n_large", "ks_bump_position", "ks_bump_position_err",
        (pl.col("lx") * pl.col("ly") / pl.col("k_drive")).alias("area_over_kd"),
        (pl.col("lx") / pl.col("k_drive")).alias("length_over_kd"))
    if "default" in col["label"].to_list():
        ref = col.filter(pl.col("label") == "default").row(0, named=True)
        col = col.with_columns(
            (pl.col("ks_bump_position") / ref["ks_bump_position"]).alias("bump_ratio"),
            (pl.col("ks_bump_position_err") / ref["ks_bump_position"]).alias("bump_ratio_err"),
            (pl.col("area_over_kd") / ref["area_over_kd"]).alias("predicted_if_area_over_kd"),
            (pl.col("length_over_kd") / ref["length_over_kd"]).alias("predicted_if_length_over_kd"))
    col.write_csv(out / "collapse.csv")
    fig = figure_or_new(size=(9, 3.6))
    for ax, x, name in zip(fig.subplots(1, 2), ("area_over_kd", "length_over_kd"), ("Lx·Ly / k_d", "L / k_d")):
        for r in col.iter_rows(named=True):
            ax.errorbar(r[x], r["ks_bump_position"], yerr=r["ks_bump_position_err"], fmt="o", capsize=3)
            ax.annotate(r["label"], (r[x], r["ks_bump_position"]), fontsize=7, xytext=(4, 4),
                        textcoords="offset points")
        ax.set_xscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("bump position: median large-slip size [d]")
    fig.tight_layout()
    save_figure(fig, out / "collapse.png", dpi=110)


if __name__ == "__main__":
    main()
