"""What ``granfault reproduce`` runs: studies, their tasks at each level, and the verdicts.

A **study** (one module of :mod:`granfault.reproduce.studies`) holds the claims of one part of
the review. It gives

* ``tasks(level)``: the simulations and scans of that level, as :class:`Task` s. A task is one
  call ``func(out, inputs, threads, **params)`` that writes its tables into the empty directory
  ``out``; ``inputs`` maps the names of the tasks it ``needs`` to their finished directories.
  Tasks are deterministic (seeded), so a task re-run after a kill writes the same bits.
* ``verdicts(ctx)``: one :class:`Verdict` per claim, computed from the task outputs (never typed
  in), with the figures and tables it rests on written through :meth:`Context.figure`.

A **level** is ``quick`` (minutes on 2 cores: small systems and few slips, for CI and a first
look), ``standard`` (what ``docs/results`` shows, hours) or ``full`` (the statistics the
verdicts rest on). Each study keeps its own presets per level next to its tasks.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import polars as pl

from granfault.errors import InvalidParameterError

__all__ = ["LEVELS", "STUDY_MODULES", "VERDICTS", "Context", "FigureRef", "Number", "Study", "Task", "Verdict",
           "build_plan", "load_studies"]

#: The levels, cheapest first.
LEVELS = ("quick", "standard", "full")

#: The verdicts a claim can get. ``undecided``: the data are too few to decide (the summary says
#: which data and how many); ``not attempted``: no study of this level tests the claim.
VERDICTS = ("reproduced", "partly", "not reproduced", "undecided", "not attempted")

#: The study modules, in the order their claims appear in the review.
STUDY_MODULES = (
    "granfault.reproduce.studies.fault",
    "granfault.reproduce.studies.response",
    "granfault.reproduce.studies.endogenous",
    "granfault.reproduce.studies.vibration",
    "granfault.reproduce.studies.block",
)


@dataclass(frozen=True)
class Task:
    """One unit of work of a plan.

    ``name`` is unique in the plan and is the output directory relative to the reproduction's
    ``DIR`` (e.g. ``"fault/seed1"``); ``func`` is ``"module:function"``; ``params`` are plain
    JSON data passed as keyword arguments; ``needs`` names tasks whose outputs it reads;
    ``cost`` is the expected CPU seconds on one thread of the 2-core reference host (it orders
    the work and weights the ETA, nothing else). ``resumable`` tasks get their unfinished
    directory back after a kill (a fault run resumes from its last checkpoint, bit for bit);
    the others start again in an empty directory.
    """

    name: str
    func: str
    params: Mapping[str, Any] = field(default_factory=dict)
    needs: tuple[str, ...] = ()
    cost: float = 1.0
    resumable: bool = False

    def spec(self) -> dict[str, Any]:
        """What identifies the task's output: a finished directory whose spec differs is stale."""
        return {"name": self.name, "func": self.func, "params": _plain(self.params), "needs": list(self.needs)}

    def call(self, out: Path, inputs: Mapping[str, Path], threads: int) -> None:
        """Run the task into ``out``."""
        module, _, name = self.func.partition(":")
        fn = getattr(importlib.import_module(module), name)
        fn(out, dict(inputs), threads, **self.params)


def _plain(value: Any) -> Any:
    """``value`` as JSON data (tuples as lists), so specs compare equal after a round trip."""
    return json.loads(json.dumps(value))


@dataclass(frozen=True)
class Number:
    """One number behind a verdict: ``value`` ± ``error`` (None: no error) in ``unit``, and
    ``n``, how many independent samples it rests on (slips, seeds, curves; None if not a
    sample statistic)."""

    name: str
    value: float
    error: float | None = None
    unit: str = ""
    n: int | None = None

    def text(self) -> str:
        v = _fmt(self.value)
        e = f" ± {_fmt(self.error)}" if self.error is not None else ""
        return f"{v}{e}{(' ' + self.unit) if self.unit else ''}"


def _fmt(x: float) -> str:
    if x != x:  # nan
        return "nan"
    a = abs(x)
    if a != 0 and (a < 1e-3 or a >= 1e5):
        return f"{x:.3g}"
    return f"{x:.4g}"


@dataclass(frozen=True)
class FigureRef:
    """A figure of the report: the PNG, the Parquet table it draws (with the run metadata in its
    schema), and the caption; paths relative to the reproduction's ``DIR``."""

    png: str
    table: str
    caption: str


