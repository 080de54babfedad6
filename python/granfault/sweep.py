"""The executor of every scan: run one task per grid point, locally or on a Dask cluster.

:func:`sweep` calls ``task(*args)`` for each ``args`` of a list and returns the results in the
order of the list, whatever ran them:

* ``workers=1`` (default), no client: in this process, one task after the other (a task may
  itself use several engine threads, e.g. :func:`granfault.run_many` over replicas);
* ``workers=N > 1``: a pool of N worker processes on this machine (started with ``spawn``, so a
  script that sweeps with workers must guard its entry point with ``if __name__ == "__main__":``);
* ``client=``: a ``distributed.Client`` (``pip install granfault[dask]``; :func:`dask_client`
  makes one), one Dask task per point.

A task receives plain data (state bytes, parameter dicts, numbers: never a live simulation) and
the engine is deterministic whatever the thread count, so every backend gives the same results
bit for bit, hence the same table rows in the same order. ``progress=True`` shows one refreshed
line on stderr (points done, elapsed time, ETA).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as pool_completed
from typing import Any, TypeVar

from granfault.errors import InvalidParameterError, InvalidTypeError

__all__ = ["close_client", "dask_client", "sweep"]

T = TypeVar("T")


def sweep(task: Callable[..., T], argsets: Sequence[Sequence[Any]], *, workers: int = 1, client: Any = None,
          progress: Any = False, label: str = "points", weights: Sequence[float] | None = None) -> list[T]:
    """``[task(*args) for args in argsets]``, run in this process, a process pool or on Dask.

    Parameters
    ----------
    task : callable
        A module-level function (picklable: it is shipped to the workers by reference).
    argsets : sequence of tuples
        The arguments of each call; plain, picklable data.
    workers : int
        Local worker processes (default 1: run in this process, in order).
    client : distributed.Client, optional
        Run on this Dask client instead (``workers`` must then be 1).
    progress : bool or granfault.cli.progress.Progress
        Show a progress line on stderr (default False); a ``Progress`` given here is advanced by
        the weight of each finished call and left open (one line over several sweeps).
    label : str
        What a unit of work is called on the progress line (default ``"points"``).
    weights : sequence of float, optional
        Units of work per call for the progress line (default 1 each, e.g. replicas per
        branch point).

    Returns the results in the order of ``argsets``. The first exception a task raises is
    raised here; the calls not yet started are cancelled.

    Example::

        >>> from granfault.sweep import sweep
        >>> sweep(pow, [(2, 3), (3, 2)])
        [8, 9]
    """
    from granfault.cli.progress import Progress

    calls = [tuple(a) for a in argsets]
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidParameterError(f"invalid parameter `workers`: expected an integer >= 1, got {workers!r}")
    if client is not None and workers != 1:
        raise InvalidParameterError("invalid parameter `workers`: give local workers or a Dask client, not both")
    if not callable(task):
        raise InvalidTypeError(f"invalid argument `task`: expected a function, got {type(task)}")
    units = [1.0] * len(calls) if weights is None else [float(w) for w in weights]
    if len(units) != len(calls):
        raise InvalidParameterError(f"invalid parameter `weights`: {len(units)} weights for {len(calls)} calls")
    results: list[Any] = [None] * len(calls)
    shared = isinstance(progress, Progress)
    bar = progress if shared else Progress(sum(units), label=label, enabled=bool(progress))

    def finish(k: int, value: Any) -> None:
        results[k] = value
        bar.advance(units[k])

    if client is not None:
        from distributed import as_completed

        futures = {client.submit(task, *args, pure=False): k for k, args in enumerate(calls)}
        try:
            for fut in as_completed(list(futures)):
                finish(futures[fut], fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise
    elif workers == 1 or len(calls) <= 1:
        for k, args in enumerate(calls):
            finish(k, task(*args))
    else:
        pool = ProcessPoolExecutor(max_workers=min(workers, len(calls)),
                                   mp_context=multiprocessing.get_context("spawn"), initializer=_die_with_parent)
        try:
            pending = {pool.submit(task, *args): k for k, args in enumerate(calls)}
            for fut in pool_completed(pending):
                finish(pending[fut], fut.result())
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    if not shared:
        bar.close()
    return results


#: Seconds a pool worker outlives its parent: time for a run stopped by the parent's death to
#: write its final checkpoint before the worker exits.
ORPHAN_GRACE = 30.0


def _die_with_parent() -> None:
    """In a pool worker: get SIGTERM when the parent process dies (Linux: a granfault run then stops
    at its next chunk with a checkpoint), and exit :data:`ORPHAN_GRACE` seconds after that
    whatever it is doing, so a killed sweep leaves no worker behind."""
    import ctypes
    import os
    import signal
    import sys
    import threading
    import time

    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except OSError:  # pragma: no cover - no glibc
            pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        time.sleep(ORPHAN_GRACE)
        os._exit(1)

    threading.Thread(target=watch, name="granfault-orphan-watch", daemon=True).start()


def dask_client(address: str | None = None, *, n_workers: int = 2) -> Any:
    """A ``distributed.Client``: to ``address``, or (None / ``"local"``) to a new ``LocalCluster``
    of ``n_workers`` single-threaded worker processes (default 2). Close it with
    :func:`close_client` when done.

    Example::

        client = dask_client("local", n_workers=2)
        try:
            rows = sweep(task, argsets, client=client)
        finally:
            close_client(client)
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - depends on the environment
        raise InvalidParameterError(
            "a Dask scan needs the `distributed` package: pip install 'granfault[dask]'") from None
    if address in (None, "local"):
        cluster = LocalCluster(n_workers=int(n_workers), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster)
    return Client(address)


def close_client(client: Any) -> None:
    """Close a client of :func:`dask_client` and, if it started one, its local cluster (None: nothing).

    Example: ``close_client(dask_client("local"))``; ``close_client(None)`` does nothing.
    """
    if client is None:
        return
    cluster = getattr(client, "cluster", None)
    client.close()
    if cluster is not None:
        cluster.close()
