"""Memory of long `granfault run fault` runs: peak resident memory against the run length, and the
recorder's footprint per recorded row.

    python benches/long_run_memory.py [--cases 1000:1,4000:1,8000:1,8000:4] [--checkpoint 0]

The fault is the tests' tiny one (5 × 5 box, W = 3, short preparation, seed 0; 186 spheres,
dt = 5e-3). Each case is ``UNTIL:RECORD_EVERY``; recording every step (200 rows per time unit
instead of the default 10) makes a run of seconds hold as many rows as one 20 times longer at the
default interval.

1. For each case, ``granfault run fault --until UNTIL --checkpoint C`` of the fault with that
   ``record_every``, in a fresh child process (tables and figures included); the child prints its
   peak resident memory (VmHWM of /proc/self/status) and the largest time-series part (the rows
   of one checkpoint interval). Memory flat in the run length: the same VmHWM for every UNTIL at
   one ``record_every``; the VmHWM difference between two ``record_every`` at one UNTIL, over the
   difference of their interval rows, is what a row of a checkpoint interval costs at its peak.
2. The footprint per row, in one process: the engine's recorder (resident memory before and after
   recording 200 000 rows without draining them, over the rows) and the time-series frame those
   rows become (polars ``estimated_size`` over the rows), for all recorder groups and for
   ``plate`` alone.

Prints Markdown tables; Linux only (/proc).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

#: The tests' tiny fault (tests/conftest.py: TINY_FAULT), seed 0 as the tiny preset of the tests.
TINY = dict(lx=5.0, ly=5.0, width=3.0, compress_time=10.0, thermalize_time=10.0, relax_time=10.0,
            kick_interval=5.0)

CHILD = """
import json, sys
import granfault.fault.cli as c
from granfault.cli import main
params = json.loads(sys.argv[1])
c.PRESETS["mem"] = {"params": params, "until": 1.0}
rc = main(sys.argv[3:])
status = dict(line.split(":", 1) for line in open("/proc/self/status") if ":" in line)
parts = json.load(open(sys.argv[2] + "/manifest.json"))["parts"]
print(json.dumps({"rc": rc, "VmHWM_kB": int(status["VmHWM"].split()[0]), "rows": sum(p["rows"] for p in parts),
                  "interval_rows": max(p["rows"] for p in parts)}))
"""


def _status_kb(key: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def run_length(until: float, record_every: int, checkpoint: float) -> dict:
    """Peak memory of `granfault run fault --until until` (``record_every``) in a child process."""
    params = {**TINY, "record_every": record_every}
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["run", "fault", "--preset", "mem", "--until", str(until), "--out", f"{tmp}/run", "--quiet",
                "--threads", "1", "--checkpoint", str(checkpoint)]
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", CHILD, json.dumps(params), f"{tmp}/run", *argv],
                              capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "wall_s": wall}


def footprint(groups: tuple[str, ...], rows: int = 200_000) -> dict:
    """Bytes per row of the engine's recorder and of the time-series frame (``record=groups``)."""
    import granfault as gf

    f = gf.Fault(**TINY, seed=0, record=groups, record_every=1)
    f.timeseries()
    before = _status_kb("VmRSS")
    f.steps(rows)
    engine = (_status_kb("VmRSS") - before) * 1024 / rows
    frame = f.timeseries()
    return {"groups": "+".join(groups), "engine_B_per_row": engine, "frame_B_per_row": frame.estimated_size() / rows,
            "columns": frame.width, "engine_names": len(f._recorded_names())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="1000:1,4000:1,8000:1,8000:4",
                    help="UNTIL:RECORD_EVERY, comma separated (default 1000:1,4000:1,8000:1,8000:4)")
    ap.add_argument("--checkpoint", type=float, default=0.0, help="wall seconds between checkpoints (default 0)")
    args = ap.parse_args()
    print(f"# benches/long_run_memory.py --cases {args.cases} --checkpoint {args.checkpoint:g}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cpus")
    print("| until | record_every | rows | rows per interval | VmHWM (MiB) | wall (s) |")
    print("|---|---|---|---|---|---|")
    for case in args.cases.split(","):
        until, every = case.split(":")
        r = run_length(float(until), int(every), args.checkpoint)
        assert r["rc"] == 0, r
        print(f"| {until} | {every} | {r['rows']} | {r['interval_rows']} | {r['VmHWM_kB'] / 1024:.1f} | "
              f"{r['wall_s']:.1f} |")
    print()
    print("| recorder groups | engine names | engine recorder (B/row) | frame columns | frame (B/row) |")
    print("|---|---|---|---|---|")
    for groups in (("plate", "energy", "contacts", "guard"), ("plate",)):
        r = footprint(groups)
        print(f"| {r['groups']} | {r['engine_names']} | {r['engine_B_per_row']:.0f} | {r['columns']} | "
              f"{r['frame_B_per_row']:.0f} |")


if __name__ == "__main__":
    main()
