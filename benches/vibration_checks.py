"""Measured thresholds of the shaken bed, written to docs/results/vibration/thresholds/
(run: python benches/vibration_checks.py).

1. Lift-off of one grain on the vibrating plate: Γ at which the contact first opens, found by
   bisection (to 1e-4 in Γ/Γ_c) for several f, against the rigid threshold 1 and the soft-contact
   Γ_c of granfault.vibration.theory.liftoff_gamma (k_n = 2000, e = 0.8).
2. Jamming threshold of the cross (no vibration): the force F at which the probe starts to
   move (|v| > 1e-3 over a 100-time-unit window after a 20-unit transient), bracketed on a grid
   of F for seeds 0–2 of the default bed (lid at φ = 0.50, μ = 0.2); the same for the vane's
   torque. The defaults F = 20 and τ = 15 must lie below every seed's threshold.
"""

import math
import time
from pathlib import Path

import polars as pl

import granfault as gf
from granfault.tables import write_parquet
from granfault.vibration.bed import ShakenBed, single_grain_on_plate
from granfault.vibration.theory import liftoff_gamma

OUT = Path(__file__).resolve().parent.parent / "docs" / "results" / "vibration" / "thresholds"


def lost(gamma, f, g=1.0):
    a = gamma * g / (2 * math.pi * f) ** 2
    sim = single_grain_on_plate(amplitude=a, frequency=f, gravity=g, dt=min(1e-3, 0.01 / f))
    sim.run(until=5.0 + 2.0 / f)
    sim.record(["contacts_gb"], every=1)
    sim.run(until=sim.time + 5.0 + 2.0 / f)
    return sim.recorded()["contacts_gb"].min() == 0


def liftoff():
    rows = []
    for f in (0.5, 1.0, 2.0, 4.0):
        gc = liftoff_gamma(f)
        lo, hi = 0.9 * gc, 1.1 * gc
        assert not lost(lo, f) and lost(hi, f)
        while hi - lo > 1e-4 * gc:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if lost(mid, f) else (mid, hi)
        g_meas = 0.5 * (lo + hi)
        rows.append({"f": f, "gamma_measured": g_meas, "gamma_soft_theory": gc, "gamma_rigid": 1.0,
                     "rel_to_soft": g_meas / gc - 1, "rel_to_rigid": g_meas - 1})
    return pl.DataFrame(rows)


def yield_grid(probe, values, seeds=(0, 1, 2)):
    rows = []
    for seed in seeds:
        bed = ShakenBed(seed=seed, probe=probe, preload_time=0.0)
        beds = []
        for val in values:
            b = bed.clone()
            b.start(amplitude=0.0, **({"force": val} if probe == "cross" else {"torque": val}))
            beds.append(b)
        gf.run_many(beds, until=bed.time + 20.0, threads=2)
        st = [b.begin_window() for b in beds]
        gf.run_many(beds, until=bed.time + 120.0, threads=2)
        for val, b, s in zip(values, beds, st):
            m = b.end_window(s)
            rows.append({"probe": probe, "seed": seed, "drive": val, "rate": m["rate"], "rate_err": m["rate_err"],
                         "moving": abs(m["rate"]) > 1e-3})
    return pl.DataFrame(rows)


if __name__ == "__main__":
    t0 = time.perf_counter()
    lo = liftoff()
    print(lo)
    write_parquet(lo, OUT / "liftoff_threshold.parquet", kind="liftoff_threshold",
                  metadata={"kn": 2000.0, "restitution": 0.8, "gravity": 1.0, "wall_seconds": time.perf_counter() - t0})
    t1 = time.perf_counter()
    jam = pl.concat([yield_grid("cross", [20.0, 30.0, 40.0, 45.0, 50.0, 55.0, 60.0, 80.0]),
                     yield_grid("vane", [15.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0])])
    summary = (jam.group_by("probe", "seed").agg(
        pl.col("drive").filter(~pl.col("moving")).max().alias("largest_jammed"),
        pl.col("drive").filter(pl.col("moving")).min().alias("smallest_moving")).sort("probe", "seed"))
    print(summary)
    write_parquet(jam, OUT / "jamming_threshold.parquet", kind="jamming_threshold",
                  metadata={"criterion": "|v| > 1e-3 over 100 time units after 20", "summary": summary.to_dicts(),
                            "wall_seconds": time.perf_counter() - t1})
    print(f"wall {time.perf_counter() - t0:.1f} s")
