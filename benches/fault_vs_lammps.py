"""The fault at the paper defaults in granfault and in LAMMPS, side by side in one run.

    python benches/fault_vs_lammps.py [--sizes 10 20] [--steps 20000] [--law hooke|hertz] [--out benches/results]

For each box size L (L × L × W=10 fault) it prepares the fault with granfault, exports it as a
LAMMPS data file (``granfault.interop.lammps.export_system``), runs LAMMPS (`pair gran/hooke/history`,
1 and 2 MPI ranks) and granfault (1 and 2 threads) for the same number of steps from the same
state, checks both show the same physics over a short window (plate height and contact count
agree closely before chaos sets in), and prints a throughput table with ratios. granfault runs
twice per thread count: as the fault scene runs (energy books on: the error indicator) and,
like LAMMPS, without energy books ("bare").

Like for like: LAMMPS has one γ_n (per unit mass) for every contact; granfault keeps e per
contact class. Here granfault's grain–plate restitution is set to the value LAMMPS's γ_n gives
at the class's reference pair (m_eff = 1 for Hooke; the lightest grain–plate m_eff for Hertz,
whose γ_n is one per class) so that both integrate the same equations. ``--law hertz`` runs
the fault with Hertz–Mindlin contacts (`pair gran/hertz/history`), k_n and the impact speed of
the fault's defaults (granfault.contact.hertz_confined_speed).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from lammps_runner import run_lammps

import granfault as gf
from granfault.contact import LAWS, gamma_n, hertz_gamma_n, hertz_restitution, restitution_for
from granfault.fault.scene import TOP, FaultParams
from granfault.host import cpu_description
from granfault.interop import lammps


def lammps_equivalent(fault: gf.Fault, track_energy: bool | None = None) -> tuple[gf.Fault, float]:
    """A copy of ``fault`` whose grain–plate e matches LAMMPS's single γ_n; returns (copy, γ_n).
    ``track_energy``: energy books on or off in the copy (default: as in ``fault``)."""
    p = fault.params
    if p.law == "hertz":
        # one γ_n per class: the grain–plate class's reference pair is the lightest grain–plate
        # pair (the movable top plate's), R* = 1/4 for unit grains and plate spheres
        m_top = fault.body(TOP).mass
        v = p.speed_scale()
        gamma = hertz_gamma_n(p.kn, 0.5, 0.25, p.restitution, v)
        e_wall = hertz_restitution(p.kn, m_top / (1.0 + m_top), 0.25, gamma, v)
    else:
        gamma = gamma_n(p.kn, 0.5, p.restitution)
        e_wall = restitution_for(p.kn, 1.0, gamma)
    sim = fault.clone()
    cfg = sim.config
    cfg["grain_body"]["restitution"] = e_wall
    rebuilt = gf.System(sim.positions(), lx=cfg["lx"], ly=cfg["ly"], velocities=sim.velocities(),
                        omegas=sim.omegas(), bodies=_bodies(sim), grain_grain=gf.Contact(**cfg["grain_grain"]),
                        grain_body=gf.Contact(**cfg["grain_body"]), dt=cfg["dt"], z_bounds=(cfg["z_min"], cfg["z_max"]),
                        z_relative_to=cfg["z_relative_to"],
                        track_energy=cfg["track_energy"] if track_energy is None else track_energy)
    out = gf.Fault.restore(rebuilt.to_bytes(), p, fault.preparation)
    return out, gamma


def _bodies(sim: gf.System) -> list[gf.Body]:
    pos = sim.positions(grains_only=False)
    sph = sim.sphere_bodies()
    bodies = []
    for b in range(sim.n_bodies):
        laws = {ax: sim.law(b, ax) for ax in ("x", "y", "z")}
        bodies.append(gf.Body(pos[sph == b], mass=sim.body(b).mass, **laws))
    return bodies


def _ticks() -> tuple[float, float]:
    """The machine's CPU ticks so far: (stolen by the hypervisor, all), from /proc/stat."""
    try:
        f = [float(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    except (OSError, ValueError):
        return (0.0, 0.0)
    return (f[7], sum(f))


def _steal(t0: tuple[float, float]) -> float:
    """% of the machine's CPU time stolen since `t0` (a 2-thread run with much stolen does not
    measure two cores)."""
    t1 = _ticks()
    return 100.0 * (t1[0] - t0[0]) / (t1[1] - t0[1]) if t1[1] > t0[1] else float("nan")


def run_granfault(fault: gf.Fault, steps: int, threads: int, every: int) -> tuple[float, np.ndarray, str]:
    """``steps`` steps of a clone of ``fault`` on ``threads``, after a warm-up that includes the
    engine's choice of instruction set: particle-steps/s, the plate's x, z and the contact count
    every ``every`` steps, and the instruction set chosen."""
    sim = fault.clone()
    sim.threads = threads
    sim.record(["step", "body1.x", "body1.z", "contacts_gg", "contacts_gb"], every=every)
    sim.steps(200)  # warm-up (page faults, pool start)
    while sim.instruction_set["how"] == "measuring":  # and the engine's choice of instruction set
        sim.steps(50)
    sim.recorded(clear=True)
    t0 = time.perf_counter()
    sim.steps(steps)
    wall = time.perf_counter() - t0
    r = sim.recorded()
    trajectory = np.column_stack([r["body1.x"], r["body1.z"], r["contacts_gg"] + r["contacts_gb"]])
    return sim.n_spheres * steps / wall, trajectory, sim.instruction_set["isa"]


def compare(fault: gf.Fault, bare: gf.Fault, gamma: float, steps: int, work: Path, every: int) -> dict:
    p = fault.params
    lammps.export_system(fault, work / "fault.data")
    script = lammps.fault_input_script(
        str((work / "fault.data").resolve()), steps=steps, dt=p.dt, kn=p.kn, kt=2 / 7 * p.kn,
        gamma_n=gamma, gamma_t=0.0, mu=p.mu, pressure=p.pressure, lx=p.lx, ly=p.ly, k_drive=p.k_drive,
        v_drive=p.v_drive, thermo_every=every, skin=fault.config["skin"], top_moves_in_y=False, law=p.law)
    out = {"N_spheres": fault.n_spheres, "N_grains": fault.n_particles}
    for ranks in (1, 2):
        t0 = _ticks()
        run = run_lammps(script, work / f"r{ranks}", ranks=ranks)
        out[f"steal_lammps_{ranks}"] = _steal(t0)
        out[f"lammps_{ranks}"] = run.particle_steps_per_second
        if ranks == 1:
            th = run.thermo
            lmp_traj = np.column_stack([th["v_xtop"].to_numpy(), th["v_ztop"].to_numpy(), th["v_ncontact"].to_numpy()])
    for threads in (1, 2):
        t0 = _ticks()
        out[f"granfault_{threads}"], _, out[f"isa_{threads}"] = run_granfault(fault, steps, threads, every)
        out[f"steal_granfault_{threads}"] = _steal(t0)
        out[f"bare_{threads}"], _, _ = run_granfault(bare, steps, threads, every)
    # physics check over the first 2000 steps: the same state in, the same motion out
    _, ours, _ = run_granfault(fault, 2000, 1, every)
    k = min(len(ours), len(lmp_traj) - 1)
    lmp = lmp_traj[1:k + 1]
    x0_l, x0_g = lmp_traj[0, 0], fault.body(TOP).pos[0]
    out["max_dz_plate"] = float(np.abs((ours[:k, 1] - fault.body(TOP).pos[2]) - (lmp[:, 1] - lmp_traj[0, 1])).max())
    out["max_dx_plate"] = float(np.abs((ours[:k, 0] - x0_g) - (lmp[:, 0] - x0_l)).max())
    out["contacts_granfault"] = float(ours[k - 1, 2])
    out["contacts_lammps"] = float(lmp[-1, 2])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=float, nargs="+", default=[10.0, 20.0], help="box sizes L (default 10 20)")
    ap.add_argument("--width", type=float, default=10.0)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--law", choices=LAWS, default="hooke", help="contact law (default hooke)")
    ap.add_argument("--out", default="benches/results")
    args = ap.parse_args(argv)
    rows = []
    for L in args.sizes:
        params = FaultParams(lx=L, ly=L, width=args.width, law=args.law)
        print(f"preparing L = {L} ...", file=sys.stderr, flush=True)
        prepared = gf.Fault.from_params(params, threads=2)
        fault, gamma = lammps_equivalent(prepared)
        bare, _ = lammps_equivalent(prepared, track_energy=False)
        with tempfile.TemporaryDirectory() as tmp:
            rows.append({"L": L, **compare(fault, bare, gamma, args.steps, Path(tmp), every=100)})
    lines = [f"# fault at the paper defaults, {args.law} contacts, {args.steps} steps, "
             f"{cpu_description()}, "
             f"{time.strftime('%Y-%m-%d %H:%M')}",
             "# particle-steps/s (all spheres); gf: energy books on, bare: off (like LAMMPS); ratios to LAMMPS "
             "with as many ranks as threads; steal%: share of the machine's CPU time the hypervisor took during "
             "the run (a 2-thread run with much stolen does not measure two cores)",
             f"{'L':>4} {'grains':>7} {'spheres':>8} {'LAMMPS 1':>10} {'LAMMPS 2':>10} {'gf 1':>10} {'gf 2':>10} "
             f"{'bare 1':>10} {'bare 2':>10} {'gf1/L1':>7} {'gf2/L2':>7} {'bare1/L1':>8} {'bare2/L2':>8} "
             f"{'gf2/gf1':>7} {'|dz|max':>8} {'|dx|max':>8} {'contacts gf/lmp':>16}  steal% L1/L2/gf1/gf2  "
             f"isa gf1/gf2"]
    for r in rows:
        lines.append(f"{r['L']:4.0f} {r['N_grains']:7d} {r['N_spheres']:8d} "
                     f"{r['lammps_1']:10.3e} {r['lammps_2']:10.3e} "
                     f"{r['granfault_1']:10.3e} {r['granfault_2']:10.3e} {r['bare_1']:10.3e} {r['bare_2']:10.3e} "
                     f"{r['granfault_1'] / r['lammps_1']:7.2f} {r['granfault_2'] / r['lammps_2']:7.2f} "
                     f"{r['bare_1'] / r['lammps_1']:8.2f} {r['bare_2'] / r['lammps_2']:8.2f} "
                     f"{r['granfault_2'] / r['granfault_1']:7.2f} {r['max_dz_plate']:8.1e} {r['max_dx_plate']:8.1e} "
                     f"{r['contacts_granfault']:7.0f}/{r['contacts_lammps']:<7.0f}  "
                     + "/".join(f"{r[k]:.0f}" for k in ("steal_lammps_1", "steal_lammps_2",
                                                          "steal_granfault_1", "steal_granfault_2"))
                     + f"  {r['isa_1']}/{r['isa_2']}")
    text = "\n".join(lines)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = "fault_vs_lammps.txt" if args.law == "hooke" else f"fault_vs_lammps_{args.law}.txt"
    (out / name).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
