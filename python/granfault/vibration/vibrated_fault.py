"""The vibrated fault (Capozza et al., review §3b): the granular fault with its bottom plate
vibrating vertically as Z(t) = A sin(2πf t), friction μ = F_L/F_N recorded.

The fault is built and prepared as :class:`granfault.Fault` (no gravity, pressure P0 on the top
plate, spring drive at V); then the bottom plate's z law becomes a vibration starting from its
current height with zero phase at the switch time, Z = z_0 + A sin(2πf (t − t_0)). Friction is
μ = F_L/F_N with F_L the spring force k_d (V t − X) and F_N = P0 Lx Ly (the fault's
``spring_force`` and ``pressure`` columns; ``friction`` = shear stress/pressure).

Theory (review Eqs. 3.9–3.10, :mod:`granfault.vibration.theory`): F_N = P0 Lx Ly, M = M_p + M_top with
M_p the gouge mass, A the amplitude and η Capozza's viscous damping. The fault's grains feel the
bath −m η v when ``FaultParams.damping`` = η > 0 (lab-frame velocity: a layer moving with the
plate at Ż feels M_p η Ż, the damping force of Eq. 3.9); the theory then uses the same η. With
η = 0 (the review's fault) all dissipation is in the contacts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError
from granfault.fault.scene import BOTTOM, TOP, Fault, FaultParams
from granfault.laws import Vibration
from granfault.vibration.theory import capozza_f1, capozza_f2

__all__ = [
    "DEFAULT_TRANSIENT",
    "DEFAULT_WINDOW",
    "SMALL_FAULT",
    "detect_friction_drop",
    "friction_stats",
    "masses",
    "measure_friction",
    "prepare_vibrated",
    "scan_fault",
    "theory_frequencies",
    "vibrate_bottom",
]

#: Default fault of the scans (a choice: the conftest-sized 5 × 5, W = 3 fault with the quick
#: preset's pre-stretch, ~300 spheres: a point costs a few seconds on one core).
SMALL_FAULT: dict[str, Any] = dict(lx=5.0, ly=5.0, width=3.0, compress_time=10.0, thermalize_time=10.0, relax_time=10.0,
                   kick_interval=5.0, prestretch=0.9)
#: Default transient and window (time units; a choice: the spring end travels V·window = 3 d,
#: several microslip cycles of the small fault, and the transient lets the drive settle).
DEFAULT_TRANSIENT = 50.0
DEFAULT_WINDOW = 300.0


def prepare_vibrated(params: FaultParams, *, threads: int = 1) -> Fault:
    """A prepared fault ready to be vibrated (``Fault.from_params``).

    Its gap bounds follow the plates (``z_relative_to``), so a vibrated layer may dilate and
    lift the top plate by several d; only a grain passing a plate stops the run.
    """
    return Fault.from_params(params, threads=threads)


def vibrate_bottom(fault: Fault, *, amplitude: float, frequency: float) -> Fault:
    """Make the fault's bottom plate vibrate from now on (in place; returns the fault). When the
    period holds fewer than :data:`~granfault.vibration.bed.STEPS_PER_PERIOD` steps, the time
    step is lowered to that fraction of the period (as the shaken bed does)."""
    from granfault.vibration.bed import resolve_vibration

    if not (math.isfinite(amplitude) and amplitude >= 0):
        raise InvalidParameterError(f"invalid parameter `amplitude`: A must be >= 0, got {amplitude}")
    if not (math.isfinite(frequency) and frequency > 0):
        raise InvalidParameterError(
            f"invalid parameter `frequency`: f must be > 0 (cycles per unit time), got {frequency}")
    resolve_vibration(fault, frequency)
    z0 = fault.body(BOTTOM).pos[2]
    fault.set_law(BOTTOM, "z", Vibration(amplitude=amplitude, frequency=frequency, base=z0,
                                         phase=-2 * math.pi * frequency * fault.time))
    return fault


def masses(fault: Fault) -> dict[str, float]:
    """M_p (gouge), M_top and F_N = P0 Lx Ly of a fault."""
    p = fault.params
    return {"mass_layer": float(fault.masses().sum()), "mass_top": float(fault.body(TOP).mass),
            "normal_force": p.pressure * p.area}


def theory_frequencies(fault: Fault, amplitude: float, *, damping: float = 0.0) -> dict[str, float]:
    """Capozza f1 (Eq. 3.9) and f2 (Eq. 3.10), in cycles per unit time, for this fault and A."""
    m = masses(fault)
    mt = m["mass_layer"] + m["mass_top"]
    return {"f1": capozza_f1(normal_force=m["normal_force"], mass_total=mt, mass_layer=m["mass_layer"],
                             amplitude=amplitude, damping=damping),
            "f2": capozza_f2(normal_force=m["normal_force"], mass_total=mt, amplitude=amplitude)}


def measure_friction(fault: Fault, *, transient: float, window: float, blocks: int = 10) -> dict[str, float]:
    """Run ``transient`` then ``window``; ⟨μ⟩ = ⟨F_L⟩/F_N over the window and its block error."""
    fault.run(until=fault.time + transient)
    t0 = fault.time
    fault.run(until=t0 + window)
    ts = fault.timeseries().filter(pl.col("t") > t0)
    return friction_stats(ts, fault.params.pressure * fault.params.area, blocks=blocks)


def friction_stats(ts: pl.DataFrame, normal_force: float, *, blocks: int = 10) -> dict[str, float]:
    mu = ts.get_column("spring_force").to_numpy() / normal_force
    if len(mu) < blocks:
        return {"mu": float(mu.mean()) if len(mu) else math.nan, "mu_err": math.nan, "n": len(mu)}
    bm = np.array([b.mean() for b in np.array_split(mu, blocks)])
    return {"mu": float(mu.mean()), "mu_err": float(bm.std(ddof=1) / math.sqrt(blocks)), "n": len(mu),
            "plate_velocity": float(np.mean(ts.get_column("plate_vx").to_numpy()))}


def _friction_point(state: bytes, params: dict[str, Any], preparation: dict[str, Any], frequency: float,
                    amplitude: float, transient: float, window: float) -> dict[str, Any]:
    """Sweep task: restore the prepared fault, vibrate it at ``frequency`` (0: static), run
    ``transient`` then ``window`` and measure μ (:func:`friction_stats`); ``status`` is "ok" or
    "unstable: <reason> at step <n>", ``gap_end`` the final plate gap."""
    from granfault.errors import InstabilityError
    from granfault.fault.scene import params_from_dict

    fault = Fault.restore(state, params_from_dict(params), preparation)
    if frequency > 0:
        vibrate_bottom(fault, amplitude=amplitude, frequency=frequency)
    t0 = fault.time
    try:
        fault.run(until=t0 + transient)
        fault.run(until=t0 + transient + window)
    except InstabilityError as exc:
        return {"mu": None, "mu_err": None, "status": f"unstable: {exc.reason} at step {exc.step}",
                "gap_end": fault.gap()}
    ts = fault.timeseries().filter(pl.col("t") > t0 + transient)
    return {**friction_stats(ts, masses(fault)["normal_force"]), "status": "ok", "gap_end": fault.gap()}


def scan_fault(params: FaultParams, frequencies: Sequence[float], *, amplitude: float,
               transient: float = DEFAULT_TRANSIENT, window: float = DEFAULT_WINDOW, workers: int = 1,
               client: Any = None, progress: bool = False, include_static: bool = True) -> pl.DataFrame:
    """μ(f) of the vibrated fault: one prepared fault, vibrated at each f from its state, each
    f one task of :func:`granfault.sweep.sweep` (``workers`` local processes or a Dask ``client``;
    the table is the same bit for bit). ``include_static`` adds the unvibrated reference (f = 0 row).

    Columns: f, A, eta, mu, mu_err, plate_velocity, f1_theory, f2_theory (Eqs. 3.9–3.10 with the
    fault's η = ``params.damping``), f1_theory_undamped (Eq. 3.9 at η = 0), f_over_f1,
    gamma_eff = A(2πf)² M/F_N (the plate acceleration over the load per unit mass), status, gap_end.
    """
    from granfault.sweep import sweep

    if not (math.isfinite(amplitude) and amplitude > 0):
        raise InvalidParameterError(f"invalid parameter `amplitude`: A must be > 0, got {amplitude}")
    base = prepare_vibrated(params)
    th = theory_frequencies(base, amplitude, damping=params.damping)
    th_undamped = theory_frequencies(base, amplitude)
    m = masses(base)
    mt = m["mass_layer"] + m["mass_top"]
    fs = ([0.0] if include_static else []) + [float(f) for f in frequencies]
    state, pdict = base.to_bytes(), asdict(base.params)
    results = sweep(_friction_point, [(state, pdict, base.preparation, f, amplitude, transient, window) for f in fs],
                    workers=workers, client=client, progress=progress)
    rows = []
    for f, st in zip(fs, results):
        rows.append({"f": f, "A": amplitude if f > 0 else 0.0, "eta": params.damping, "seed": params.seed,
                     "mu": st["mu"], "mu_err": st["mu_err"],
                     "plate_velocity": st.get("plate_velocity"), "f1_theory": th["f1"],
                     "f1_theory_undamped": th_undamped["f1"],
                     "f2_theory": th["f2"], "f_over_f1": f / th["f1"],
                     "gamma_eff": amplitude * (2 * math.pi * f) ** 2 * mt / m["normal_force"],
                     "status": st["status"], "gap_end": st["gap_end"]})
    return pl.DataFrame(rows)


def detect_friction_drop(f, mu, *, level: float = 0.5) -> dict[str, float]:
    """f1 and f2 on μ(f): where μ first drops below, then recovers above, the midpoint between
    the static μ (first point) and the minimum (``level`` = 0.5 — a choice, as for the bed)."""
    f = np.asarray(f, float)
    mu = np.asarray(mu, float)
    o = np.argsort(f)
    f, mu = f[o], mu[o]
    k = int(np.argmin(mu))
    thr = mu[k] + level * (mu[0] - mu[k])
    f1 = f2 = math.nan
    for i in range(k, 0, -1):
        if mu[i - 1] > thr >= mu[i]:
            f1 = f[i - 1] + (mu[i - 1] - thr) * (f[i] - f[i - 1]) / (mu[i - 1] - mu[i])
            break
    for i in range(k, len(f) - 1):
        if mu[i] <= thr < mu[i + 1]:
            f2 = f[i] + (thr - mu[i]) * (f[i + 1] - f[i]) / (mu[i + 1] - mu[i])
            break
    return {"f1": float(f1), "f2": float(f2), "f_min": float(f[k]), "mu_static": float(mu[0]), "mu_min": float(mu[k])}
