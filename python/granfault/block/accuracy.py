"""Work-precision study: error against run time for the naive and the event-located RK4.

Two cases, both model A with the default parameters:

* ``stick_slip`` — no vibration, V_d = 0.02, t ∈ [0, 100] (≈ 330 Coulomb resets). Reference: the
  exact piecewise-analytic solution (:func:`granfault.block.run.stick_slip_reference`).
  Error: max |x − x_ref| over samples every 0.5 time units.
* ``bouncing`` — f = 1, A = 2 g/(2πf)² (the block leaves the plate every cycle), t ∈ [0, 5].
  Reference: the exact piecewise-analytic normal motion
  (:func:`granfault.block.run.bouncing_reference`: driven damped oscillator in contact,
  parabola in flight). Error: max |z − z_ref| over samples every 0.5.

Wall time is the native loop's (best of ``repeats``). Table schema (``kind =
"block_accuracy"``): case, scheme, dt, error, wall_seconds, n_rhs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import polars as pl

from granfault.block.params import BlockParams
from granfault.block.run import Scheme, bouncing_reference, simulate, stick_slip_reference
from granfault.errors import InvalidParameterError

__all__ = ["CASES", "DEFAULT_DTS", "SAMPLE_EVERY", "work_precision"]

#: Step sizes of the study (each divides the 0.5 sampling interval).
DEFAULT_DTS = (2e-2, 1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4)
SAMPLE_EVERY = 0.5
CASES = ("stick_slip", "bouncing")


def _case(case: str):
    """(params, t_end, compared column, reference column values, reference metadata)."""
    if case == "stick_slip":
        p = BlockParams(model="A")
        t_end = 100.0
        t = np.arange(0.0, t_end + 1e-9, SAMPLE_EVERY)
        ref = stick_slip_reference(p, t)
        return p, t_end, "x", ref["x"].to_numpy(), {"reference": "piecewise-analytic"}
    if case == "bouncing":
        f = 1.0
        p = BlockParams(model="A", freq=f, amp=2.0 / (2 * math.pi * f) ** 2)
        t_end = 5.0
        t = np.arange(0.0, t_end + 1e-9, SAMPLE_EVERY)
        ref = bouncing_reference(p, t)
        return p, t_end, "z", ref["z"].to_numpy(), {"reference": "piecewise-analytic"}
    raise InvalidParameterError(f"invalid parameter `case` = {case!r}: use one of {CASES}")


def work_precision(cases=CASES, dts=DEFAULT_DTS, *, repeats: int = 3) -> tuple[pl.DataFrame, dict]:
    """Error and wall time for every (case, scheme, dt); returns ``(table, metadata)``."""
    if int(repeats) < 1:
        raise InvalidParameterError(f"invalid parameter `repeats` = {repeats!r}: must be >= 1")
    for dt in dts:
        k = SAMPLE_EVERY / dt
        if not (dt > 0 and abs(k - round(k)) < 1e-9):
            raise InvalidParameterError(
                f"invalid parameter `dts`: {dt!r} must be > 0 and divide {SAMPLE_EVERY}")
    rows: list[dict[str, Any]] = []
    meta: dict[str, Any] = {"sample_every": SAMPLE_EVERY, "repeats": int(repeats), "cases": {}}
    schemes: tuple[Scheme, ...] = ("fixed", "event")
    for case in cases:
        p, t_end, col, ref, info = _case(case)
        meta["cases"][case] = {"params": p.to_dict(), "t_end": t_end, "compared": col, **info}
        for scheme in schemes:
            for dt in dts:
                runs = [simulate(p, dt=dt, t_end=t_end, t_transient=0.0, scheme=scheme,
                                 record_every=round(SAMPLE_EVERY / dt)) for _ in range(int(repeats))]
                best, run = min(r.wall_seconds for r in runs), runs[-1]
                err = float(np.max(np.abs(run.trajectory[col].to_numpy() - ref)))
                rows.append({"case": case, "scheme": f"{scheme}_rk4", "dt": dt, "error": err,
                             "wall_seconds": best, "n_rhs": int(run.summary["n_rhs"])})
    return pl.DataFrame(rows), meta
