"""The ω_max-against-ω_AF series of the review's Fig. 9 bottom: faults of several W and k_n.

:func:`series_params` gives the faults (the W series at the base k_n, the k_n series at the base
W: W ∈ {5, 7, 10, 20} d and k_n ∈ {0.1, 1, 4, 10} × 2000 P0 d, seven distinct faults);
:func:`run_series` prepares and drives each to ``until`` in its own run directory;
``granfault scan omega-max OUT`` (:func:`cmd_scan_omega_max`) does both, then runs the response
scan of each fault over its large slips (``granfault scan response DIRS --slips large``, the ω
grid around that fault's measured ω_AF) and draws ω_max against ω_AF (Eq. 4.1 with ρ = 6/π and
the measured gap, and the measured ringing).

**Choice:** the time step follows the contact time, dt = dt_base · min(1, sqrt(k_ref/k_n)), so a
contact keeps at least as many steps as on the paper fault (k_n = 20 000 has dt = 0.00158).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from granfault.errors import GranfaultError, InvalidParameterError

__all__ = ["SERIES_KN_FACTORS", "SERIES_WIDTHS", "cmd_scan_omega_max", "run_dir_name", "run_series",
           "series_params"]

#: The review's series (Fig. 9 bottom).
SERIES_WIDTHS = (5.0, 7.0, 10.0, 20.0)
SERIES_KN_FACTORS = (0.1, 1.0, 4.0, 10.0)


def series_params(base, *, widths: Sequence[float] = SERIES_WIDTHS,
                  kn_factors: Sequence[float] = SERIES_KN_FACTORS, kn_ref: float = 2000.0,
                  seeds: Sequence[int] | None = None) -> list:
    """FaultParams of the series: W ∈ ``widths`` at k_n = ``kn_ref``, and k_n ∈ ``kn_factors`` × ``kn_ref``
    at the base W; duplicates once; one per seed (default: the base's seed)."""
    combos: list[tuple[float, float]] = [(float(w), float(kn_ref)) for w in widths]
    combos += [(float(base.width), float(f) * kn_ref) for f in kn_factors]
    out, seen = [], set()
    for w, kn in combos:
        if (w, kn) in seen:
            continue
        seen.add((w, kn))
        if not (w > 0 and kn > 0):
            raise InvalidParameterError(f"invalid parameter `widths`/`kn_factors`: W = {w}, k_n = {kn}")
        dt = base.dt * min(1.0, math.sqrt(kn_ref / kn))
        for s in (seeds if seeds is not None else [base.seed]):
            p = replace(base, width=w, kn=kn, dt=dt, seed=int(s))
            p.validate()
            out.append(p)
    return out


def run_dir_name(p) -> str:
    return f"W{p.width:g}_kn{p.kn:g}_seed{p.seed}"


def run_series(out: str | Path, params: Sequence, *, until: float, threads: int = 2,
               progress: bool = True) -> list[Path]:
    """Prepare and drive every fault of ``params`` to ``until`` in ``out/<run_dir_name>``
    (a run directory as ``granfault run fault`` writes it). A directory already finished at
    ``until`` or later is kept as it is."""
    from granfault.cli import rundir
    from granfault.fault import cli as fault_cli
    from granfault.fault.scene import Fault

    out = Path(out)
    dirs = []
    for p in params:
        d = out / run_dir_name(p)
        if (d / rundir.RUN_JSON).is_file():
            _, old = rundir.read_run(d)
            if old.get("status") == "done" and float(old.get("time", 0)) >= until - 1e-9:
                dirs.append(d)
                continue
            raise InvalidParameterError(f"invalid parameter `OUT`: {d} exists but is not finished at t = {until}; "
                                        f"resume it with `granfault resume {d} --until {until}` or remove it")
        d = rundir.create(d)
        if progress:
            print(f"granfault: {d.name}: preparing and running to t = {until:g} ...", flush=True)
        f = Fault.from_params(p, threads=threads)
        info: dict[str, Any] = {"scene": "fault", "preset": "series", "params": asdict(p), "until": until,
                                "preparation": f.preparation, "status": "running"}
        # the run directory of `granfault run fault`: atomic checkpoints, signals, the slip catalogue
        with rundir.SignalGuard() as guard:
            rc = fault_cli._drive(f, d, info, argparse.Namespace(quiet=True, checkpoint=60.0), guard)
        if rc != 0:
            raise GranfaultError(f"the series run in {d} stopped ({info['status']}); "
                                 f"`granfault resume {d}` continues it, then run the series again")
        dirs.append(d)
    return dirs


def cmd_scan_omega_max(args: argparse.Namespace) -> int:
    from granfault.cli import main
    from granfault.fault.cli import PRESETS
    from granfault.fault.scene import FaultParams
    from granfault.replicas.cli import parse_values

    base = FaultParams(**PRESETS[args.preset]["params"])
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    params = series_params(base, widths=parse_values(args.widths, "--widths"),
                           kn_factors=parse_values(args.kn_factors, "--kn-factors"), seeds=seeds)
    out = Path(args.out_dir)
    dirs = run_series(out, params, until=args.until, threads=max(args.threads, args.processes),
                      progress=not args.quiet)
    tables = []
    by_fault: dict[tuple[float, float], list[Path]] = {}
    for p, d in zip(params, dirs):
        by_fault.setdefault((p.width, p.kn), []).append(d)
    for (w, kn), ds in by_fault.items():
        table = out / "scans" / f"response_W{w:g}_kn{kn:g}.parquet"
        tables.append(table)
        if table.is_file():
            continue
        argv = ["scan", "response", *map(str, ds), "--slips", "large", "--leads", args.leads, "--alphas", args.alphas,
                "--kinds", args.kinds, "--taus", args.taus, "--omegas", "auto", "--threads", str(args.threads),
                "--processes", str(args.processes), "--out", str(table)]
        if args.max_slips is not None:
            argv += ["--max-slips", str(args.max_slips)]
        if args.quiet:
            argv.append("--quiet")
        if main(argv) != 0:
            # e.g. no large slip of this fault fits the leads: the others are still scanned
            print(f"granfault: WARNING: no response scan for W = {w:g}, k_n = {kn:g} (see the message above); "
                  "it is left out of the figure", flush=True)
            tables.pop()
    if not tables:
        raise GranfaultError("no fault of the series could be scanned; run them longer (--until)")
    return main(["figure", "omega-max", *map(str, tables), "--out", str(out / "omega_max.png")])


def register(kinds: argparse._SubParsersAction) -> None:
    o = kinds.add_parser("omega-max", help="ω_max against ω_AF over the W and k_n series (Fig. 9 bottom)")
    o.add_argument("out_dir", metavar="OUT", help="directory for the series' run directories, scans and figure")
    o.add_argument("--preset", default="quick", help="base fault preset (default quick: 10 × 10, W = 10, k_n = 2000)")
    o.add_argument("--widths", default="5,7,10,20", help="W series at k_n = 2000 (default 5,7,10,20)")
    o.add_argument("--kn-factors", default="0.1,1,4,10", help="k_n / 2000 series at the base W (default 0.1,1,4,10)")
    o.add_argument("--seeds", default="1,2", help="seeds of each fault (default 1,2)")
    o.add_argument("--until", type=float, required=True, help="run length of each fault")
    o.add_argument("--leads", default="1:40:12", help="leads t_s − t (default 1:40:12)")
    o.add_argument("--alphas", default="0.01", help="α, within the linear regime (default 0.01)")
    o.add_argument("--kinds", default="P+,P-,sigma+,sigma-")
    o.add_argument("--taus", default="10")
    o.add_argument("--max-slips", type=int, default=None, help="at most this many large slips per run")
    o.add_argument("--threads", type=int, default=2, help="engine threads per task (default 2)")
    o.add_argument("--processes", type=int, default=1, help="local worker processes (default 1: in this process)")
    o.add_argument("--quiet", action="store_true")
    o.set_defaults(func=cmd_scan_omega_max)
