"""Benchmark of the replica protocols on the quick fault (8 × 8, W = 6, seed 1).

Prints
- replicas per second for a τ = 10 perturbation (P− at ω = 2π), a batch of replicas advanced
  together by ``granfault.run_many`` with 1 and 2 threads (wall time of the run only);
- the cost of branching a replica (clone + stopping the drive + adding the pulse; and, for the
  Dask path, restoring from state bytes) relative to one time step of the fault (the branch
  and the step each the best of 5 rounds, taken in turn).

- with ``--lammps``: the same replica in LAMMPS, the way one branches there: the state written
  once (a data file, as a restart file would be), then per replica a process that reads it and
  runs the 2000 steps (`gran/hooke/history`, 1 rank; the drive stopped; the pulse itself, a
  `fix addforce` with a variable, is left out: it costs nothing next to the run). Best of 3.

Usage: python benches/replicas.py [--replicas 8] [--t 200] [--lammps]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import granfault as gf
from granfault.fault.scene import FaultParams
from granfault.replicas import protocol as R


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--replicas", type=int, default=8, help="replicas per batch (default 8)")
    ap.add_argument("--t", type=float, default=200.0, help="branch time (default 200)")
    ap.add_argument("--lammps", action="store_true", help="also time the replica in LAMMPS")
    args = ap.parse_args()

    print(f"# benches/replicas.py --replicas {args.replicas} --t {args.t}{' --lammps' if args.lammps else ''}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, {os.cpu_count()} cpus")
    params = FaultParams(lx=8, ly=8, width=6, prestretch=0.9, seed=1)
    t0 = time.perf_counter()
    fault = gf.Fault.from_params(params, threads=2)
    fault.run(until=args.t)
    print(f"quick fault: {fault.n_particles} grains + {fault.n_spheres - fault.n_particles} plate spheres, "
          f"dt = {fault.dt}; prepared and run to t = {fault.time:.0f} in {time.perf_counter() - t0:.1f} s")

    pert = R.periodic("P-", alpha=0.01, omega=2 * math.pi, tau=10.0)
    steps_per_replica = round(pert.tau / fault.dt)
    rates = {}
    for threads in (1, 2):
        reps = []
        for _ in range(args.replicas):
            r = R.branch(fault)
            pert.apply(r)
            reps.append(r)
        w = time.perf_counter()
        gf.run_many(reps, until=fault.time + pert.tau, threads=threads)
        wall = time.perf_counter() - w
        rates[threads] = args.replicas / wall
        print(f"threads = {threads}: {args.replicas} replicas × {steps_per_replica} steps in {wall:.2f} s -> "
              f"{rates[threads]:.2f} replicas/s ({args.replicas * steps_per_replica / wall:.0f} steps/s)")
    print(f"speed-up 2 vs 1 threads: {rates[2] / rates[1]:.2f}")

    # one time step of the fault, single-threaded, from a replica with the drive stopped, and
    # one branch: each the best of 5 rounds, taken in turn (this VM's timings scatter by up to
    # 2x between rounds; a single round compared a slow branch with a fast step, or back)
    probe = R.branch(fault)
    probe.threads = 1
    n, k = 400, 50
    step = branch_cost = float("inf")
    for _ in range(5):
        w = time.perf_counter()
        probe.steps(n)
        step = min(step, (time.perf_counter() - w) / n)
        w = time.perf_counter()
        for _ in range(k):
            r = R.branch(fault)
            pert.apply(r)
        branch_cost = min(branch_cost, (time.perf_counter() - w) / k)
    data = fault.to_bytes()
    w = time.perf_counter()
    for _ in range(k):
        data = fault.to_bytes()
    save_cost = (time.perf_counter() - w) / k
    w = time.perf_counter()
    for _ in range(k):
        r = R.branch_from_bytes(data, params, fault.preparation)
    restore_cost = (time.perf_counter() - w) / k
    print(f"one time step (1 thread): {step * 1e3:.3f} ms")
    print(f"branch (clone + V = 0 + pulse): {branch_cost * 1e3:.3f} ms = {branch_cost / step:.2f} steps")
    print(f"state bytes: save {save_cost * 1e3:.3f} ms = {save_cost / step:.2f} steps, restore + V = 0 "
          f"{restore_cost * 1e3:.3f} ms = {restore_cost / step:.2f} steps ({len(data) / 1024:.0f} KiB)")
    print(f"a τ = 10 replica is {steps_per_replica} steps: branching costs "
          f"{100 * branch_cost / (step * steps_per_replica):.2f} % of its run")
    if args.lammps:
        lmp = lammps_replica_seconds(fault, steps_per_replica)
        print(f"LAMMPS replica (read the state + {steps_per_replica} steps, 1 rank): {lmp:.3f} s -> "
              f"{1 / lmp:.2f} replicas/s; granfault 1 thread {rates[1]:.2f} replicas/s = "
              f"{rates[1] * lmp:.2f}x, 2 threads {rates[2] * lmp:.2f}x")


def lammps_replica_seconds(fault, steps: int, repeats: int = 3) -> float:
    """Wall seconds of one LAMMPS replica: a process reading the saved state and running."""
    import tempfile
    from pathlib import Path

    from lammps_runner import run_lammps

    from granfault.contact import gamma_n
    from granfault.interop import lammps

    p = fault.params
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        lammps.export_system(fault, work / "state.data")
        script = lammps.fault_input_script(
            str((work / "state.data").resolve()), steps=steps, dt=p.dt, kn=p.kn, kt=2 / 7 * p.kn,
            gamma_n=gamma_n(p.kn, 0.5, p.restitution), gamma_t=0.0, mu=p.mu, pressure=p.pressure, lx=p.lx,
            ly=p.ly, k_drive=p.k_drive, v_drive=0.0, thermo_every=steps, skin=fault.config["skin"],
            top_moves_in_y=False)
        best = float("inf")
        for k in range(repeats):
            w = time.perf_counter()
            run_lammps(script, work / f"r{k}")
            best = min(best, time.perf_counter() - w)
    return best


if __name__ == "__main__":
    main()
