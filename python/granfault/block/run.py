"""Single runs of a block: trajectories, events and the order parameter φ.

φ = ⟨(ẋ' − V_d)²⟩_{t_a}/V_d² (review Eq. 3.8) is averaged by the trapezoidal rule over every
(sub-)step of the window [t_transient, t_end], t_a = t_end − t_transient (both rounded to whole
steps). φ = 0 for steady sliding at V_d; in stick-slip φ is of order 1 or larger.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import polars as pl

from granfault import _core
from granfault.block.params import BlockParams
from granfault.errors import InvalidParameterError

__all__ = [
    "SCHEMES",
    "BlockRun",
    "Scheme",
    "bouncing_reference",
    "simulate",
    "stick_slip_reference",
    "stick_slip_reset_times",
]

#: The integrators: event-located RK4 (default) or fixed-step RK4.
Scheme = Literal["event", "fixed"]
SCHEMES: tuple[Scheme, ...] = ("event", "fixed")


@dataclass(frozen=True)
class BlockRun:
    """Result of :func:`simulate`.

    Attributes
    ----------
    summary : dict
        ``phi``, ``t_avg``, ``mean_v_ratio`` (⟨ẋ'⟩/V_d), ``flight_fraction``,
        ``unloaded_fraction``, ``stuck_fraction`` (|ẋ'| < 0.1 V_d), ``n_touchdowns``,
        ``n_liftoffs``, ``n_resets`` (all over the averaging window), ``n_rhs`` (whole run).
    trajectory : polars.DataFrame
        Columns t, x, v, z, w, f_shear (F), normal (N, 0 in flight), overlap (δ), mode
        (0 flight, 1 loaded, 2 unloaded: in contact with F pinned at 0).
    events : polars.DataFrame
        Columns t, kind (touch_down, lift_off, unload, load, reset), f_before (F just before),
        normal (N at the event). Empty unless ``record_events``.
    wall_seconds : float
        Wall time of the native integration loop.
    """

    params: BlockParams
    summary: dict
    trajectory: pl.DataFrame
    events: pl.DataFrame
    wall_seconds: float

    @property
    def phi(self) -> float:
        return float(self.summary["phi"])


#: Most steps one block run may take (t_end/dt): beyond it a run would take hours.
MAX_STEPS = 1e10


def _check_run(dt: float, t_end: float, t_transient: float, scheme: str) -> None:
    for name, value in (("dt", dt), ("t_end", t_end)):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
            raise InvalidParameterError(f"invalid parameter `{name}` = {value!r}: must be finite and > 0")
    if t_end / dt > MAX_STEPS:
        raise InvalidParameterError(f"invalid parameter `t_end` = {t_end!r}: t_end/dt = {t_end / dt:.3g} steps, more "
                                    f"than {MAX_STEPS:g}; shorten the run or raise dt")
    if (not isinstance(t_transient, (int, float)) or not math.isfinite(t_transient) or t_transient < 0
            or t_transient >= t_end):
        raise InvalidParameterError(
            f"invalid parameter `t_transient` = {t_transient!r}: use 0 <= t_transient < t_end = {t_end}")
    if scheme not in SCHEMES:
        raise InvalidParameterError(f"invalid parameter `scheme` = {scheme!r}: use 'event' or 'fixed'")


def simulate(params: BlockParams, *, dt: float = 2e-3, t_end: float = 500.0,
             t_transient: float = 100.0, scheme: Scheme = "event", record_every: int = 0,
             record_events: bool = False, root_tol: float = 1e-12) -> BlockRun:
    """Integrate one block from rest (x' = 0, static overlap, moving with the plate).

    Parameters
    ----------
    params : BlockParams
        The model and its parameters.
    dt : float
        Time step (time units sqrt(m/k_d)). Default 2e-3 (100 steps per contact period).
    t_end : float
        End time (absolute; the run starts at t = 0). Default 500.
    t_transient : float
        Start of the averaging window of φ. Default 100.
    scheme : {"event", "fixed"}
        ``"event"``: RK4 with contact on/off, unloading and the Coulomb reset located by root
        finding inside the step; ``"fixed"``: naive RK4 with Θ in the stages and the reset
        checked after each step (the baseline of the work-precision study).
    record_every : int
        Store the state every this many steps (0: only the summary). Default 0.
    record_events : bool
        Store every event. Default False.
    root_tol : float
        Tolerance on event times (event scheme). Default 1e-12.
    """
    if not isinstance(params, BlockParams):
        raise InvalidParameterError("invalid parameter `params`: pass a BlockParams")
    _check_run(dt, t_end, t_transient, scheme)
    if int(record_every) < 0:
        raise InvalidParameterError(f"invalid parameter `record_every` = {record_every!r}: must be >= 0")
    out = _core.block_run(params.to_dict(), dt=float(dt), t_end=float(t_end),
                          t_transient=float(t_transient), scheme=scheme,
                          record_every=int(record_every), record_events=bool(record_events),
                          root_tol=float(root_tol))
    traj = pl.DataFrame({k: np.asarray(v) for k, v in out["trajectory"].items()})
    ev = out["events"]
    events = pl.DataFrame({"t": np.asarray(ev["t"]), "kind": pl.Series(ev["kind"], dtype=pl.Utf8),
                           "f_before": np.asarray(ev["f_before"]), "normal": np.asarray(ev["normal"])})
    return BlockRun(params=params, summary=dict(out["summary"]), trajectory=traj, events=events,
                    wall_seconds=float(out["wall_seconds"]))


def stick_slip_reference(params: BlockParams, t) -> pl.DataFrame:
    """Exact (piecewise-analytic) solution of model A without vibration at times ``t``.

    Between resets Eq. 3.3 is a damped linear oscillator in closed form; resets are located by
    bisection to machine precision. Columns t, x, v, f_shear; the reset times come from
    :func:`stick_slip_reset_times`.
    """
    out = _core.block_stick_slip_reference(params.to_dict(), np.ascontiguousarray(t, dtype=float))
    return pl.DataFrame({k: np.asarray(out[k]) for k in ("t", "x", "v", "f_shear")})


def stick_slip_reset_times(params: BlockParams, t_end: float) -> np.ndarray:
    """Times of the Coulomb resets of the exact unvibrated solution up to ``t_end``."""
    out = _core.block_stick_slip_reference(params.to_dict(), np.array([float(t_end)]))
    return np.asarray(out["reset_times"])


def bouncing_reference(params: BlockParams, t) -> pl.DataFrame:
    """Exact (piecewise-analytic) normal motion of model A on the vibrating plate at times ``t``.

    In contact Eq. 3.2 is a damped oscillator driven by the plate (closed form), in flight a
    parabola; touch-downs and lift-offs are located by bisection to machine precision. The block
    starts as :func:`simulate` starts it. Columns t, z, w.
    """
    out = _core.block_bouncing_reference(params.to_dict(), np.ascontiguousarray(t, dtype=float))
    return pl.DataFrame({k: np.asarray(out[k]) for k in ("t", "z", "w")})
