"""Figures and tables of the vibration page (docs/results/vibration.md) from its scans.

Run after the scans listed on that page:  python benches/vibration_figures.py [SCANS_DIR]
SCANS_DIR (default docs/results/vibration) holds the bed scans review/, mixed/, vane/,
stiff-2e4/, stiff-2e5/, stiff-2e6/ and the vibrated-fault scans vibrated_fault/eta<η>-s<seed>/. Writes:

* per bed scan: ``granfault bed figure`` output beside its table;
* combined/: Fig. 6, its inset and the transitions of every cross scan together;
* stiffness/: per k_n and e = e_g = e_b, f2 with its seed error, t_c, f2·t_c, and the fits
  f2/f1 = a + b/(1 − e²) and f2/f1 = b/(1 − e²) (no intercept) per k_n (stiffness.csv,
  fits.csv, f2_tc.png; sources.json: the run.json of every scan they come from);
* vibrated_fault/: μ(f) for every η (mu_damping.png, mu_damping.csv: seed means;
  mu_damping.json: the scans' run.json).
"""

import json
import sys
from pathlib import Path

import numpy as np
import polars as pl

from granfault.cli import main
from granfault.contact import contact_time
from granfault.figures import axes_or_new, save_figure
from granfault.tables import read_parquet, write_parquet
from granfault.vibration.plots import bed_figures, plot_f2_stiffness, plot_mu_damping
from granfault.vibration.scan import transitions_table
from granfault.vibration.theory import dissipation_factor, fit_f2_dissipation

R = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "docs/results/vibration"
CROSS = ("review", "mixed", "stiff-2e4", "stiff-2e5", "stiff-2e6")


def load(name: str) -> pl.DataFrame:
    return read_parquet(R / name / "scan.parquet")[0]


def write_sources(path: Path, dirs: list[Path]) -> None:
    """The run metadata of the scans a CSV was made from (their run.json), beside it."""
    runs = {str(d.relative_to(R)): json.loads((d / "run.json").read_text()) for d in dirs}
    path.write_text(json.dumps({"made_by": "benches/vibration_figures.py", "sources": runs}, indent=1) + "\n")


def zero_intercept_fit(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Weighted least squares of y = b x; b, its error and χ²/dof (w = 1/σ²)."""
    b = float((w * x * y).sum() / (w * x * x).sum())
    chi2 = float((w * (y - b * x) ** 2).sum())
    dof = len(x) - 1
    return {"slope0": b, "slope0_err": float(1 / np.sqrt((w * x * x).sum())),
            "chi2_dof0": chi2 / dof if dof else np.nan}


def stiffness(tr: pl.DataFrame) -> tuple[pl.DataFrame, pl.DataFrame]:
    """The recovery against k_n and e at A = 0.05 (e_g = e_b), and the fits per k_n."""
    same = tr.filter((pl.col("e_g") == pl.col("e_b")) & (pl.col("A") == 0.05)).sort("kn", "e_g")
    tc = [contact_time(k, 0.5, e) for k, e in zip(same.get_column("kn"), same.get_column("e_g"))]
    tab = (same.select("kn", "e_g", "f1_theory", "f2_measured", "f2_seed_mean", "f2_seed_sem", "f2_seed_n",
                       "f2_over_f1", "v_max")
           .with_columns(pl.Series("t_c", tc), (1 / (1 - pl.col("e_g") ** 2)).alias("inv_dissipation"))
           .with_columns((pl.col("f2_measured") * pl.col("t_c")).alias("f2_tc")))
    fits = []
    for (kn,), g in tab.filter(pl.col("f2_measured").is_finite()).group_by(["kn"], maintain_order=True):
        if g.height < 3:
            continue
        e = g.get_column("e_g").to_numpy()
        y = g.get_column("f2_over_f1").to_numpy()
        sig = g.get_column("f2_seed_sem").to_numpy() / g.get_column("f1_theory").to_numpy()
        # a point without a seed error (one seed) gets the largest of its k_n (1 if none has one)
        ok = np.isfinite(sig) & (sig > 0)
        w = 1 / np.where(ok, sig, sig[ok].max() if ok.any() else 1.0) ** 2
        fits.append({"kn": kn, "n": g.height, **fit_f2_dissipation(e, y, weights=w),
                     **zero_intercept_fit(dissipation_factor(e), y, w)})
    return tab, pl.DataFrame(fits)


def vibrated_fault() -> None:
    d = R / "vibrated_fault"
    frames = [read_parquet(p)[0] for p in sorted(d.glob("eta*-s*/mu_scan.parquet"))]
    if not frames:
        return
    df = pl.concat(frames, how="diagonal_relaxed")
    fig = plot_mu_damping(df, axes_or_new(size=(7, 5)))
    fig.tight_layout()
    print(save_figure(fig, d / "mu_damping.png"))
    means = (df.filter(pl.col("status") == "ok").group_by("eta", "f")
             .agg(pl.col("mu").mean().alias("mu_mean"), (pl.col("mu").std(ddof=1) / pl.col("mu").count().sqrt())
                  .alias("mu_sem"), pl.col("mu").count().alias("seeds"), pl.col("f1_theory").first(),
                  pl.col("f2_theory").first())
             .sort("eta", "f"))
    means.write_csv(d / "mu_damping.csv")
    write_sources(d / "mu_damping.json", sorted(p.parent for p in d.glob("eta*-s*/mu_scan.parquet")))
    with pl.Config(tbl_rows=80, tbl_width_chars=200):
        print(means)


if __name__ == "__main__":
    present = [n for n in CROSS + ("vane",) if (R / n / "scan.parquet").is_file()]
    for name in present:
        main(["bed", "figure", str(R / name), "--out", str(R / name)])
    cross = pl.concat([load(n) for n in present if n != "vane"], how="diagonal_relaxed")
    out = R / "combined"
    for p in bed_figures(cross, out):
        print(p)
    tr = transitions_table(cross)
    write_parquet(tr, out / "transitions.parquet", kind="vibration_transitions", metadata={"sources": present})
    with pl.Config(tbl_cols=20, tbl_width_chars=250, tbl_rows=60):
        print(tr.select("A", "e_g", "e_b", "kn", "f1_theory", "f1_measured_over_theory", "f2_measured",
                        "f2_seed_sem", "f2_seed_n", "f2_over_f1", "v_max"))
    tab, fits = stiffness(tr)
    (R / "stiffness").mkdir(exist_ok=True)
    tab.write_csv(R / "stiffness" / "stiffness.csv")
    fits.write_csv(R / "stiffness" / "fits.csv")
    write_sources(R / "stiffness" / "sources.json", [R / n for n in present if n != "vane"])
    with pl.Config(tbl_cols=20, tbl_width_chars=250):
        print(tab)
        print(fits)
    fig = plot_f2_stiffness(tr.filter(pl.col("A") == 0.05), axes_or_new(size=(6, 4.5)))
    fig.tight_layout()
    print(save_figure(fig, R / "stiffness" / "f2_tc.png"))
    vibrated_fault()
