"""What a fault leaves out costs nothing: the same prepared fault with features switched off.

    python benches/fault_variants.py [--size 10] [--steps 5000] [--repeats 3] [--out benches/results]
                                     [--instructions]

One fault at the paper defaults (L × L × W = 10) is prepared once; every variant starts from its
state and runs the same steps on 1 and 2 threads (best of ``--repeats`` rounds in which the variants
run in turn, wall clock):

- ``full``: the Fault as `granfault run fault` runs it (friction, energy books, all recorder
  groups every 20 steps);
- ``recorders off``: no recorder (``record=()``);
- ``books off``: recorders and energy books off (``track_energy=False``);
- ``frictionless``: μ = 0 for both contact classes (no tangential history), recorders on;
- ``no rotation``: friction on, grain spins not integrated, recorders on.

Prints particle-steps/s (all spheres) and the speed relative to ``full``, and writes the table
to ``<out>/fault-variants-<date>.txt``. Wall time on a shared machine does not resolve factors
below ~1.1, so ``--instructions`` also counts each variant's instructions per particle-step on
1 thread (deterministic: the same state and steps give the same count;
counted inside the engine's stepping with callgrind, recorder samples included, the Python
around it not; the difference of runs of 300 and 900 steps), about 2 min more on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import pickle
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import granfault as gf
from granfault.fault.scene import FaultParams

sys.path.insert(0, str(Path(__file__).parent))
from fault_vs_lammps import _bodies, _steal, _ticks


def rebuilt(fault: gf.Fault, *, mu: float | None = None, rotation: bool | None = None,
            track_energy: bool | None = None, record: tuple[str, ...] | None = None) -> gf.Fault:
    """A Fault from ``fault``'s state with the given switches changed."""
    sim = fault.clone()
    cfg = sim.config
    gg, gb = dict(cfg["grain_grain"]), dict(cfg["grain_body"])
    if mu is not None:
        gg["mu"] = gb["mu"] = mu
    system = gf.System(sim.positions(), lx=cfg["lx"], ly=cfg["ly"], velocities=sim.velocities(),
                       omegas=sim.omegas(), bodies=_bodies(sim), grain_grain=gf.Contact(**gg),
                       grain_body=gf.Contact(**gb), dt=cfg["dt"], z_bounds=(cfg["z_min"], cfg["z_max"]),
                       z_relative_to=cfg["z_relative_to"],
                       rotation=cfg["rotation"] if rotation is None else rotation,
                       track_energy=cfg["track_energy"] if track_energy is None else track_energy)
    params = fault.params if record is None else replace(fault.params, record=record)
    return gf.Fault.restore(system.to_bytes(), params, fault.preparation)


def rates(faults: dict[str, gf.Fault], steps: int, threads: int, repeats: int) -> tuple[dict[str, float], float]:
    """Best particle-steps/s of each fault over ``repeats`` rounds of ``steps`` steps (after a
    warm-up), the variants taken in turn within each round, so that a slow spell of the
    machine falls on all of them; and the % of the machine's CPU time stolen meanwhile."""
    runs = {}
    for name, fault in faults.items():
        f = fault.clone()
        f.threads = threads
        f.steps(200)
        runs[name] = f
    best = dict.fromkeys(faults, 0.0)
    k0 = _ticks()
    for _ in range(repeats):
        for name, f in runs.items():
            t0 = time.perf_counter()
            f.steps(steps)
            best[name] = max(best[name], f.n_spheres * steps / (time.perf_counter() - t0))
    return best, _steal(k0)


_COUNT = """
import pickle, sys
import granfault as gf
data, params, preparation = pickle.load(open(sys.argv[1], "rb"))
gf.Fault.restore(data, params, preparation, threads=1).steps(int(sys.argv[2]))
"""


# What is counted: the engine's stepping (recorder samples included), not the Python around it
# (whose counts vary from process to process: allocator, interpreter; the engine's do not).
_ENGINE_STEPS = "granfault_core::engine::Engine::run_steps"


