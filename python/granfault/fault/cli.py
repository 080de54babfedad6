"""``granfault run fault`` and ``granfault resume``: the main job of the package.

A run prepares a fault (or loads it), drives it to ``--until`` with a progress line, checkpoints
state, time series and the slips settled so far every ``--checkpoint`` wall seconds, and at the
end writes the slip catalogue, the Gutenberg–Richter table and the figures. ``granfault resume
DIR`` continues from the last checkpoint bit for bit as if the run had never stopped.

Memory does not grow with the run: after each checkpoint the fault keeps only the rows the next
slip detection needs (:func:`granfault.fault.slips.settled_slips`: the open slip and the quiet
stretch after the last one); the engine's recorder holds the rows of one checkpoint interval, and
the figures draw at most :data:`FIGURE_ROWS` rows of the stored series (docs/reliability.md).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import polars as pl

from granfault import checks
from granfault.checks import count_option, float_option
from granfault.cli import rundir
from granfault.cli.options import preset, say
from granfault.errors import InvalidParameterError
from granfault.fault.slips import SlipCriterion, settled_slips, slip_criterion

__all__ = ["FIGURE_ROWS", "PRESETS", "cmd_resume", "cmd_run_fault", "parse_overrides", "register_cli"]

#: Presets: fault parameters and the default end time.
PRESETS: dict[str, dict[str, Any]] = {
    # a few minutes on 2 cores: the review's geometry with the spring pre-stretched near the
    # friction threshold, so the first large slip comes after ~1000 instead of ~2000 time units
    # (thinner gouges, W <= 6, lock up after one or two slips between these rough plates)
    "quick": {"params": {"lx": 10.0, "ly": 10.0, "width": 10.0, "prestretch": 0.9}, "until": 4000.0},
    # the review's fault (W ≈ 10, 10 × 10); large slips recur every ~2000 time units
    "paper": {"params": {"lx": 10.0, "ly": 10.0, "width": 10.0}, "until": 20000.0},
}

#: Most rows of the time series that a run's figures draw; a longer series is drawn every k-th row
#: (the smallest k that keeps at most this many: the paper preset, 200 000 rows, is drawn whole).
FIGURE_ROWS = 200_000


def register_cli(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="run a scene")
    scenes = run.add_subparsers(dest="scene", required=True, metavar="SCENE")
    f = scenes.add_parser("fault", help="the granular fault under spring drive (stick-slip)")
    f.add_argument("--preset", default="quick", help=f"one of {sorted(PRESETS)} (default quick)")
    f.add_argument("--until", type=float_option("--until", gt=0), default=None,
                   help="end time, > 0 and finite (default: the preset's)")
    f.add_argument("--seed", type=count_option("--seed", ge=0), default=0, help="seed of the preparation (default 0)")
    f.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="overrides",
                   help="override one field of the preset's FaultParams, e.g. --set k_drive=0.3 --set lx=14 "
                        "(repeatable; `none` for an optional field; run.json records them)")
    f.add_argument("--out", required=True, help="output directory (new or empty)")
    f.add_argument("--threads", type=count_option("--threads"), default=2, help="worker threads (default 2)")
    f.add_argument("--checkpoint", type=float_option("--checkpoint", ge=0), default=60.0,
                   help="wall seconds between checkpoints, >= 0 (default 60; 0: after every chunk)")
    f.add_argument("--quiet", action="store_true", help="no progress line")
    f.set_defaults(func=cmd_run_fault)

    r = sub.add_parser("resume", help="continue a run directory from its last checkpoint")
    r.add_argument("dir", help="run directory written by `granfault run`")
    r.add_argument("--until", type=float_option("--until", gt=0), default=None,
                   help="new end time, later than the checkpoint's (default: the run's)")
    r.add_argument("--threads", type=count_option("--threads"), default=2, help="worker threads (default 2)")
    r.add_argument("--checkpoint", type=float_option("--checkpoint", ge=0), default=60.0,
                   help="wall seconds between checkpoints, >= 0 (default 60)")
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=cmd_resume)


#: Exit codes of a run stopped by a signal (128 + the signal number, as a shell reports it).
SIGNAL_EXIT = {"SIGINT": 130, "SIGTERM": 143}


def cmd_run_fault(args: argparse.Namespace) -> int:
    from granfault.fault.scene import FaultParams

    chosen = preset(PRESETS, args.preset)
    until = checks.number("--until", chosen["until"] if args.until is None else args.until, gt=0)
    overrides = parse_overrides(args.overrides)
    params = replace(FaultParams(**chosen["params"]), seed=args.seed, **overrides)
    params.validate()
    out = rundir.create(args.out)
    info: dict[str, Any] = {"scene": "fault", "preset": args.preset, "overrides": overrides,
                            "params": asdict(params), "until": until, "status": "preparing"}
    rundir.write_json(out / rundir.RUN_JSON, info)
    with rundir.SignalGuard() as guard:
        fault = _prepare(params, out, info, args, guard)
        return _drive(fault, out, info, args, guard) if fault is not None else SIGNAL_EXIT[guard.received or "SIGINT"]


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """The ``--set NAME=VALUE`` items as FaultParams fields (not ``seed``, which has ``--seed``,
    nor ``record``): :func:`granfault.cli.options.parse_overrides`."""
    from granfault.cli.options import parse_overrides as parse
    from granfault.fault.scene import FaultParams

    return parse(items, FaultParams, exclude=("seed", "record"), hint="the seed has --seed")


def _prepare(params, out: Path, info: dict[str, Any], args: argparse.Namespace, guard: rundir.SignalGuard):
    """Prepare the fault of ``params``; None if a signal stopped the preparation (the directory then
    stays ``preparing``, and ``granfault resume`` prepares again: the preparation is reproducible)."""
    from granfault.fault.scene import Fault

    say(args, f"granfault: preparing the fault ({info.get('preset', '?')}, seed {params.seed}) in {out} ...")
    t0 = time.perf_counter()
    try:
        fault = Fault.from_params(params, threads=args.threads)
    except KeyboardInterrupt:
        print(f"granfault: stopped during the preparation ({guard.received or 'SIGINT'}); nothing was run yet, "
              f"`granfault resume {out}` prepares again", file=sys.stderr)
        return None
    say(args, f"granfault: prepared {fault.n_particles} grains + {fault.n_spheres - fault.n_particles} plate "
              f"spheres in {time.perf_counter() - t0:.1f} s (glued: {fault.preparation['glued_bottom']} bottom, "
              f"{fault.preparation['glued_top']} top)")
    info["preparation"] = fault.preparation
    return fault


def cmd_resume(args: argparse.Namespace) -> int:
    from granfault.errors import RunDirectoryError
    from granfault.fault.scene import Fault, params_from_dict

    out, info = rundir.read_run(args.dir)
    if info.get("scene") != "fault":
        raise InvalidParameterError(f"invalid parameter `DIR`: scene {info.get('scene')!r} cannot be resumed here")
    try:
        params = params_from_dict(info["params"])
    except (TypeError, ValueError, AttributeError) as exc:
        raise RunDirectoryError(f"{out / rundir.RUN_JSON}: its `params` are not a fault's ({exc}); "
                                f"start a new run") from None
    params.validate()
    unprepared = info.get("status") == "preparing" and not (out / rundir.MANIFEST).is_file() \
        and not (out / rundir.LEGACY_STATE).is_file()
    with rundir.SignalGuard() as guard:
        if unprepared:
            until = checks.until_after("--until", info["until"] if args.until is None else args.until, 0.0)
            fault = _prepare(params, out, info, args, guard)
            if fault is None:
                return SIGNAL_EXIT[guard.received or "SIGINT"]
        else:
            if "preparation" not in info:
                raise RunDirectoryError(f"{out / rundir.RUN_JSON} lacks `preparation`; start a new run")
            # only the rows the next slip detection needs come back into memory (all are verified)
            cp = rundir.open_checkpoint(out, from_row=rundir.RunDir(out).carry_from)
            fault = Fault.restore(cp.state, params, info["preparation"], series=cp.series, threads=args.threads)
            for note in cp.notes:
                say(args, f"granfault: {note}")
            if args.until is None and info.get("status") == "done":
                raise InvalidParameterError(
                    f"invalid parameter `--until`: the run in {out} is done at t = {fault.time:.6g}; pass "
                    f"`--until` later than that to extend it")
            until = checks.until_after("--until", info["until"] if args.until is None else args.until,
                                       fault.time)
            say(args, f"granfault: resuming {out} at t = {fault.time:.1f} (step {fault.step})")
        info["until"] = until
        info["status"] = "running"
        return _drive(fault, out, info, args, guard)


def _criterion(fault) -> SlipCriterion:
    """The criterion of a run's catalogue: the defaults of :func:`slip_criterion` at the fault's
    drive velocity (0.01 d per time unit for an undriven fault)."""
    return slip_criterion(drive_velocity=fault.params.v_drive if fault.params.v_drive > 0 else 0.01)


def _checkpoint(fault, rd: rundir.RunDir, info: dict[str, Any], guard: rundir.SignalGuard) -> None:
    """Commit the state, the rows recorded since the last checkpoint and the slips they settle
    (one atomic generation), then let the fault forget the rows the next slip detection does not
    need and update run.json; a signal waits until it is done. The fault's series must start at
    row ``rd.carry_from`` of the run's series (as :func:`_drive` and ``resume`` keep it). A write
    failure (disk full, ...) raises :class:`RunDirectoryError` naming the checkpoint the
    directory still holds."""
    from granfault.errors import RunDirectoryError

    with guard.critical():
        try:
            ts = fault.timeseries()
            settled, cut = settled_slips(ts, _criterion(fault), first_event=rd.events)
            # the series and the state describe the same instant: a resume continues exactly
            rd.checkpoint(fault._sim.to_bytes(), _new_rows(ts, rd), fault.time, fault.step,
                          {"time": fault.time, "step": fault.step}, slips=settled, carry_from=rd.carry_from + cut)
            fault.forget_timeseries(cut)
            info["time"], info["step"] = fault.time, fault.step
            rundir.write_json(rd.path / rundir.RUN_JSON, info)
        except OSError as exc:
            kept = info.get("time")
            raise RunDirectoryError(
                f"cannot write the checkpoint at t = {fault.time:.6g} in {rd.path}: {exc.strerror or exc}; "
                + (f"the directory keeps the complete checkpoint at t = {kept:.6g}, "
                   f"`granfault resume {rd.path}` continues from it once the problem is fixed"
                   if kept is not None else "no checkpoint was written")) from None


def _new_rows(ts: pl.DataFrame, rd: rundir.RunDir) -> pl.DataFrame:
    """The rows of the fault's series ``ts`` that ``rd`` does not store yet. ``ts`` starts at row
    ``rd.carry_from`` of the run's series: its rows up to ``rd.rows`` are stored, the last of them
    as the last stored part's last row (checked: a series that does not line up would lose or
    repeat rows)."""
    stored = rd.rows - rd.carry_from
    if stored and (ts.height < stored or float(ts["t"][stored - 1]) != rd.parts[-1]["t_last"]):
        raise RuntimeError(f"the fault's series ({ts.height} rows) does not continue the {rd.rows} rows stored in "
                           f"{rd.path} from row {rd.carry_from} on")
    return ts.slice(stored)


def _drive(fault, out: Path, info: dict[str, Any], args: argparse.Namespace, guard: rundir.SignalGuard) -> int:
    from granfault.cli.progress import Progress
    from granfault.errors import InstabilityError

    until = float(info["until"])
    bar = Progress(until, start_at=fault.time, enabled=not args.quiet)
    rd = rundir.RunDir(out)
    steps0, wall0 = fault.step, time.perf_counter()
    last_ck = time.perf_counter()
    chunk = max(1.0, 2e6 * fault.dt / fault.n_spheres) * 10  # ~0.5 s of simulated work per update
    try:
        _checkpoint(fault, rd, info, guard)
        n_slips = rd.events  # the slips settled so far (a resumed run's earlier ones included)
        while fault.time < until - 1e-9:
            fault.run(until=min(until, fault.time + chunk))
            # between chunks a signal waits: draining the recorder must not be cut in half
            with guard.critical():
                if time.perf_counter() - last_ck > args.checkpoint:
                    _checkpoint(fault, rd, info, guard)
                    last_ck = time.perf_counter()
                    n_slips = rd.events
                err = fault.error_indicators()
                bar.update(fault.time, steps=fault.step - steps0, particles=fault.n_spheres,
                           extra=f"slips {n_slips} | energy residual {err.energy_residual_relative:.1e} | "
                                 f"max overlap {err.max_overlap:.1e}")
    except KeyboardInterrupt:  # Ctrl-C (granfault.Interrupted from the engine) or SIGTERM
        guard.ignore()
        sig = guard.received or "SIGINT"
        info["status"] = "terminated" if sig == "SIGTERM" else "interrupted"
        _checkpoint(fault, rd, info, guard)
        _finish(fault, out, info, figures=False)
        bar.close(f"granfault: {sig} at t = {fault.time:.1f}; checkpoint and partial slip catalogue written, "
                  f"`granfault resume {out}` continues")
        return SIGNAL_EXIT.get(sig, 130)
    except InstabilityError as exc:
        guard.ignore()
        info["status"] = f"unstable: {exc}"
        _checkpoint(fault, rd, info, guard)
        _finish(fault, out, info, figures=False)
        bar.close(f"granfault: {exc}")
        return 3
    guard.ignore()
    wall = time.perf_counter() - wall0
    _checkpoint(fault, rd, info, guard)
    info["status"] = "done"
    slips, figures = _finish(fault, out, info, figures=True)
    info["wall_seconds_last_leg"] = wall
    info["error_indicators"] = asdict(fault.error_indicators())
    info["instruction_set"] = fault.instruction_set
    rundir.write_json(out / rundir.RUN_JSON, info)
    n_large = int((slips["kind"] == "large").sum()) if len(slips) else 0
    bar.close(f"granfault: t = {fault.time:.1f} in {wall:.1f} s; {len(slips)} slips ({n_large} large); "
              f"tables and {len(figures)} figures in {out}")
    return 0


def _finish(fault, out: Path, info: dict[str, Any], *, figures: bool) -> tuple[pl.DataFrame, list[Path]]:
    """Slip catalogue, Gutenberg–Richter table (and the figures if ``figures``) of a finished or
    stopped run, after its last checkpoint; returns the catalogue and the figures written. The
    catalogue is the stored settled slips followed by those of the rows the fault still holds
    (the last one open if the run ended inside it). The tables' metadata say ``partial: True``
    (with the run's ``status``) unless the run reached its end time."""
    from granfault.errors import RunDirectoryError
    from granfault.fault.gutenberg import gutenberg_richter
    from granfault.fault.plots import fault_figures
    from granfault.tables import write_parquet

    rd = rundir.RunDir(out)
    crit = _criterion(fault)
    unsettled, _ = settled_slips(fault.timeseries(), crit, first_event=rd.events, final=True)
    slips = pl.concat([rundir.read_slips(out), unsettled])
    meta = {**fault.metadata(), "status": info["status"], "partial": info["status"] != "done",
            "until": info["until"]}
    try:
        write_parquet(slips, out / "slips.parquet", kind="slips", metadata={**meta, "criterion": crit.as_dict()})
        gr = gutenberg_richter(slips)
        write_parquet(gr.distribution, out / "gutenberg.parquet", kind="gutenberg_richter",
                      metadata={**meta, "summary": gr.table().to_dicts()})
        return slips, fault_figures(_figure_series(rd), slips, out / "figures") if figures else []
    except OSError as exc:
        raise RunDirectoryError(f"cannot write the tables of {out}: {exc.strerror or exc}; the checkpoint at "
                                f"t = {fault.time:.6g} is complete, `granfault resume {out}` writes them again") \
            from None


def _figure_series(rd: rundir.RunDir) -> pl.DataFrame:
    """What the figures draw of the stored series (``t``, ``plate_x``, ``friction``), read part
    by part: every k-th row, k the smallest that keeps at most :data:`FIGURE_ROWS` rows."""
    columns = ["t", "plate_x", "friction"]
    k = max(1, math.ceil(rd.rows / FIGURE_ROWS))
    frames, first = [], 0
    for part in rd.parts:
        df = pl.read_parquet(rd.path / part["file"], columns=columns)
        frames.append(df.gather_every(k, offset=-first % k))
        first += df.height
    return pl.concat(frames) if frames else pl.DataFrame(schema=dict.fromkeys(columns, pl.Float64))
