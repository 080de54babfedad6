"""Figures of docs/performance.md from the bench baselines in benches/results.

    python benches/plot_perf.py [--step benches/results/step.txt ...]
                                [--replicas benches/results/replicas.txt]
                                [--out docs/performance]

- ``scaling.png``: ns per particle-step (wall) against the number of grains, 1 and 2 threads,
  frictional and frictionless (from `cargo bench --bench step` tables; with several, the best
  of them per point, as the other tables of the notes);
- ``replica_cost.png``: wall seconds of one τ = 10 replica of the quick fault in granfault (1 and
  2 threads, `run_many`) and in LAMMPS (a process reading the saved state), and the cost of
  branching (from `benches/replicas.py --lammps`).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def step_rows(path: Path) -> list[tuple[int, str, int, float]]:
    """(grains, variant, threads, ns per particle-step) of every row of a step-bench table."""
    rows = []
    for line in path.read_text().splitlines():
        m = re.match(r"\s+(\d+)\s+\d+\s+(\S+)\s+(\d)\s+\S+\s+([\d.]+)\s", line)
        if m:
            rows.append((int(m.group(1)), m.group(2), int(m.group(3)), float(m.group(4))))
    return rows


def replica_numbers(path: Path) -> dict[str, float]:
    """Replica rates, step and branch costs, LAMMPS replica seconds from `replicas.py` output."""
    text = path.read_text()
    get = lambda pat: float(re.search(pat, text).group(1))  # noqa: E731
    return {"rate1": get(r"threads = 1: .*?-> ([\d.]+) replicas/s"),
            "rate2": get(r"threads = 2: .*?-> ([\d.]+) replicas/s"),
            "branch_steps": get(r"branch .*?= ([\d.]+) steps"),
            "step_ms": get(r"one time step \(1 thread\): ([\d.]+) ms"),
            "lammps_s": get(r"LAMMPS replica .*?: ([\d.]+) s")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--step", nargs="+", default=["benches/results/step.txt"])
    ap.add_argument("--replicas", default="benches/results/replicas.txt")
    ap.add_argument("--out", default="docs/performance")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    best: dict[tuple[int, str, int], float] = {}
    for path in args.step:
        for g, v, t, ns in step_rows(Path(path)):
            best[g, v, t] = min(ns, best.get((g, v, t), float("inf")))
    rows = [(g, v, t, ns) for (g, v, t), ns in best.items()]
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for variant, marker in (("frictional", "o"), ("frictionless", "s")):
        for threads, ls in ((1, "-"), (2, "--")):
            pts = sorted((g, ns) for g, v, t, ns in rows if v == variant and t == threads)
            if pts:
                ax.plot(*zip(*pts), marker=marker, ls=ls, label=f"{variant}, {threads} thread{'s' * (threads > 1)}")
    ax.set_xscale("log")
    ax.set_xlabel("grains")
    ax.set_ylabel("ns per particle-step (wall)")
    ax.set_ylim(bottom=0)
    ax.set_title("cargo bench --bench step: cost per particle-step over N", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=110)

    r = replica_numbers(Path(args.replicas))
    labels = ["granfault\n1 thread", "granfault\n2 threads", "LAMMPS\n1 rank"]
    secs = [1 / r["rate1"], 1 / r["rate2"], r["lammps_s"]]
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    bars = ax.bar(labels, secs, color=["C0", "C0", "C3"])
    for b, s in zip(bars, secs):
        ax.text(b.get_x() + b.get_width() / 2, s, f"{s * 1e3:.0f} ms", ha="center", va="bottom", fontsize=8)
    ax.set_ylabel("wall seconds per τ = 10 replica (2000 steps)")
    ax.set_title(f"replica cost, quick fault; branching = {r['branch_steps']:.2f} time steps "
                 f"({r['branch_steps'] * r['step_ms']:.3f} ms)", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "replica_cost.png", dpi=110)
    print(f"wrote {out / 'scaling.png'} and {out / 'replica_cost.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
