"""Running a plan's tasks so that a kill at any moment loses at most the tasks in flight.

Layout of the reproduction directory ``DIR``::

    <task name>/              a finished task (e.g. ``fault/seed1``): its tables, and
    <task name>/done.json     its spec (function, parameters, inputs), wall time and host
    <task name>/task.log      what the task printed
    <task name>.partial/      a task in flight or killed; a resumable task (a fault run)
                              continues from it, any other starts again in it, emptied
    <task name>.log           what a task in flight or failed printed (with the traceback)
    <study>/report/           the figures and figure tables of the report
    report.md, report.html, report.json

A task runs in ``<name>.partial/`` and becomes ``<name>/`` by one rename after ``done.json`` is
written there, so ``<name>/`` exists only complete. A finished directory whose spec differs from
the plan's (other parameters, another level) is stale: it is moved aside to
``<name>.stale/`` and the task runs again. The tasks are deterministic, so a plan run in pieces
over several kills gives the same bits as a plan run in one go.

The tasks whose inputs are finished run together on :func:`granfault.sweep.sweep` (local worker
processes, or a Dask client), longest first; one progress line covers the whole plan, in
estimated CPU seconds (each task's ``cost``).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from granfault.reproduce.plan import Task

__all__ = ["DONE", "finished", "run_tasks"]

#: The marker of a finished task directory.
DONE = "done.json"
#: What a task printed (the commands' progress lines and messages), in its directory.
LOG = "task.log"


def _partial(root: Path, name: str) -> Path:
    return root / f"{name}.partial"


def finished(root: Path, task: Task) -> dict[str, Any] | None:
    """The ``done.json`` record of ``task`` in ``root`` if it finished with the plan's spec."""
    marker = root / task.name / DONE
    if not marker.is_file():
        return None
    record = json.loads(marker.read_text())
    return record if record.get("spec") == task.spec() else None


def _execute(task: dict[str, Any], root: str, threads: int) -> str | None:
    """Run one task (given as a dict, to be shipped to a worker); None when it finished, else
    what went wrong (the traceback is in its log)."""
    import traceback

    from granfault.cli.rundir import write_atomic
    from granfault.host import host_description

    t = Task(**{**task, "needs": tuple(task["needs"])})
    base = Path(root)
    out = _partial(base, t.name)
    if out.exists() and not t.resumable:
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    inputs = {n: base / n for n in t.needs}
    start = time.perf_counter()
    # the task's own output (progress lines of the commands it calls) goes to its log, so the
    # plan's progress line is the only one on the terminal; the log sits beside the directory
    # while the task runs (commands want their output directory empty) and moves into it at the end
    log_path = base / f"{t.name}.log"
    with open(log_path, "a") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        try:
            t.call(out, inputs, threads)
        except Exception as exc:
            traceback.print_exc(file=log)
            return f"{t.name} ({type(exc).__name__}: {exc}; its output is in {log_path})"
    wall = time.perf_counter() - start
    record = {"spec": t.spec(), "wall_seconds": wall, "threads": threads, "host": host_description()}
    write_atomic(out / DONE, json.dumps(record, indent=1).encode())
    os.replace(out, base / t.name)
    os.replace(log_path, base / t.name / LOG)
    return None


@contextlib.contextmanager
def _exclusive(root: Path) -> Iterator[None]:
    """Hold ``root/.lock`` for the run: a second reproduction in the same directory is refused
    (the lock goes with the process, however it dies)."""
    import fcntl

    from granfault.errors import RunDirectoryError

    with open(root / ".lock", "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise RunDirectoryError(f"{root} is in use by another `granfault reproduce`; wait for it to finish or "
                                    f"stop it, then run again (finished tasks are kept)") from None
        yield


def run_tasks(root: Path, tasks: Sequence[Task], *, workers: int = 2, client: Any = None,
              progress: bool = True, say=print) -> dict[str, dict[str, Any]]:
    """Run the ``tasks`` (in dependency order) that ``root`` does not hold finished; return the
    ``done.json`` record of every task by name. ``say`` prints what is reused and what is stale."""
    root.mkdir(parents=True, exist_ok=True)
    with _exclusive(root):
        return _run(root, tasks, workers=workers, client=client, progress=progress, say=say)


def _run(root: Path, tasks: Sequence[Task], *, workers: int, client: Any, progress: bool,
         say) -> dict[str, dict[str, Any]]:
    from granfault.cli.progress import Progress
    from granfault.sweep import sweep

    records: dict[str, dict[str, Any]] = {}
    todo: list[Task] = []
    for t in tasks:
        rec = finished(root, t)
        if rec is not None:
            records[t.name] = rec
            continue
        if (root / t.name).exists():
            stale = root / f"{t.name}.stale"
            if stale.exists():
                shutil.rmtree(stale)
            os.replace(root / t.name, stale)
            say(f"granfault: {t.name} was made with another spec: moved to {stale.name}, running it again")
        todo.append(t)
    if records:
        say(f"granfault: reusing {len(records)} finished task(s) in {root}")
    threads = 1 if (client is not None or workers > 1) else 2
    total = sum(t.cost for t in tasks)
    bar = Progress(total, label="work [est. CPU s]", start_at=total - sum(t.cost for t in todo),
                   enabled=progress and bool(todo))
    failed: list[str] = []
    blocked: set[str] = set()
    while todo:
        ready = [t for t in todo if all(n in records for n in t.needs)]
        if not ready:
            break
        ready.sort(key=lambda t: -t.cost)
        errors = sweep(_execute, [(asdict(t), str(root), threads) for t in ready],
                       workers=1 if client else workers, client=client, progress=bar,
                       weights=[t.cost for t in ready])
        for t, err in zip(ready, errors):
            rec = finished(root, t) if err is None else None
            if rec is None:
                failed.append(err or f"{t.name} (returned without leaving {DONE})")
                blocked.add(t.name)
            else:
                records[t.name] = rec
        # a task whose input failed cannot run; the others go on (a long plan loses only what depends on it)
        blocked |= {t.name for t in todo if any(n in blocked for n in t.needs)}
        todo = [t for t in todo if t.name not in records and t.name not in blocked]
    bar.close()
    if failed or todo:
        waiting = sorted(blocked - {f.split(" ", 1)[0] for f in failed}) + [t.name for t in todo]
        raise RuntimeError(f"{len(failed)} task(s) failed: {'; '.join(failed)}"
                           + (f". Not run, as they need a failed task: {', '.join(waiting)}" if waiting else "")
                           + f". The {len(records)} finished tasks are kept; run the reproduction again to retry.")
    return records
