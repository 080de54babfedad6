"""One validation layer for every entry point: the Python API, the command line, scan grids and resume.

Each check raises :class:`~granfault.errors.InvalidParameterError` (or
:class:`~granfault.errors.InvalidTypeError` for a wrong type) whose message names the parameter,
what it must be and the value it got, so a user never sees a traceback, a hang or a NaN in a table.

The command line uses the ``*_option`` factories as argparse ``type=`` functions: a bad option is
then refused by the parser itself (exit code 2, the usual argparse message) before any work starts.
Filesystem problems are caught up front by :func:`writable_dir`.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from granfault.errors import InvalidParameterError, InvalidTypeError

__all__ = [
    "count_option", "finite_array", "float_option", "index", "integer", "number", "numbers", "until_after",
    "writable_dir",
]


def _fail(name: str, msg: str, value: Any) -> InvalidParameterError:
    return InvalidParameterError(f"invalid parameter `{name}`: {msg}, got {value!r}")


def number(name: str, value: Any, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
           le: float | None = None, fix: str = "") -> float:
    """``value`` as a finite float within the given bounds (``gt`` > , ``ge`` >=, ``lt`` <, ``le`` <=).

    ``fix`` is appended to the message (e.g. ``"use None for the default"``). Returns the float.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidTypeError(f"invalid parameter `{name}`: expected a number, got {value!r}")
    v = float(value)
    tail = f" ({fix})" if fix else ""
    if not math.isfinite(v):
        raise _fail(name, "must be a finite number" + tail, value)
    for bound, ok, word in ((gt, lambda b: v > b, ">"), (ge, lambda b: v >= b, ">="),
                            (lt, lambda b: v < b, "<"), (le, lambda b: v <= b, "<=")):
        if bound is not None and not ok(bound):
            raise _fail(name, f"must be {word} {bound:g}" + tail, value)
    return v


def numbers(name: str, values: Iterable[Any], **bounds: Any) -> tuple[float, ...]:
    """Each of ``values`` checked by :func:`number` (same keywords); an empty list is refused."""
    out = tuple(number(name, v, **bounds) for v in values)
    if not out:
        raise _fail(name, "needs at least one value", list(values))
    return out


def integer(name: str, value: Any, *, ge: int | None = None, le: int | None = None) -> int:
    """``value`` as an int (numpy integers accepted, bools and floats refused) within the bounds."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidTypeError(f"invalid parameter `{name}`: expected an integer, got {value!r}")
    v = int(value)
    if ge is not None and v < ge:
        raise _fail(name, f"must be an integer >= {ge}", value)
    if le is not None and v > le:
        raise _fail(name, f"must be an integer <= {le}", value)
    return v


def index(name: str, value: Any, n: int, what: str, plural: str | None = None) -> int:
    """``value`` as an index into ``n`` items called ``what`` (``plural``, default what + "s"):
    0 ≤ value < n, no negative indices."""
    whats = plural or what + "s"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidTypeError(f"invalid parameter `{name}`: expected an integer index, got {value!r}")
    if not 0 <= int(value) < n:
        raise _fail(name, f"must be a {what} index in 0..{n - 1} (the system has {n} {whats})"
                    if n else f"the system has no {whats}", value)
    return int(value)


def finite_array(name: str, value: np.ndarray) -> np.ndarray:
    """``value`` unchanged if every entry is finite, else an error naming the first bad row."""
    arr = np.asarray(value)
    if arr.size and not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = f"[{', '.join(str(int(k)) for k in bad)}]"
        raise InvalidParameterError(f"invalid parameter `{name}`: entry {where} is {arr[tuple(bad)]!r}; "
                                    f"every entry must be a finite number")
    return value


def until_after(name: str, until: Any, now: float) -> float:
    """An end time: finite and beyond the current time ``now`` (the run would otherwise do nothing)."""
    u = number(name, until)
    if not u > now:
        raise _fail(name, f"the end time must be later than the current time t = {now:.6g} "
                          f"(it is an absolute time, not a duration)", until)
    return u


def writable_dir(path: str | os.PathLike, name: str = "--out") -> Path:
    """Create ``path`` (and parents) and prove it writable with a probe file, before any work starts.

    A path under a regular file, a read-only filesystem or a full disk raise
    :class:`InvalidParameterError` naming ``name`` and the reason.
    """
    p = Path(path)
    for parent in [p, *p.parents]:
        if parent.exists() and not parent.is_dir():
            raise InvalidParameterError(f"invalid parameter `{name}`: {parent} is a file, not a directory; "
                                        f"choose a path whose parents are directories")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".granfault-probe"
        with open(probe, "wb") as fh:
            fh.write(b"0")
            fh.flush()
            os.fsync(fh.fileno())
        probe.unlink()
    except OSError as exc:
        reason = {errno.EROFS: "the filesystem is read-only", errno.ENOSPC: "the disk is full",
                  errno.EACCES: "permission denied", errno.EPERM: "permission denied"}.get(
                      exc.errno or 0, exc.strerror or str(exc))
        raise InvalidParameterError(f"invalid parameter `{name}`: cannot write to {p}: {reason}; "
                                    f"choose a writable directory") from None
    return p


# -- argparse types ---------------------------------------------------------------------------

def float_option(name: str, **bounds: Any) -> Callable[[str], float]:
    """An argparse ``type=`` for option ``name``: a finite float within ``bounds`` (see :func:`number`)."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"`{name}` expects a number, got {text!r}") from None
        try:
            return number(name, v, **bounds)
        except InvalidParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("invalid parameter ")) from None
    parse.__name__ = "number"
    return parse


def count_option(name: str, *, ge: int = 1) -> Callable[[str], int]:
    """An argparse ``type=`` for option ``name``: an integer >= ``ge`` (threads, seeds, workers)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"`{name}` expects an integer, got {text!r}") from None
        if v < ge:
            raise argparse.ArgumentTypeError(f"`{name}` must be an integer >= {ge}, got {v}")
        return v
    parse.__name__ = "integer"
    return parse
