"""What a fault leaves out costs nothing: the same prepared fault with features switched off.

    python benches/fault_variants.py [--size 10] [--steps 5000] [--repeats 3] [--out benches/results]

One fault at the paper defaults (L × L × W = 10) is prepared once; every variant starts from its
state and runs the same steps on 1 and 2 threads (best of ``--repeats`` rounds in which the variants run in turn, wall clock):

- ``full``: the Fault as `granfault run fault` runs it (friction, energy books, all recorder
  groups every 20 steps);
- ``recorders off``: no recorder (``record=()``);
- ``books off``: recorders and energy books off (``track_energy=False``);
- ``frictionless``: μ = 0 for both contact classes (no tangential history), recorders on;
- ``no rotation``: friction on, grain spins not integrated, recorders on.

Prints particle-steps/s (all spheres) and the speed relative to ``full``, and writes the table
to ``<out>/fault-variants-<date>.txt``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import granfault as gf
from granfault.fault import FaultParams

sys.path.insert(0, str(Path(__file__).parent))
from fault_vs_lammps import _bodies, _steal, _ticks  # noqa: E402  (the same System rebuild; steal time)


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=float, default=10.0, help="box side L (default 10)")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benches/results")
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
    text = "\n".join(lines)
    print(text)
    out = Path(args.out) / f"fault-variants-{time.strftime('%Y%m%d')}.txt"
    out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
