"""Measured acoustic frequency against Eq. 4.1 for W ∈ {5, 7, 10, 20} and k_n ∈ {0.1, 1, 4, 10}·2000.

For each fault (6 × 6 box — a choice to keep it cheap — short preparation, seed 1, then max(50, 10 W)
time units at rest with V = 0) the ringing
spectrum after a δt = 0.1 pressure drop of α = 0.01 is measured on a replica with the drive
stopped (:func:`granfault.replicas.protocol.ringing_spectrum`), and its peak compared with
ω_AF = (π/W) sqrt(k_n/(6ρd)), ρ = 6/π. The k_n series uses W = 10 as in the review; dt is scaled
as 5e-3·sqrt(2000/k_n) (capped at 5e-3) to keep ~10 steps per contact.

This is the x axis of the review's Fig. 9 (bottom) and a check of the scaling ω ∝ sqrt(k_n)/W;
ω_max itself needs a response scan before a slip of each fault (not run here).

Writes docs/results/response/omega_af_scaling.parquet and .png.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import polars as pl

import granfault as gf
from granfault.fault.scene import FaultParams
from granfault.replicas import protocol as R
from granfault.replicas.response import omega_af_eq41, peak_frequency
from granfault.tables import write_parquet

OUT = Path(__file__).resolve().parent.parent / "docs" / "results" / "response"
#: Time the prepared fault rests at V = 0 before the drop, max(50, 10 W) (a choice: right after
#: preparation the packing still relaxes and its low-frequency creep dominates the spectrum).
SETTLE = 50.0


def main() -> None:
    cases = [(w, 2000.0) for w in (5.0, 7.0, 10.0, 20.0)] + [(10.0, f * 2000.0) for f in (0.1, 4.0, 10.0)]
    rows = []
    for width, kn in cases:
        dt = min(5e-3, 5e-3 * math.sqrt(2000.0 / kn))
        p = FaultParams(lx=6, ly=6, width=width, kn=kn, dt=dt, compress_time=20.0, thermalize_time=10.0,
                        relax_time=30.0, seed=1)
        t0 = time.perf_counter()
        f = R.branch(gf.Fault.from_params(p, threads=2))  # drive stopped
        # let the freshly prepared packing settle: its slow relaxation hides the line
        f.run(until=max(SETTLE, 10.0 * width))
        spec = R.ringing_spectrum(f, alpha=0.01, window=40.0, sample_every=max(1, round(0.02 / dt)), threads=2)
        w_meas = peak_frequency(spec["omega"], spec["power"], band=(0.3, 80.0))
        w_eq = omega_af_eq41(width=width, kn=kn)
        gap = f.gap()
        rows.append({"width": width, "kn": kn, "dt": dt, "n_grains": f.n_particles, "gap": gap,
                     "omega_af_measured": w_meas, "omega_af_eq41": w_eq, "ratio": w_meas / w_eq,
                     "wall_seconds": time.perf_counter() - t0})
        print(f"W = {width:4.0f}, k_n = {kn:7.0f}: measured {w_meas / math.pi:.3f}π, Eq. 4.1 {w_eq / math.pi:.3f}π, "
              f"ratio {w_meas / w_eq:.3f} ({time.perf_counter() - t0:.1f} s)", flush=True)
    df = pl.DataFrame(rows)
    write_parquet(df, OUT / "omega_af_scaling.parquet", kind="omega_af_scaling",
                  metadata={"rho": 6 / math.pi, "box": [6, 6], "seed": 1, "alpha": 0.01, "window": 40.0,
                            "settle": SETTLE})

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 4))
    for label, sel, mk in (("W varied (k_n = 2000)", df["kn"] == 2000, "s"),
                           ("k_n varied (W = 10)", df["width"] == 10, "o")):
        g = df.filter(sel)
        ax.plot(g["omega_af_eq41"] / math.pi, g["omega_af_measured"] / math.pi, mk, mfc="none", ms=8, label=label)
    lim = [0.2, 6]
    ax.plot(lim, lim, "--", color="orange", label="measured = Eq. 4.1")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\omega_{AF}/\pi$, Eq. 4.1 ($\rho = 6/\pi$)")
    ax.set_ylabel(r"$\omega_{AF}/\pi$, ringing spectrum")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "omega_af_scaling.png", dpi=130)
    print(f"wrote {OUT / 'omega_af_scaling.parquet'} and .png")


if __name__ == "__main__":
    main()
