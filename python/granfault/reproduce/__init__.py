"""``granfault reproduce``: every study of the review, its figures and a verdict per claim.

:func:`reproduce` builds the plan of a level (:mod:`~granfault.reproduce.plan`), runs what the
directory does not hold finished (:mod:`~granfault.reproduce.runner`: resumable after a kill,
parallel on :func:`granfault.sweep.sweep`, one progress line), computes the verdicts from the
tables and writes the report (:mod:`~granfault.reproduce.report`). Example::

    from granfault.reproduce import reproduce
    report = reproduce("runs/review", level="quick")
    report.verdicts["F1"].verdict          # e.g. 'partly'
"""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from granfault.reproduce.claims import CLAIMS, Claim
from granfault.reproduce.plan import LEVELS, VERDICTS, Context, Number, Study, Task, Verdict, build_plan
from granfault.reproduce.report import Report, write_report
from granfault.reproduce.report import publish as publish_pages

__all__ = ["CLAIMS", "LEVELS", "VERDICTS", "Claim", "Number", "Report", "Study", "Task", "Verdict", "provenance",
           "reproduce"]


def provenance() -> dict[str, str]:
    """The package version, the commit of its source checkout (``"?"`` for an installed wheel
    without one; ``+dirty`` when the checkout has uncommitted changes) and the host."""
    from granfault import __version__
    from granfault.host import host_description

    package = Path(__file__).resolve().parents[1]
    src = package.parents[1]  # the checkout, when the package runs from its source tree (editable)
    commit = "?"
    if (src / "python" / "granfault").resolve() != package:  # an installed wheel: no checkout to ask
        return {"version": __version__, "commit": commit, "host": host_description()}
    try:
        rev = subprocess.run(["git", "-C", str(src), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if rev.returncode == 0:
            dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=10).stdout.strip()
            commit = rev.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return {"version": __version__, "commit": commit, "host": host_description()}


def reproduce(out: str | os.PathLike, *, level: str = "quick", only: Sequence[str] | None = None,
              workers: int = 2, client: Any = None, progress: bool = True, publish: str | os.PathLike | None = None,
              say=print) -> Report:
    """Run the studies of ``level`` into ``out`` and write its report; return the :class:`Report`.

    Parameters
    ----------
    out : path
        The reproduction directory; finished tasks found there are reused (see
        :mod:`granfault.reproduce.runner`), so a killed run continues where it stopped.
    level : str
        ``"quick"`` (default: minutes on 2 cores), ``"standard"`` (docs/results, hours) or
        ``"full"``.
    only : sequence of str, optional
        Study names (``fault``, ``response``, ``endogenous``, ``vibration``, ``block``); the tasks
        of other studies they need run too. Default: all.
    workers : int
        Local worker processes, each running one task on one engine thread (default 2).
    client : distributed.Client, optional
        Run the tasks on Dask instead.
    progress : bool
        One progress line on stderr for the whole plan (default True).
    publish : path, optional
        Also write the report as results pages into this directory (``docs/results``: an index
        and one page per study, :func:`granfault.reproduce.report.publish`).
    """
    from granfault.checks import writable_dir
    from granfault.reproduce.runner import run_tasks

    start = time.perf_counter()
    studies, tasks = build_plan(level, only)
    root = writable_dir(out, "out")
    records = run_tasks(root, tasks, workers=workers, client=client, progress=progress, say=say)
    outputs = {t.name: root / t.name for t in tasks}
    verdicts: dict[str, Verdict] = {}
    for study in studies:
        for v in study.verdicts(Context(root, level, study.name, outputs)):
            verdicts[v.claim] = v
        missing = [c for c in study.claims if c not in verdicts]
        if missing:
            raise RuntimeError(f"study {study.name} gave no verdict on {', '.join(missing)}")
    for c in CLAIMS:
        verdicts.setdefault(c.id, Verdict(c.id, "not attempted", "its study was not selected (--only)"))
    prov = {**provenance(), "wall": f"{time.perf_counter() - start:.0f} s"}
    report = Report(level, verdicts, studies, records, prov)
    write_report(root, report)
    if publish is not None:
        publish_pages(root, report, writable_dir(publish, "publish"))
    return report
