"""All figures and the transitions table of the vibration page, from the scans in docs/results/vibration/.

Run after the scans listed in docs/results/vibration.md:  python benches/vibration_figures.py
Per scan directory: `granfault bed figure DIR` output in figures/<name>/. Combined inset: the
collapse, dissipation and stiff scans, with the 4-seed e_g = e_b = 0.5 curve (bed_e05_4seeds)
replacing the 2-seed one of the dissipation scan (same bed, seeds 0–3 instead of 0–1).
"""

from pathlib import Path

import polars as pl

from granfault.cli import main
from granfault.figures import save_figure
from granfault.tables import read_parquet, write_parquet
from granfault.vibration.plots import bed_figures, plot_mu_f
from granfault.vibration.scan import transitions_table

R = Path(__file__).resolve().parent.parent / "docs" / "results" / "vibration"


def load(name):
    df, meta = read_parquet(R / name / "scan.parquet")
    if "kn" not in df.columns:
        df = df.with_columns(pl.lit(float(meta["base"]["kn"])).alias("kn"))
    return df


if __name__ == "__main__":
    for name in ("collapse", "dissipation", "stiff", "vane", "e05_4seeds"):
        main(["bed", "figure", str(R / name), "--out", str(R / name)])
    diss = load("dissipation").filter(~((pl.col("e_g") == 0.5) & (pl.col("e_b") == 0.5)))
    combined = pl.concat([load("collapse"), diss, load("e05_4seeds"), load("stiff")], how="diagonal_relaxed")
    out = R / "combined"
    for p in bed_figures(combined, out):
        print(p)
    tr = transitions_table(combined)
    write_parquet(tr, out / "transitions.parquet", kind="vibration_transitions",
                  metadata={"sources": ["bed_collapse", "bed_dissipation (e=0.5 replaced)", "bed_e05_4seeds",
                                        "bed_stiff"]})
    with pl.Config(tbl_cols=20, tbl_width_chars=250, tbl_rows=50):
        print(tr.select("A", "e_g", "e_b", "kn", "f1_theory", "f1_measured_over_theory", "f2_measured",
                        "f2_over_f1", "v_max"))
    df, meta = read_parquet(R / "vibrated_fault" / "mu_scan.parquet")
    fig = plot_mu_f(df, meta.get("detected"))
    fig.tight_layout()
    print(save_figure(fig, R / "vibrated_fault" / "mu_f.png"))
