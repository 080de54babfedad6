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
