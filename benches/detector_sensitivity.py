#!/usr/bin/env python
"""How much of a slip catalogue is the detector's: the slip criterion varied on stored runs.

Usage::

    python benches/detector_sensitivity.py DIR [DIR ...] --out OUTDIR

Reads each run directory (format 1 or 2, read-only: nothing is written into it) and writes to
OUTDIR:

- ``stick_vx.csv``: per run, the default catalogue's counts, the time per microslip and the
  recurrence of the large slips (mean, sd, CV of the intervals between their starts), the
  median stress drop of the large slips, the slips holding several episodes of plate_vx > V
  (separated by more than 2 time units), and
  ``plate_vx / V`` in the stick phases (the samples farther than 5 time units
  from every slip of the default criterion): percentiles, the fractions above and below
  ±0.1–1 V, and the test for motion between the samples: the largest mean velocity
  (x[i+1] - x[i]) / (t[i+1] - t[i]) outside the slips, and how many such intervals exceed V
  (an interval whose mean velocity exceeds V is one where the spring stress dropped).
- ``detector_sensitivity.csv``: one row per run and criterion (``CRITERIA``): complete events,
  large/micro, how many below 0.1, 0.03 and 0.01 d, the smallest size, the microslips whose
  net stress drop is positive and those whose stress decreases at any moment inside them, the
  events the same criterion finds in the mirrored series (-plate_vx, -plate_x: what symmetric
  noise alone would give), the complete events that overlap no default event (``new_*``: how
  many, how many with a stress decrease inside, their sizes, durations and peak velocities),
  and the microslip power law (min_tail 10, KS s_min, s_max 0.5).
- ``microslips.csv``: the microslips of the default criterion with the displacement while
  plate_vx > V (``core_size``) and the largest stress drop inside the event expressed as plate
  advance beyond the drive (``advance``, d: the drop times Lx Ly / k_d).
- ``detector_sensitivity.png``: the stick-phase histogram of plate_vx / V (positive and
  mirrored negative side), the size distributions under four criteria, and size against
  advance for the default microslips.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import polars as pl

from granfault.cli import rundir
from granfault.fault.gutenberg import size_distribution
from granfault.fault.slips import DEFAULT_DRIVE_VELOCITY, detect_slips
from granfault.fault.statistics import tail_statistics

#: Criteria, in units of the drive velocity V: (name, v_on / V, v_off / V, merge_gap).
CRITERIA = [
    ("default (v_on V, v_off V/2, gap 2)", 1.0, 0.5, 2.0),
    ("gap 0.5", 1.0, 0.5, 0.5),
    ("gap 0", 1.0, 0.5, 0.0),
    ("v_on V/2, v_off V/4", 0.5, 0.25, 2.0),
    ("v_on V/2, v_off V/2", 0.5, 0.5, 2.0),
    ("v_on 0.3V, v_off 0.15V", 0.3, 0.15, 2.0),
    ("v_on 0.3V, v_off 0.15V, gap 0.5", 0.3, 0.15, 0.5),
    ("v_off V (no hysteresis), gap 2", 1.0, 1.0, 2.0),
    ("v_off V (no hysteresis), gap 0", 1.0, 1.0, 0.0),
]
#: The criteria drawn in the size panel.
DRAWN = [0, 3, 5, 8]
COLUMNS = ["t", "plate_x", "plate_vx", "shear_stress", "friction"]
MARGIN = 5.0
MIN_TAIL = 10


def _inside(t: np.ndarray, cat: pl.DataFrame, margin: float) -> np.ndarray:
    """Samples within ``margin`` of an event of ``cat``."""
    mask = np.zeros(len(t), dtype=bool)
    for a, b in zip(cat["t_start"].to_numpy(), cat["t_end"].to_numpy()):
        mask[np.searchsorted(t, a - margin):np.searchsorted(t, b + margin, side="right")] = True
    return mask


def _largest_drop(sigma: np.ndarray) -> float:
    """max over i <= j of sigma[i] - sigma[j]."""
    return float(np.max(np.maximum.accumulate(sigma) - sigma))


def _event_measures(ts: dict[str, np.ndarray], cat: pl.DataFrame, v: float, scale: float) -> pl.DataFrame:
    t, x, vx, sig = ts["t"], ts["plate_x"], ts["plate_vx"], ts["shear_stress"]
    core, advance = [], []
    for a, b in zip(cat["t_start"].to_numpy(), cat["t_end"].to_numpy()):
        i, j = np.searchsorted(t, a), np.searchsorted(t, b)
        fast = np.flatnonzero(vx[i:j + 1] > v) + i
        core.append(float(x[min(fast[-1] + 1, len(x) - 1)] - x[max(fast[0] - 1, 0)]) if len(fast) else 0.0)
        advance.append(_largest_drop(sig[i:j + 1]) * scale)
    return cat.with_columns(pl.Series("core_size", core), pl.Series("advance", advance))


def analyse(path: Path, label: str) -> tuple[dict, list[dict], pl.DataFrame, dict]:
    _, info = rundir.read_run(path)
    params = info.get("params") or {}
    v = float(params.get("v_drive") or DEFAULT_DRIVE_VELOCITY)
    scale = float(params.get("lx", 10.0)) * float(params.get("ly", 10.0)) / float(params.get("k_drive", 1.0))
    series = rundir.read_timeseries(path).select(COLUMNS)
    ts = {c: series[c].to_numpy() for c in COLUMNS}
    t, x, vx = ts["t"], ts["plate_x"], ts["plate_vx"]
    mirror = series.with_columns(-pl.col("plate_vx"), -pl.col("plate_x"))

    # stick phases
    default = detect_slips(series, drive_velocity=v)
    stick = ~_inside(t, default, MARGIN)
    s = vx[stick] / v
    inside0 = _inside(t, default, 0.0)
    between = ~inside0[:-1] & ~inside0[1:]
    mean_v = np.diff(x) / np.diff(t)
    pct = [0.1, 1, 5, 50, 95, 99, 99.9, 99.99]
    stick_row = {"run": label, "samples": len(t), "stick_samples": int(stick.sum()),
                 "stick_fraction": float(stick.mean()), "mean": float(s.mean()), "std": float(s.std())}
    stick_row |= {f"p{p:g}": float(np.percentile(s, p)) for p in pct}
    for thr in (0.1, 0.3, 0.5, 1.0):
        stick_row[f"frac_above_{thr:g}V"] = float(np.mean(s > thr))
        stick_row[f"frac_below_-{thr:g}V"] = float(np.mean(s < -thr))
    stick_row["max_interval_mean_v_outside_slips"] = float(mean_v[between].max() / v)
    stick_row["intervals_mean_v_above_V_outside_slips"] = int(np.sum(mean_v[between] > v))
    done0 = default.filter(pl.col("complete"))
    large = done0.filter(pl.col("size") >= 0.5).sort("t_start")["t_start"].to_numpy()
    recurrence = np.diff(large)
    n_micro = done0.height - len(large)
    episodes = []  # runs of plate_vx > V separated by >= 2 time units, inside each default slip
    for a, b in zip(done0["t_start"].to_numpy(), done0["t_end"].to_numpy()):
        i, j = np.searchsorted(t, a), np.searchsorted(t, b)
        fast = t[i:j + 1][vx[i:j + 1] > v]
        episodes.append(1 + int(np.sum(np.diff(fast) > 2.0)) if len(fast) else 0)
    several = np.array(episodes) > 1
    is_large = done0["size"].to_numpy() >= 0.5
    stick_row |= {"slips_with_several_episodes": int(several.sum()),
                  "large_with_several_episodes": int(np.sum(several & is_large)),
                  "large_stress_drop_median": float(np.median(done0["stress_drop"].to_numpy()[is_large]))}
    stick_row |= {"t_end": float(t[-1]), "n_complete": done0.height, "n_micro": n_micro, "n_large": len(large),
                  "time_per_microslip": float(t[-1] / n_micro) if n_micro else None,
                  "large_recurrence_mean": float(recurrence.mean()),
                  "large_recurrence_sd": float(recurrence.std(ddof=1)),
                  "large_recurrence_cv": float(recurrence.std(ddof=1) / recurrence.mean())}

    rows, sizes = [], {}
    for k, (name, on, off, gap) in enumerate(CRITERIA):
        kw = {"drive_velocity": v, "v_on": on * v, "v_off": off * v, "merge_gap": gap}
        cat = detect_slips(series, **kw)
        done = cat.filter(pl.col("complete"))
        size = done["size"].to_numpy()
        micro = done.filter(pl.col("size") < 0.5)
        measured = _event_measures(ts, micro, v, scale)
        a0, b0 = default["t_start"].to_numpy(), default["t_end"].to_numpy()
        apart = [not np.any((a0 <= e) & (b0 >= b)) for b, e in zip(done["t_start"], done["t_end"])]
        new = done.filter(pl.Series(apart, dtype=pl.Boolean))
        new = _event_measures(ts, new, v, scale)
        st = tail_statistics(micro["size"].to_numpy(), quantity="size", s_max=0.5, min_tail=MIN_TAIL, n_bootstrap=0) \
            if micro.height else None
        fit = st.fit if st is not None else None
        rows.append({"run": label, "criterion": name, "v_on_over_V": on, "v_off_over_V": off, "merge_gap": gap,
                     "n_complete": done.height, "n_large": int(np.sum(size >= 0.5)), "n_micro": micro.height,
                     "n_below_0.1": int(np.sum(size < 0.1)), "n_below_0.03": int(np.sum(size < 0.03)),
                     "n_below_0.01": int(np.sum(size < 0.01)), "min_size": float(size.min()) if len(size) else None,
                     "micro_net_drop_positive": int(np.sum(micro["stress_drop"].to_numpy() > 0)),
                     "micro_with_any_drop": int(np.sum(measured["advance"].to_numpy() > 0)),
                     "mirrored_events": detect_slips(mirror, **kw).height,
                     "n_new": new.height, "new_with_any_drop": int(np.sum(new["advance"].to_numpy() > 0)),
                     "new_size_min": new["size"].min(), "new_size_max": new["size"].max(),
                     "new_duration_min": new["duration"].min(), "new_duration_max": new["duration"].max(),
                     "new_peak_min_over_V": None if new.is_empty() else float(new["peak_velocity"].min()) / v,
                     "new_peak_max_over_V": None if new.is_empty() else float(new["peak_velocity"].max()) / v,
                     "tau": None if fit is None else fit.tau, "tau_err": None if fit is None else fit.tau_err,
                     "s_min": None if fit is None else fit.s_min, "n_fit": None if fit is None else fit.n_tail})
        if k in DRAWN:
            sizes[name] = size[size > 0]
    micro0 = _event_measures(ts, default.filter(pl.col("complete") & (pl.col("size") < 0.5)), v, scale)
    micro0 = micro0.select("t_start", "duration", "size", "core_size", "advance", "stress_drop",
                           "peak_velocity").with_columns(pl.lit(label).alias("run"))
    hist = {"positive": s[s > 0], "negative (mirrored)": -s[s < 0]}
    return stick_row, rows, micro0, {"sizes": sizes, "hist": hist}


def figure(drawn: dict[str, dict], micro: pl.DataFrame, path: Path) -> None:
    from granfault.figures import figure_or_new, save_figure

    fig = figure_or_new(size=(15, 4.4))
    ax_h, ax_s, ax_m = fig.subplots(1, 3)
    edges = np.logspace(-3, 0.2, 33)
    for (label, d), ls in zip(drawn.items(), ("-", "--", ":")):
        for (side, vals), color in zip(d["hist"].items(), ("tab:red", "tab:blue")):
            h, _ = np.histogram(vals, bins=edges)
            ax_h.step(edges[1:], np.where(h > 0, h, np.nan), where="pre", color=color, ls=ls, label=f"{label}: {side}")
    ax_h.set(xscale="log", yscale="log", xlabel=r"$|v_x| / V$ in stick phases", ylabel="samples per bin",
             title="plate velocity between slips (0.1 sampling)")
    ax_h.axvline(1.0, color="k", lw=0.8)
    ax_h.legend(frameon=False, fontsize="x-small")
    first = next(iter(drawn.values()))["sizes"]
    for name in first:
        allsizes = np.concatenate([d["sizes"][name] for d in drawn.values()])
        dist = size_distribution(allsizes).filter(pl.col("density") > 0)
        ax_s.plot(dist["s_centre"], dist["density"], marker="o", ms=3, label=name)
    ax_s.axvline(0.1, color="gray", ls=":", lw=0.8)
    ax_s.axvline(0.5, color="gray", ls="--", lw=0.8)
    ax_s.set(xscale="log", yscale="log", xlabel=r"slip size $\Delta x$ [d]", ylabel=r"$P(\Delta x)$ [$d^{-1}$]",
             title="all runs pooled, by criterion")
    ax_s.legend(frameon=False, fontsize="x-small")
    for run, mk in zip(micro["run"].unique(maintain_order=True).to_list(), "os^v"):
        m = micro.filter(pl.col("run") == run)
        ax_m.scatter(m["size"], np.maximum(m["advance"].to_numpy(), 1e-4), marker=mk, s=18, label=run)
    ax_m.plot([1e-4, 0.5], [1e-4, 0.5], color="k", lw=0.8)
    ax_m.axhline(0.1, color="gray", ls=":", lw=0.8)
    ax_m.set(xscale="log", yscale="log", xlabel=r"size $\Delta x$ (default criterion) [d]",
             ylabel="advance beyond the drive [d] (0 at 1e-4)",
             title="default microslips")
    ax_m.legend(frameon=False, fontsize="x-small")
    fig.set_layout_engine("constrained")
    save_figure(fig, path, bbox_inches="tight")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dirs", nargs="+", metavar="DIR")
    parser.add_argument("--label", action="append", default=None, help="one per DIR (default: its name)")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    labels = args.label or [Path(d).resolve().name for d in args.dirs]
    if len(labels) != len(args.dirs):
        parser.error("give one --label per DIR")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sticks, rows, micros, drawn = [], [], [], {}
    for d, label in zip(args.dirs, labels):
        stick, crit_rows, micro, draw = analyse(Path(d), label)
        sticks.append(stick)
        rows += crit_rows
        micros.append(micro)
        drawn[label] = draw
        print(f"{label}: {stick['stick_samples']} stick samples; default catalogue {crit_rows[0]['n_complete']} "
              f"complete slips, {crit_rows[0]['n_micro']} micro", flush=True)
    pl.DataFrame(sticks).write_csv(out / "stick_vx.csv")
    pl.DataFrame(rows).write_csv(out / "detector_sensitivity.csv")
    micro_all = pl.concat(micros)
    micro_all.write_csv(out / "microslips.csv")
    figure(drawn, micro_all, out / "detector_sensitivity.png")
    print(f"wrote {out}/stick_vx.csv, detector_sensitivity.csv, microslips.csv and detector_sensitivity.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
