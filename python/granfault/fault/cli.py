"""``granfault run fault`` and ``granfault resume``: the main job of the package.

A run prepares a fault (or loads it), drives it to ``--until`` with a progress line, checkpoints
state and time series every ``--checkpoint`` wall seconds, and at the end writes the slip
catalogue, the Gutenberg–Richter table and the figures. ``granfault resume DIR`` continues from
the last checkpoint bit for bit as if the run had never stopped.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from granfault.cli import rundir
from granfault.cli.options import preset, say
from granfault.errors import InvalidParameterError

__all__ = ["PRESETS", "cmd_resume", "cmd_run_fault", "register_cli"]

#: Presets: fault parameters and the default end time.
PRESETS: dict[str, dict[str, Any]] = {
    # a few minutes on 2 cores: the review's geometry with the spring pre-stretched near the
    # friction threshold, so the first large slip comes after ~1000 instead of ~2000 time units
    # (thinner gouges, W <= 6, lock up after one or two slips between these rough plates)
    "quick": {"params": {"lx": 10.0, "ly": 10.0, "width": 10.0, "prestretch": 0.9}, "until": 4000.0},
    # the review's fault (W ≈ 10, 10 × 10); large slips recur every ~2000 time units
    "paper": {"params": {"lx": 10.0, "ly": 10.0, "width": 10.0}, "until": 20000.0},
}


def register_cli(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="run a scene")
    scenes = run.add_subparsers(dest="scene", required=True, metavar="SCENE")
    f = scenes.add_parser("fault", help="the granular fault under spring drive (stick-slip)")
    f.add_argument("--preset", default="quick", help=f"one of {sorted(PRESETS)} (default quick)")
    f.add_argument("--until", type=float, default=None, help="end time (default: the preset's)")
    f.add_argument("--seed", type=int, default=0, help="seed of the preparation (default 0)")
    f.add_argument("--out", required=True, help="output directory (new or empty)")
    f.add_argument("--threads", type=int, default=2, help="worker threads (default 2)")
    f.add_argument("--checkpoint", type=float, default=60.0, help="wall seconds between checkpoints")
    f.add_argument("--quiet", action="store_true", help="no progress line")
    f.set_defaults(func=cmd_run_fault)

    r = sub.add_parser("resume", help="continue a run directory from its last checkpoint")
    r.add_argument("dir", help="run directory written by `granfault run`")
    r.add_argument("--until", type=float, default=None, help="new end time (default: the run's)")
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--checkpoint", type=float, default=60.0)
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=cmd_resume)


def cmd_run_fault(args: argparse.Namespace) -> int:
    from granfault.fault.scene import Fault, FaultParams

    chosen = preset(PRESETS, args.preset)
    until = chosen["until"] if args.until is None else args.until
    if not until > 0:
        raise InvalidParameterError(f"invalid parameter `--until`: must be > 0, got {until}")
    params = replace(FaultParams(**chosen["params"]), seed=args.seed)
    params.validate()
    out = rundir.create(args.out)
    say(args, f"granfault: preparing the fault ({args.preset}, seed {args.seed}) in {out} ...")
    t0 = time.perf_counter()
    fault = Fault.from_params(params, threads=args.threads)
    say(args, f"granfault: prepared {fault.n_particles} grains + {fault.n_spheres - fault.n_particles} plate "
               f"spheres in {time.perf_counter() - t0:.1f} s (glued: {fault.preparation['glued_bottom']} bottom, "
               f"{fault.preparation['glued_top']} top)")
    run_info = {"scene": "fault", "preset": args.preset, "params": asdict(params), "until": until,
                "preparation": fault.preparation, "status": "running"}
    return _drive(fault, out, run_info, args)


def cmd_resume(args: argparse.Namespace) -> int:
    from granfault.fault.scene import Fault, params_from_dict
    from granfault.tables import read_parquet

    out, info = rundir.read_run(args.dir)
    if info.get("scene") != "fault":
        raise InvalidParameterError(f"invalid parameter `DIR`: scene {info.get('scene')!r} cannot be resumed here")
    if args.until is not None:
        info["until"] = args.until
    series = None
    ts_path = out / "timeseries.parquet"
    if ts_path.is_file():
        series, _ = read_parquet(ts_path)
    fault = Fault.restore((out / rundir.STATE).read_bytes(), params_from_dict(info["params"]),
                          info["preparation"], series=series, threads=args.threads)
    say(args, f"granfault: resuming {out} at t = {fault.time:.1f} (step {fault.step})")
    info["status"] = "running"
    return _drive(fault, out, info, args)



def _checkpoint(fault, out: Path, info: dict[str, Any]) -> None:
    from granfault.tables import write_parquet

    # the series and the state describe the same instant: a resume continues exactly
    write_parquet(fault.timeseries(), out / "timeseries.parquet", kind="timeseries", metadata=fault.metadata())
    fault.save(out / rundir.STATE)
    info["time"], info["step"] = fault.time, fault.step
    rundir.write_json(out / rundir.RUN_JSON, info)


def _drive(fault, out: Path, info: dict[str, Any], args: argparse.Namespace) -> int:
    from granfault.cli.progress import Progress
    from granfault.errors import InstabilityError, Interrupted

    until = float(info["until"])
    bar = Progress(until, enabled=not args.quiet)
    steps0, wall0 = fault.step, time.perf_counter()
    last_ck = time.perf_counter()
    n_slips = 0
    _checkpoint(fault, out, info)
    chunk = max(1.0, 2e6 * fault.dt / fault.n_spheres) * 10  # ~0.5 s of simulated work per update
    try:
        while fault.time < until - 1e-9:
            fault.run(until=min(until, fault.time + chunk))
            if time.perf_counter() - last_ck > args.checkpoint:
                _checkpoint(fault, out, info)
                last_ck = time.perf_counter()
                n_slips = len(fault.slips())
            err = fault.error_indicators()
            bar.update(fault.time, steps=fault.step - steps0, particles=fault.n_spheres,
                       extra=f"slips {n_slips} | energy residual {err.energy_residual_relative:.1e} | "
                             f"max overlap {err.max_overlap:.1e}")
    except Interrupted:
        _checkpoint(fault, out, info)
        bar.close(f"granfault: interrupted at t = {fault.time:.1f}; `granfault resume {out}` continues")
        return 130
    except InstabilityError as exc:
        info["status"] = f"unstable: {exc}"
        _checkpoint(fault, out, info)
        bar.close(f"granfault: {exc}")
        return 3
    wall = time.perf_counter() - wall0
    _checkpoint(fault, out, info)
    figures = _finish(fault, out)
    info["status"] = "done"
    info["wall_seconds_last_leg"] = wall
    info["error_indicators"] = asdict(fault.error_indicators())
    rundir.write_json(out / rundir.RUN_JSON, info)
    slips = fault.slips()
    n_large = int((slips["kind"] == "large").sum()) if len(slips) else 0
    bar.close(f"granfault: t = {fault.time:.1f} in {wall:.1f} s; {len(slips)} slips ({n_large} large); "
              f"tables and {len(figures)} figures in {out}")
    return 0


def _finish(fault, out: Path) -> list[Path]:
    """Slip catalogue, Gutenberg–Richter table and figures of a finished (or stopped) run."""
    from granfault.fault.gutenberg import gutenberg_richter
    from granfault.fault.plots import fault_figures
    from granfault.fault.slips import slip_criterion
    from granfault.tables import write_parquet

    ts = fault.timeseries()
    slips = fault.slips()
    meta = fault.metadata()
    crit = slip_criterion(drive_velocity=fault.params.v_drive if fault.params.v_drive > 0 else 0.01).as_dict()
    write_parquet(slips, out / "slips.parquet", kind="slips", metadata={**meta, "criterion": crit})
    gr = gutenberg_richter(slips)
    write_parquet(gr.distribution, out / "gutenberg.parquet", kind="gutenberg_richter",
                  metadata={**meta, "summary": gr.table().to_dicts()})
    return fault_figures(ts, slips, out / "figures")
