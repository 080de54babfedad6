"""Speed that wall time on a shared VM cannot show: the instruction sets side by side, and the
cost per particle-step and the 2-thread speed-up in counts that stolen time does not move.

    python benches/counters.py --states DIR [--isa-rounds 5] [--work 2e7]
                               [--cachegrind] [--cpu-clock] [--out benches/results/counters.txt]

``DIR`` holds saved fault states ``*.gfs`` (a fault run's ``state/<generation>.gfs``, or
``GRANFAULT_PROFILE_SAVE=fault-L40.gfs GRANFAULT_PROFILE=40,10,1 cargo bench --bench
profile_step``). Every measurement is one ``profile_step`` process (``cargo bench --bench
profile_step``; built first) started from such a state:

- **ISA table** (default): each instruction set the CPU runs, forced by ``GRANFAULT_ISA``, on
  every state, about ``--work`` particle-steps on 1 thread, the versions alternated over
  ``--isa-rounds`` rounds. Wall and CPU particle-steps/s, median and range; the state fingerprints must agree
  (the same bits). Also the engine's own choice (``GRANFAULT_ISA`` unset) and what it picked.
- **cachegrind** (``--cachegrind``): instructions and simulated cache misses per particle-step,
  1 thread, AVX2 and baseline (valgrind runs no AVX-512), from the difference of two runs of
  ``n1`` and ``n2`` steps (so loading and warm-up cancel). LL misses × 64 B are the bytes the
  step streams from memory. The caches are simulated as this host's (48 KiB L1d, 32 MiB LL;
  ``--ll-bytes 1048576`` simulates its 1 MiB L2 as the last level instead).
- **CPU clock** (``--cpu-clock``): 1 and 2 threads, each thread's CPU time (the
  ``parallel::cpu_clock`` profile): per step the serial part, the shares and the critical path
  (serial + the longest share of each section). 1-thread CPU over the 2-thread critical path is
  the speed-up the step allows when no thread waits for a core; the wall speed-up is beside it.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

from granfault.host import host_description

ROOT = Path(__file__).resolve().parents[1]
PS_RE = re.compile(r"(\d+) spheres, (\d+) steps, (\d+) thr, \S+: ([\d.e+]+) particle-steps/s wall, ([\d.e+]+) per CPU")
CLOCK_RE = re.compile(r"cpu-clock profile per step \(us\): caller ([\d.]+), serial ([\d.]+), shares ([\d.]+) "
                      r"\(all threads\), critical path ([\d.]+), sections ([\d.]+); (\d+) fallbacks")


def build() -> Path:
    out = subprocess.run(["cargo", "bench", "--bench", "profile_step", "--no-run", "--message-format=json"],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    exe = [m.group(1) for m in re.finditer(r'"executable":"([^"]+profile_step[^"]*)"', out)]
    if not exe:
        sys.exit("cargo built no profile_step executable")
    return Path(exe[-1])


def run(exe: Path, state: Path, steps: int, threads: int, isa: str | None, *, warm: int = 300,
        wrap: list[str] | None = None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "GRANFAULT_ISA"}
    env.update(GRANFAULT_PROFILE_STATE=str(state), GRANFAULT_PROFILE=f"10,{steps},{threads},frictional",
               GRANFAULT_PROFILE_WARM=str(warm))
    if isa:
        env["GRANFAULT_ISA"] = isa
    p = subprocess.run([*(wrap or []), str(exe)], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"profile_step failed on {state} ({isa}, {threads} threads):\n{p.stderr[-2000:]}")
    return p.stdout + p.stderr


def fingerprint(text: str) -> str:
    m = re.search(r"state fingerprint ([0-9a-f]+)", text)
    return m.group(1) if m else "?"


def steps_for(state: Path, work: float) -> int:
    """Steps of about ``work`` particle-steps from ``state`` (a snapshot holds ~200 B per sphere)."""
    return max(200, int(work / (state.stat().st_size / 200)))


def isa_table(exe: Path, states: list[Path], rounds: int, work: float) -> list[str]:
    from granfault import _core, instruction_sets

    lines = [f"## Instruction sets, 1 thread, about {work:.0e} particle-steps per run, {rounds} rounds alternated",
             "", "| state | spheres | version | wall particle-steps/s: median (min–max) | per CPU-second: median | "
                 "ratio to avx2 (median of the rounds' ratios) | fingerprint |", "|---|---|---|---|---|---|---|"]
    versions = [*instruction_sets(), None]
    # the engine's own choice times its first steps in the warm-up (profile_step adds them):
    # the forced versions warm up as long, so that every run ends on the same step and state
    trial = _core.instruction_set_trial_steps()
    for st in states:
        rec: dict[str | None, list[tuple[float, float, str]]] = {v: [] for v in versions}
        picked: list[str] = []
        n = 0
        for _ in range(rounds):
            for v in versions:
                out = run(exe, st, steps_for(st, work), 1, v, warm=300 if v is None else 300 + trial)
                m = PS_RE.search(out)
                assert m, out
                n = int(m.group(1))
                rec[v].append((float(m.group(4)), float(m.group(5)), fingerprint(out)))
                if v is None:
                    c = re.search(r"instruction set (\S+) \((\w+)", out)
                    picked.append(c.group(1) if c else "?")
        prints = {r[2] for rs in rec.values() for r in rs}
        for v in versions:
            wall = [r[0] for r in rec[v]]
            cpu = [r[1] for r in rec[v]]
            ratio = ("—" if "avx2" not in rec else
                     f"{statistics.median(a[0] / b[0] for a, b in zip(rec[v], rec['avx2'])):.3f}")
            name = v or f"auto (picked {', '.join(picked)})"
            spread = f"{statistics.median(wall):.3e} ({min(wall):.2e}–{max(wall):.2e})"
            same = "same" if len(prints) == 1 else "DIFFER"
            lines.append(f"| {st.stem} | {n} | {name} | {spread} | {statistics.median(cpu):.3e} | {ratio} | {same} |")
        print("\n".join(lines[-len(versions):]), flush=True)
    return lines


def cachegrind(exe: Path, states: list[Path], n1: int, n2: int, ll_bytes: int, isas: list[str]) -> list[str]:
    lines = [f"## cachegrind, 1 thread: per particle-step, from runs of {n1} and {n2} steps; "
             f"last level simulated as {ll_bytes / 2**20:g} MiB, 16-way",
             "", "| state | spheres | version | instructions | D1 misses | LL misses "
                 "| bytes from memory (LL misses × 64) |",
             "|---|---|---|---|---|---|---|"]
    caches = ["--I1=32768,8,64", "--D1=49152,12,64", f"--LL={ll_bytes},16,64"]
    for st in states:
        for v in isas:
            counts = []
            n = 0
            for steps in (n1, n2):
                out_file = Path(f"/tmp/cg.{os.getpid()}.out")
                text = run(exe, st, steps, 1, v, warm=20,
                           wrap=["valgrind", "--tool=cachegrind", "--cache-sim=yes", *caches,
                                 f"--cachegrind-out-file={out_file}"])
                n = int(PS_RE.search(text).group(1))

                def count(label: str, text: str = text) -> int:
                    return int(re.search(rf"{label}:\s+([\d,]+)", text).group(1).replace(",", ""))

                counts.append((count("I   refs"), count("D1  misses"), count("LL misses")))
                out_file.unlink(missing_ok=True)
            per = [(b - a) / (n * (n2 - n1)) for a, b in zip(*counts)]
            lines.append(f"| {st.stem} | {n} | {v} | {per[0]:.0f} | {per[1]:.1f} | {per[2]:.2f} | {64 * per[2]:.0f} |")
            print(lines[-1], flush=True)
    return lines


def cpu_clock(exe: Path, states: list[Path], work: float, rounds: int) -> list[str]:
    lines = ["## CPU clocks: 1 and 2 threads (the best isa), per step", "",
             "| state | spheres | 1 thread: CPU ns per particle-step | 2 threads: serial µs | shares µs (both threads) "
             "| critical path µs | 1-thread CPU / critical path | split overhead (shares + serial) / 1-thread | "
             "wall speed-up 2/1 | fallbacks |", "|---|---|---|---|---|---|---|---|---|---|"]
    for st in states:
        rows: dict[int, list[tuple[float, ...]]] = {1: [], 2: []}
        n = 0
        for _ in range(rounds):
            for t in (1, 2):
                out = run(exe, st, steps_for(st, work), t, None)
                m, c = PS_RE.search(out), CLOCK_RE.search(out)
                assert m and c, out
                n = int(m.group(1))
                rows[t].append((float(m.group(4)), *map(float, c.groups())))
        med = {t: [statistics.median(r[k] for r in rows[t]) for k in range(len(rows[t][0]))] for t in rows}
        one, two = med[1], med[2]
        t1 = one[1]  # 1 thread: the caller's CPU µs per step is the whole step
        lines.append(f"| {st.stem} | {n} | {1e3 * t1 / n:.1f} | {two[2]:.1f} | {two[3]:.1f} | {two[4]:.1f} | "
                     f"{t1 / two[4]:.2f} | {(two[3] + two[2]) / t1:.2f} | {two[0] / one[0]:.2f} | "
                     f"{int(sum(r[6] for r in rows[2]))} |")
        print(lines[-1], flush=True)
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", required=True, type=Path)
    ap.add_argument("--isa-rounds", type=int, default=5)
    ap.add_argument("--work", type=float, default=2e7, help="particle-steps per timed run (default 2e7)")
    ap.add_argument("--no-isa", action="store_true", help="skip the ISA table")
    ap.add_argument("--cachegrind", action="store_true")
    ap.add_argument("--ll-bytes", type=int, default=32 * 2**20,
                    help="simulated last-level cache, bytes (default this host's L3, 32 MiB; 1 MiB: its L2)")
    ap.add_argument("--cg-isas", nargs="+", default=["avx2", "base"])
    ap.add_argument("--cpu-clock", action="store_true")
    ap.add_argument("--clock-rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "benches" / "results" / "counters.txt")
    a = ap.parse_args()
    states = sorted(a.states.glob("*.gfs"), key=lambda p: p.stat().st_size)
    if not states:
        sys.exit(f"no *.gfs in {a.states}")
    exe = build()
    lines = [f"# counters.py on {host_description()}", ""]
    if not a.no_isa:
        lines += isa_table(exe, states, a.isa_rounds, a.work) + [""]
    if a.cachegrind:
        lines += cachegrind(exe, states, 40, 140, a.ll_bytes, a.cg_isas) + [""]
    if a.cpu_clock:
        lines += cpu_clock(exe, states, a.work, a.clock_rounds)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(f"written {a.out}")


if __name__ == "__main__":
    main()
