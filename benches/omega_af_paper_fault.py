"""ω_AF measured on the paper fault (10 × 10, W = 10, k_n = 2000) from its ringing, far from slips.

The branch points are the last saved states of long runs (``granfault run fault --preset quick``,
one per seed; pass their run directories) and, for each seed, t = 1000 of a fresh run (the first
large slip comes after t ≈ 1300). At each, the ringing after a δt = 0.1 pressure drop of
α = 0.01 (drive stopped) is measured as in :func:`granfault.replicas.protocol.ringing_spectrum`
and its peak within [1/4, 4] × Eq. 4.1 (measured gap, ρ = 6/π) is taken. The time since the
last slip ended and until the next one starts is printed beside it.

Usage: python benches/omega_af_paper_fault.py OUT.csv RUNDIR [RUNDIR ...]
"""

from __future__ import annotations

import math
import sys

import numpy as np
import polars as pl

from granfault.cli import rundir
from granfault.fault.scene import Fault, params_from_dict
from granfault.fault.slips import detect_slips
from granfault.replicas.protocol import branch_from_bytes, ringing_spectrum
from granfault.replicas.response import omega_af_eq41, peak_frequency

EARLY = 1000.0


def measure(f, label: str, seed: int, slips: pl.DataFrame) -> dict:
    gap = float(f.gap())
    eq = omega_af_eq41(width=gap, kn=f.params.kn)
    spec = ringing_spectrum(f, alpha=0.01, threads=2)
    before = slips.filter(pl.col("t_start") + pl.col("duration") <= f.time)
    after = slips.filter(pl.col("t_start") > f.time)
    return {"branch": label, "seed": seed, "t": f.time, "gap": gap, "omega_af_eq41_gap": eq,
            "omega_af_eq41": omega_af_eq41(width=f.params.width, kn=f.params.kn),
            "omega_af_measured": peak_frequency(spec["omega"], spec["power"], band=(eq / 4, eq * 4)),
            "since_slip": f.time - float(np.max((before["t_start"] + before["duration"]).to_numpy()))
            if before.height else math.nan,
            "to_next_slip": float(after["t_start"].min()) - f.time if after.height else math.nan}


def main(out: str, dirs: list[str]) -> None:
    rows = []
    for d in dirs:
        _, info = rundir.read_run(d)
        params = params_from_dict(info["params"])
        cp = rundir.open_checkpoint(d)
        slips = detect_slips(cp.series) if cp.series is not None else pl.DataFrame()
        f = branch_from_bytes(cp.state, params, info["preparation"], stop_drive=False)
        rows.append(measure(f, "end of run", params.seed, slips))
        early = Fault.from_params(params, threads=2)
        early.run(until=EARLY)
        rows.append(measure(early, f"t = {EARLY:g}", params.seed, slips))
        print(rows[-2], rows[-1], flush=True)
    df = pl.DataFrame(rows)
    df.write_csv(out)
    print(df.with_columns((pl.col("^omega_.*$") / math.pi).name.suffix("/pi")).select(
        "branch", "seed", "t", "since_slip", "to_next_slip", "^omega_.*/pi$"))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
