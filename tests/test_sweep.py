"""The one executor of the scans: the same results in the same order in this process, in a
local process pool and on Dask; errors propagate; bad arguments are refused."""

import math

import polars as pl
import pytest

from granfault.errors import InvalidParameterError
from granfault.sweep import close_client, sweep
from granfault.vibration.vibrated_fault import SMALL_FAULT, scan_fault

ARGS = [(float(k), 0.5) for k in range(7)]


def test_the_three_backends_give_the_same_list_in_order():
    here = sweep(math.pow, ARGS)
    assert here == [k**0.5 for k in range(7)]
    assert sweep(math.pow, ARGS, workers=2) == here
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=2, threads_per_worker=1, dashboard_address=None) as client:
        assert sweep(math.pow, ARGS, client=client, progress=True, label="roots") == here


def test_errors_and_bad_arguments(capsys):
    with pytest.raises(ValueError, match="math domain error"):
        sweep(math.sqrt, [(1.0,), (-1.0,)], workers=2)
    with pytest.raises(InvalidParameterError, match="workers"):
        sweep(math.sqrt, [(1.0,)], workers=0)
    with pytest.raises(InvalidParameterError, match="not both"):
        sweep(math.sqrt, [(1.0,)], workers=2, client=object())
    with pytest.raises(InvalidParameterError, match="weights"):
        sweep(math.sqrt, [(1.0,)], weights=[1, 2])
    assert sweep(math.sqrt, [(4.0,)], progress=True, label="roots") == [2.0]
    assert "roots = 1.0 / 1.0" in capsys.readouterr().err
    close_client(None)


def test_vibrated_fault_scan_is_the_same_in_a_pool_and_on_dask():
    from granfault.fault.scene import FaultParams

    params = FaultParams(**SMALL_FAULT, seed=3)
    kw = dict(amplitude=0.1, transient=2.0, window=4.0)
    here = scan_fault(params, [0.3, 0.6], **kw)
    assert here.height == 3 and here["status"].to_list() == ["ok"] * 3
    pool = scan_fault(params, [0.3, 0.6], workers=2, **kw)
    assert pool.equals(here)
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        remote = scan_fault(params, [0.3, 0.6], client=client, **kw)
    assert isinstance(remote, pl.DataFrame) and remote.equals(here)


def test_pool_workers_do_not_outlive_a_killed_parent(tmp_path):
    """SIGKILL to a sweeping process: its workers get SIGTERM at once (PR_SET_PDEATHSIG) and exit
    at the latest ORPHAN_GRACE seconds later, so nothing keeps writing into its outputs."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from granfault.sweep import ORPHAN_GRACE

    script = tmp_path / "sweeper.py"
    script.write_text(
        "import os, sys, time\n"
        "from granfault.sweep import sweep\n"
        "def task(path):\n"
        "    open(path, 'w').write(str(os.getpid()))\n"
        "    time.sleep(600)\n"
        "if __name__ == '__main__':\n"
        f"    sweep(task, [(r'{tmp_path}/w1',), (r'{tmp_path}/w2',)], workers=2)\n")
    proc = subprocess.Popen([sys.executable, str(script)])
    deadline = time.time() + 120
    while not all((tmp_path / w).exists() and (tmp_path / w).read_text() for w in ("w1", "w2")):
        assert time.time() < deadline, "the workers did not start"
        time.sleep(0.2)
    pids = [int((tmp_path / w).read_text()) for w in ("w1", "w2")]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        with open(f"/proc/{pid}/stat") as fh:  # a zombie waits only for its reaper
            return fh.read().split(")")[-1].split()[0] != "Z"

    deadline = time.time() + ORPHAN_GRACE + 20
    while any(alive(p) for p in pids):
        assert time.time() < deadline, "a worker outlived its parent"
        time.sleep(0.5)