@dataclass(frozen=True)
class Verdict:
    """The verdict on one claim: ``verdict`` (one of :data:`VERDICTS`), ``summary`` (one line: the
    numbers behind it), ``numbers``, ``details`` (markdown paragraphs: the protocol as run, the
    decisions taken where the review is ambiguous) and ``figures``."""

    claim: str
    verdict: str
    summary: str
    numbers: tuple[Number, ...] = ()
    details: tuple[str, ...] = ()
    figures: tuple[FigureRef, ...] = ()

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict {self.verdict!r} of {self.claim} is not one of {VERDICTS}")

    def as_dict(self) -> dict[str, Any]:
        return {"claim": self.claim, "verdict": self.verdict, "summary": self.summary,
                "numbers": [vars(n) for n in self.numbers], "details": list(self.details),
                "figures": [vars(f) for f in self.figures]}


@dataclass
class Context:
    """What a study's ``verdicts`` sees: the reproduction's ``root`` (DIR), the ``level``, the
    finished task directories by name (``outputs``) and where its figures go."""

    root: Path
    level: str
    study: str
    outputs: dict[str, Path]

    def path(self, task: str) -> Path:
        """The finished directory of ``task`` (KeyError if it did not run)."""
        return self.outputs[task]

    def figure(self, fig: Any, name: str, table: pl.DataFrame, caption: str,
               metadata: Mapping[str, Any] | None = None) -> FigureRef:
        """Save ``fig`` (matplotlib) as ``DIR/<study>/report/<name>.png`` with ``table`` beside
        it as ``<name>.parquet`` (kind ``reproduce_figure``, the ``metadata`` given: put the run
        metadata of its sources there), close the figure and return the reference."""
        import matplotlib.pyplot as plt

        from granfault.figures import save_figure
        from granfault.tables import write_parquet

        base = self.root / self.study / "report" / name
        base.parent.mkdir(parents=True, exist_ok=True)
        write_parquet(table, base.with_suffix(".parquet"), kind="reproduce_figure",
                      metadata={"study": self.study, "level": self.level, "caption": caption, **(metadata or {})})
        save_figure(fig, base.with_suffix(".png"))
        plt.close(fig)
        rel = base.relative_to(self.root)
        return FigureRef(str(rel.with_suffix(".png")), str(rel.with_suffix(".parquet")), caption)


@dataclass(frozen=True)
class Study:
    """A part of the review: its ``name`` (the directory of its tasks), the ``claims`` it judges,
    its ``tasks(level)`` and ``verdicts(ctx)`` (see the module docstring)."""

    name: str
    title: str
    claims: tuple[str, ...]
    tasks: Callable[[str], list[Task]]
    verdicts: Callable[[Context], list[Verdict]]


def load_studies() -> list[Study]:
    """Every study, in the review's order."""
    return [importlib.import_module(m).STUDY for m in STUDY_MODULES]


def build_plan(level: str, only: Sequence[str] | None = None) -> tuple[list[Study], list[Task]]:
    """The studies selected (all, or those named in ``only``) and every task they need at
    ``level``, the tasks of other studies they depend on included, in dependency order."""
    if level not in LEVELS:
        raise InvalidParameterError(f"invalid parameter `level`: {level!r}; use one of {', '.join(LEVELS)}")
    studies = load_studies()
    names = [s.name for s in studies]
    if only:
        unknown = [o for o in only if o not in names]
        if unknown:
            raise InvalidParameterError(f"invalid parameter `only`: unknown stud{'ies' if len(unknown) > 1 else 'y'} "
                                        f"{', '.join(unknown)}; choose from {', '.join(names)}")
        chosen = [s for s in studies if s.name in only]
    else:
        chosen = studies
    every = {t.name: t for s in studies for t in s.tasks(level)}
    wanted: dict[str, Task] = {}

    def add(task: Task, chain: tuple[str, ...]) -> None:
        if task.name in wanted:
            return
        for dep in task.needs:
            if dep in chain:
                raise RuntimeError(f"task {task.name} depends on itself through {dep}")
            if dep not in every:
                raise RuntimeError(f"task {task.name} needs {dep}, which no study defines at level {level}")
            add(every[dep], (*chain, task.name))
        wanted[task.name] = task

    for s in chosen:
        for t in s.tasks(level):
            add(t, ())
    return chosen, list(wanted.values())
