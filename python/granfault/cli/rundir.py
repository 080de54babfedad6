"""Run directories: where a command-line run keeps its state, tables and figures.

Layout of ``DIR``::

    run.json            what ran: scene, parameters, target time, status, package version
    state.gfs           the saved state (System.to_bytes), rewritten at every checkpoint
    timeseries.parquet  the recorded time series up to the saved state
    slips.parquet       slip catalogue          (written at the end)
    gutenberg.parquet   size distribution + fit (written at the end)
    figures/*.png       figures                 (written at the end)

A run refuses a directory that already holds other files, and never touches them.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from granfault.errors import InvalidParameterError

__all__ = ["RUN_JSON", "STATE", "create", "read_run", "write_json"]

RUN_JSON = "run.json"
STATE = "state.gfs"


def create(path: str | os.PathLike) -> Path:
    """Make ``path`` for a new run; it must not exist or be empty."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise InvalidParameterError(f"invalid parameter `--out`: {p} exists and is not a directory")
        if any(p.iterdir()):
            raise InvalidParameterError(
                f"invalid parameter `--out`: {p} already holds other data; choose a new directory "
                f"(or `granfault resume {p}` to continue a run stored there)")
    p.mkdir(parents=True, exist_ok=True)
    return p


def write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True))
    os.replace(tmp, path)


def read_run(path: str | os.PathLike) -> tuple[Path, dict[str, Any]]:
    p = Path(path)
    f = p / RUN_JSON
    if not f.is_file():
        raise InvalidParameterError(f"invalid parameter `DIR`: {p} is not a granfault run directory (no {RUN_JSON})")
    return p, json.loads(f.read_text())
