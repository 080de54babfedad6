"""Parquet tables with run metadata, and the column check every analysis applies to its input tables.

Every table granfault writes is a polars DataFrame stored as Parquet whose schema metadata
holds one JSON document under the key ``granfault``: the package version, the kind of table,
and whatever the writer passes (parameters, seed, replica id, error indicators ...).
``read_parquet`` gives both back, so a notebook never loses track of where a table came from.
Plain ``polars.read_parquet`` still reads the data.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, cast

import numpy as np
import polars as pl
import pyarrow.parquet as pq

from granfault.errors import InvalidParameterError, InvalidTypeError

METADATA_KEY = b"granfault"

__all__ = ["METADATA_KEY", "read_metadata", "read_parquet", "require_columns", "to_markdown", "write_parquet"]


def _jsonable(value: Any) -> Any:
    """Turn numpy scalars/arrays, paths and tuples into JSON-friendly values."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not np.isfinite(value):
        return repr(value)
    return value


def write_parquet(df: pl.DataFrame, path: str | os.PathLike, *, kind: str,
                  metadata: dict[str, Any] | None = None) -> Path:
    """Write ``df`` to ``path`` as Parquet with granfault run metadata.

    Parameters
    ----------
    df : polars.DataFrame
        The table.
    path : str or PathLike
        Destination file; parent directories are created.
    kind : str
        What the table is (``"timeseries"``, ``"slips"``, ``"phase_diagram"`` ...).
    metadata : dict, optional
        Run metadata (parameters, seed, replica id ...); must be JSON-serialisable after
        numpy scalars and arrays are converted.

    Returns the path written. The package version is always added.
    """
    from granfault import __version__

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"granfault_version": __version__, "kind": kind}
    meta.update(_jsonable(metadata or {}))
    table = df.to_arrow()
    existing = table.schema.metadata or {}
    table = table.replace_schema_metadata({**existing, METADATA_KEY: json.dumps(meta).encode()})
    tmp = path.with_suffix(path.suffix + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_parquet(path: str | os.PathLike) -> tuple[pl.DataFrame, dict[str, Any]]:
    """Read a table written by :func:`write_parquet`; returns ``(df, metadata)``.

    A Parquet file without granfault metadata gives an empty metadata dict; a missing or
    unreadable file raises :class:`~granfault.errors.InvalidParameterError`.
    """
    if not Path(path).is_file():
        raise InvalidParameterError(f"invalid parameter `path`: {path} does not exist (or is not a file)")
    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise InvalidParameterError(f"invalid parameter `path`: {path} is not a readable Parquet file ({exc})") \
            from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    meta = json.loads(raw) if raw else {}
    return cast(pl.DataFrame, pl.from_arrow(table)), meta


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """Only the granfault metadata of a Parquet file (the data is not read)."""
    raw = (pq.read_schema(path).metadata or {}).get(METADATA_KEY)
    return json.loads(raw) if raw else {}


def to_markdown(df: pl.DataFrame, *, floatfmt: str = ".3g") -> str:
    """A Markdown table of ``df`` (floats with ``floatfmt``), for reports and notes."""
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return format(v, floatfmt)
        return str(v).replace("|", "/")

    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.iter_rows()]
    return "\n".join(lines)


def require_columns(df: pl.DataFrame, columns: tuple[str, ...], where: str, hint: str) -> None:
    """Raise a clear error unless ``df`` is a polars DataFrame holding ``columns``.

    ``where`` names the calling function, ``hint`` says how to get a suitable table.
    """
    if not isinstance(df, pl.DataFrame):
        raise InvalidTypeError(f"{where}: expected a polars DataFrame, got {type(df)}")
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise InvalidParameterError(f"{where}: the table lacks column(s) {missing}; {hint}")