def _instructions(path: str, steps: int) -> int:
    """Instructions inside the engine's stepping of a process that restores the pickled fault
    and runs ``steps`` steps (callgrind)."""
    env = {**os.environ, "PYTHONHASHSEED": "0", "POLARS_MAX_THREADS": "1", "RAYON_NUM_THREADS": "1"}
    out = subprocess.run(["valgrind", "--tool=callgrind", f"--toggle-collect={_ENGINE_STEPS}",
                          "--callgrind-out-file=/dev/null", sys.executable, "-c", _COUNT, path, str(steps)],
                         capture_output=True, text=True, check=True, env=env)
    n = int(re.search(r"Collected : (\d+)", out.stderr).group(1))
    if n == 0:
        raise RuntimeError(f"no instructions counted inside {_ENGINE_STEPS}: was it renamed or inlined?")
    return n


def instructions_per_particle_step(faults: dict[str, gf.Fault],
                                   steps: tuple[int, int] = (300, 900)) -> dict[str, float]:
    """Instructions per particle-step of each fault on 1 thread (two valgrind runs each, two at a
    time)."""
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for k, (name, f) in enumerate(faults.items()):
            paths[name] = os.path.join(tmp, f"v{k}.pickle")
            with open(paths[name], "wb") as fh:
                pickle.dump((f.to_bytes(), f.params, f.preparation), fh)
        jobs = [(name, n) for name in faults for n in steps]
        with ThreadPoolExecutor(2) as pool:
            counts = dict(zip(jobs, pool.map(lambda job: _instructions(paths[job[0]], job[1]), jobs)))
    return {name: (counts[name, steps[1]] - counts[name, steps[0]]) / ((steps[1] - steps[0]) * f.n_spheres)
            for name, f in faults.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=float, default=10.0, help="box side L (default 10)")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benches/results")
    ap.add_argument("--instructions", action="store_true", help="also count instructions per particle-step (valgrind)")
    args = ap.parse_args(argv)
    print("preparing ...", file=sys.stderr, flush=True)
    base = gf.Fault.from_params(FaultParams(lx=args.size, ly=args.size), threads=2)
    variants = {
        "full": base,
        "recorders off": rebuilt(base, record=()),
        "books off": rebuilt(base, record=(), track_energy=False),
        "frictionless": rebuilt(base, mu=0.0),
        "no rotation": rebuilt(base, rotation=False),
    }
    (one, steal1), (two, steal2) = (rates(variants, args.steps, t, args.repeats) for t in (1, 2))
    rows = [(name, one[name], two[name]) for name in variants]
    full1, full2 = rows[0][1], rows[0][2]
    lines = [f"# fault L = {args.size:g}, W = 10 ({base.n_particles} grains, {base.n_spheres} spheres), "
             f"{args.steps} steps, best of {args.repeats} rounds (variants in turn), {time.strftime('%Y-%m-%d %H:%M')}",
             "# particle-steps/s (all spheres); x full = speed relative to the full fault",
             f"# CPU time stolen by the hypervisor meanwhile: {steal1:.0f} % (1 thread), {steal2:.0f} % (2 threads)",
             f"{'variant':<15} {'1 thread':>10} {'x full':>7} {'2 threads':>10} {'x full':>7}"]
    lines += [f"{n:<15} {a:>10.3e} {a / full1:>7.2f} {b:>10.3e} {b / full2:>7.2f}" for n, a, b in rows]
    if args.instructions:
        ins = instructions_per_particle_step(variants)
        lines += ["# instructions per particle-step inside the engine's stepping, 1 thread (callgrind; deterministic); "
                  "x full = full / variant",
                  f"{'variant':<15} {'instr':>10} {'x full':>7}"]
        lines += [f"{n:<15} {ins[n]:>10.1f} {ins['full'] / ins[n]:>7.3f}" for n in variants]
    text = "\n".join(lines)
    print(text)
    out = Path(args.out) / "fault_variants.txt"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
