"""Task functions shared by the studies: a fault run (resumable) and any ``granfault`` command.

Every task function has the signature ``func(out, inputs, threads, **params)`` of
:class:`granfault.reproduce.plan.Task`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["command", "fault_run", "fault_task", "study_command"]


def command(argv: Sequence[Any]) -> None:
    """Run ``granfault ARGV...`` in this process; a non-zero exit raises :class:`RuntimeError`."""
    from granfault.cli.main import main

    rc = main([str(a) for a in argv])
    if rc:
        raise RuntimeError(f"`granfault {' '.join(map(str, argv))}` exited with {rc}")


def study_command(out: Path, inputs: Mapping[str, Path], threads: int, *, words: Sequence[str],
                  args: Sequence[str], quiet: bool = True) -> None:
    """``granfault WORDS... ARGS... --out OUT --threads THREADS [--quiet]``: a study command that
    writes its tables into ``out`` (e.g. ``words = ["bed", "scan"]``; ``quiet`` for the commands
    that have a progress line to silence)."""
    command([*words, *args, "--out", out, "--threads", threads, *(["--quiet"] if quiet else [])])


def fault_run(out: Path, inputs: Mapping[str, Path], threads: int, *, seed: int, until: float,
              preset: str = "quick", overrides: Mapping[str, Any] | None = None) -> None:
    """``granfault run fault --preset PRESET --seed SEED --until UNTIL --set K=V ...`` into ``out``,
    or, when ``out`` already holds a run of these parameters (a killed task), ``granfault resume``
    from its last checkpoint: the run's bits do not depend on where it was stopped."""
    sets = [a for k, v in (overrides or {}).items() for a in ("--set", f"{k}={v}")]
    run_json = out / "run.json"
    if run_json.is_file():
        info = json.loads(run_json.read_text())
        if info.get("status") == "done" and float(info.get("until", -1)) == float(until):
            return
        command(["resume", out, "--until", until, "--threads", threads, "--checkpoint", 120, "--quiet"])
    else:
        command(["run", "fault", "--preset", preset, "--seed", seed, "--until", until, *sets, "--out", out,
                 "--threads", threads, "--checkpoint", 120, "--quiet"])


def fault_task(name: str, *, seed: int, until: float, overrides: Mapping[str, Any] | None = None,
               preset: str = "quick", needs: tuple[str, ...] = ()) -> Any:
    """The :class:`~granfault.reproduce.plan.Task` of one fault run, its cost estimated from the
    quick fault's throughput on the reference host (1546 spheres at dt = 5e-3: ~1 CPU s per 45
    time units; scaled by the box area, the gouge width and 1/dt of the overrides)."""
    from granfault.reproduce.plan import Task

    o = dict(overrides or {})
    scale = (float(o.get("lx", 10)) * float(o.get("ly", 10)) / 100) * ((float(o.get("width", 10)) + 2) / 12) \
        * (5e-3 / float(o.get("dt", 5e-3)))
    return Task(name, "granfault.reproduce.tasks:fault_run",
                {"seed": seed, "until": until, "preset": preset, "overrides": o},
                needs=needs, cost=until / 45 * scale, resumable=True)
