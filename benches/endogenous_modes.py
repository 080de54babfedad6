"""What the |Ĉ| peak of the V = 0 replicas is: the top plate's own oscillation lines.

For cached branch states of a fault run (``RUN/branch_states``), a V = 0 replica is sampled for
``--window`` time units and the spectra of the top plate's velocity components are taken
(quadratic detrend + Hann, :mod:`granfault.endogenous.velocity_correlation`); the amplitude of the
grains' v_x and v_z at each line is averaged over five height bins (the mode shape). A second
replica gets the pressure raised by 2 % (a step, the plate rings in z) for the vertical line.

    python benches/endogenous_modes.py /tmp/quick1 1780.7 2524.3 --out /tmp/modes.parquet
"""

import argparse
import math
from pathlib import Path

import numpy as np
import polars as pl

from granfault.cli import rundir
from granfault.endogenous.velocity_correlation import detrend, spectral_peak, spectrum
from granfault.fault.scene import BOTTOM, TOP, params_from_dict
from granfault.replicas.protocol import branch_from_bytes
from granfault.tables import write_parquet

BAND = (0.3 * math.pi, 4 * math.pi)


def sample(rep, n: int, every: int):
    v, pv = np.empty((n, rep.n_particles, 3)), np.empty((n, 3))
    for k in range(n):
        rep.steps(every)
        v[k], pv[k] = rep.velocities(), rep.body(TOP).vel
    return v, pv


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("times", nargs="+", type=float)
    ap.add_argument("--window", type=float, default=80.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    _, info = rundir.read_run(a.run)
    params = params_from_dict(info["params"])
    every, h = 4, 4 * params.dt
    n = int(a.window / h)
    om = np.linspace(0.05, 4 * math.pi, 1600)
    rows = []
    for t in a.times:
        data = (Path(a.run) / "branch_states" / f"t{t:.6f}.gfs").read_bytes()
        rep = branch_from_bytes(data, params, info["preparation"], threads=1)
        z = rep.positions()[:, 2] - rep.body(BOTTOM).pos[2]
        bins = np.minimum((5 * (z - z.min()) / np.ptp(z)).astype(int), 4)
        v, pv = sample(rep, n, every)
        step = branch_from_bytes(data, params, info["preparation"], threads=1)
        step.set_pressure(1.02 * params.pressure)
        _, pv_step = sample(step, n, every)
        w = np.hanning(n)
        for what, series in (("plate_vx", pv[:, 0]), ("plate_vz", pv[:, 2]),
                             ("plate_vz_after_2pc_step", pv_step[:, 2])):
            o, amp = spectrum(detrend(series), h, omegas=om)
            peak = spectral_peak(o, amp, band=BAND)
            e = np.exp(-1j * peak * np.arange(n) * h) * w
            grain_amp = np.abs(np.einsum("k,kia->ia", e, v)) / w.sum()
            rows.append({"t": t, "signal": what, "omega_peak": peak, "omega_peak_over_pi": peak / math.pi,
                         **{f"vx_bin{b}": float(grain_amp[bins == b, 0].mean()) for b in range(5)},
                         **{f"vz_bin{b}": float(grain_amp[bins == b, 2].mean()) for b in range(5)}})
            print(f"t = {t}: {what} line at {peak / math.pi:.3f}π")
    write_parquet(pl.DataFrame(rows), a.out, kind="endogenous_modes",
                  metadata={"run": a.run, "params": info["params"], "window": a.window, "band": BAND})


if __name__ == "__main__":
    main()
