"""χ_α(t) before a microslip: the tiny test fault (5 × 5, W = 3, seed 3, prestretch 0.95,
V = 0.05), whose first slip (t_s ≈ 31, 0.46 d) is a microslip. Writes
docs/results/response/susceptibility_tiny_micro.parquet. (The quick fault's large slip is scanned with
``granfault scan susceptibility``; see docs/results/response.md.)"""

import time
from pathlib import Path

import granfault as gf
from granfault.replicas import scan as S
from granfault.tables import write_parquet

OUT = Path(__file__).resolve().parent.parent / "docs" / "results" / "response"
TINY = dict(lx=5.0, ly=5.0, width=3.0, compress_time=10.0, thermalize_time=10.0, relax_time=10.0,
            kick_interval=5.0, seed=3, prestretch=0.95, v_drive=0.05)

f = gf.Fault(**TINY)
src = f.clone()
f.run(until=45.0)
slip = S.slip_info(f.slips(), 0)
print("slip", slip)
leads = [0.5, 1, 2, 4, 8, 16, 30]
alphas = [0.005, 0.01, 0.02, 0.05]
pts = S.branch_states(src, S.branch_times(slip["t_s"], leads), check=f.timeseries())
t0 = time.perf_counter()
df = S.scan_susceptibility(pts, params=f.params, preparation=f.preparation, alphas=alphas, slip=slip, threads=2)
wall = time.perf_counter() - t0
write_parquet(df, OUT / "susceptibility_tiny_micro.parquet", kind="susceptibility_scan",
              metadata={**f.metadata(), "slip": slip, "alphas": alphas, "rest": S.RestCriterion().as_dict(),
                        "wall_seconds": wall})
print(df.select(["lead", "alpha", "chi", "t_rest", "at_rest", "plate_dx"]))
print(f"{wall:.1f} s")
