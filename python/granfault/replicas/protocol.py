"""Replica protocols of the granular fault (docs/model.md §4; review §2b and §4c).

Every protocol starts from a copy (a *replica*) of a running fault at its current time t, with
the drive stopped (V = 0: the spring's far end is frozen where it is), and compares a perturbed
replica with an unperturbed one branched from the same state. Replicas are exact copies
(``Fault.clone`` or the saved state bytes), so the unperturbed replica continues bit for bit
like the original would with V = 0, and any difference is caused by the perturbation alone.

Perturbations (:class:`Perturbation`)
-------------------------------------
Applied on the top plate from the branch time t for a duration τ, with t_p ∈ [t, t + τ):

- ``"P+"`` / ``"P-"``: the confining pressure changes by ±(α P0/2)[1 − sin(π/2 + ω(t_p − t))]
  = ±(α P0/2)[1 − cos ω(t_p − t)]; the plate's z force is −P·A (A = Lx·Ly), so P+ adds a
  z-force pulse of amplitude −α P0 A and P− one of +α P0 A.
- ``"sigma+"`` / ``"sigma-"``: the shear stress changes by ±(α σ(t)/2)[1 − cos ω(t_p − t)],
  σ(t) the shear stress at the branch time: an x-force pulse of amplitude ±α σ(t) A.
- ``"drop"``: the short pressure drop of the susceptibility, P0 → (1 − α) P0 for δt = 0.1
  (a square z-force pulse of +α P0 A).

Resolution: a period 2π/ω must be resolved by at least :data:`MIN_STEPS_PER_PERIOD` time steps
(**choice**, 10: a raised cosine sampled at fewer points per period loses its shape; at the
review's top frequency, n = τω/2π = 10³ pulses in τ = 10, a period is 2 steps of 5e-3). Below
that the perturbation is refused with :class:`InvalidParameterError` saying the number of steps;
below :data:`WARN_STEPS_PER_PERIOD` (20) it runs with a :class:`UnderResolvedWarning`.

Responses
---------
Δx = x_α(t + τ + t_obs) − x_0(t + τ + t_obs), the top-plate displacement caused by the
perturbation; Π± = Δx/(α P0) for P±, Σ± = Δx/(α σ(t)) for σ±. ``t_obs`` is an observation
delay after the perturbation ends (**choice**, default 0: the review's x_α(t + τ)); with V = 0
a slip triggered during the perturbation keeps running after it, and a positive ``t_obs``
lets Δx contain it. The time advance Δt_a and the tables of Π(t) are in
:mod:`granfault.replicas.response`; the scan over grids is :mod:`granfault.replicas.scan`.

Susceptibility (:func:`susceptibility`)
---------------------------------------
χ_α(t) = (1/(α P0)) sqrt((1/N) Σ_i |r_i^α − r_i^0|²) between the *asymptotic* (at rest) grain
positions (unwrapped) of the replica perturbed by the pressure drop and the unperturbed one.
Only backbone grains enter: rattlers (:func:`rattlers`, fewer than :data:`MIN_CONTACTS`
contacts with the backbone, removed iteratively) of either replica are left out. The "at rest"
criterion is :class:`RestCriterion` (a choice, documented there, with its convergence check).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from granfault.errors import InvalidParameterError, InvalidTypeError

__all__ = [
    "DEFAULT_TAU",
    "DROP",
    "DROP_DURATION",
    "KINDS",
    "MIN_CONTACTS",
    "MIN_STEPS_PER_PERIOD",
    "PERIODIC_KINDS",
    "WARN_STEPS_PER_PERIOD",
    "Perturbation",
    "RestCriterion",
    "UnderResolvedWarning",
    "branch",
    "branch_from_bytes",
    "chi_from_positions",
    "periodic",
    "plate_x",
    "pressure_drop",
    "rattlers",
    "response",
    "responses",
    "ringing_spectrum",
    "susceptibilities",
    "susceptibility",
]

#: Periodic kinds of perturbation (docs/model.md §4) and the pressure drop of the susceptibility.
PERIODIC_KINDS = ("P+", "P-", "sigma+", "sigma-")
DROP = "drop"
KINDS = PERIODIC_KINDS + (DROP,)

#: Fewest time steps per period 2π/ω that a perturbation may have (choice; see module doc).
MIN_STEPS_PER_PERIOD = 10.0
#: Below this many steps per period a perturbation runs with a warning (choice).
WARN_STEPS_PER_PERIOD = 20.0
#: Duration δt of the pressure drop of the susceptibility (review §2b).
DROP_DURATION = 0.1
#: Duration τ of the periodic perturbations (review §4c).
DEFAULT_TAU = 10.0


class UnderResolvedWarning(UserWarning):
    """A perturbation's period is resolved by fewer than WARN_STEPS_PER_PERIOD time steps."""


def _finite(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidTypeError(f"invalid argument `{name}`: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameterError(f"invalid parameter `{name}`: must be finite, got {v}")
    return v


@dataclass(frozen=True)
class Perturbation:
    """A perturbation of the top plate, applied from the branch time t for a duration ``tau``.

    kind : ``"P+"``, ``"P-"``, ``"sigma+"``, ``"sigma-"`` (periodic, docs/model.md §4) or ``"drop"``
        (square pressure drop of the susceptibility).
    alpha : relative amplitude α ≥ 0 (α = 0 is allowed and leaves the replica unchanged:
        Δx = 0 exactly; the review's linear regime is α < 0.05).
    omega : angular frequency ω > 0 of the periodic kinds (time units⁻¹); None for ``"drop"``.
    tau : duration τ > 0 (default 10 for periodic kinds, review §4c; 0.1 for the drop, §2b).

    Build them with :func:`periodic` and :func:`pressure_drop`. Invalid values raise
    :class:`InvalidParameterError` naming the parameter.
    """

    kind: str
    alpha: float
    omega: float | None
    tau: float

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InvalidParameterError(
                f"invalid parameter `kind`: {self.kind!r} is not a perturbation; choose one of {list(KINDS)}")
        a = _finite(self.alpha, "alpha")
        if a < 0:
            raise InvalidParameterError(
                f"invalid parameter `alpha`: the relative amplitude must be >= 0, got {a} "
                "(the sign of the perturbation is in its kind: P+/P-, sigma+/sigma-)")
        tau = _finite(self.tau, "tau")
        if tau <= 0:
            raise InvalidParameterError(f"invalid parameter `tau`: the duration must be > 0, got {tau}")
        if self.kind == DROP:
            if self.omega is not None:
                raise InvalidParameterError("invalid parameter `omega`: the pressure drop is a square pulse; "
                                            "pass omega=None")
        else:
            if self.omega is None:
                raise InvalidParameterError(f"invalid parameter `omega`: kind {self.kind!r} needs an angular "
                                            "frequency > 0")
            w = _finite(self.omega, "omega")
            if w <= 0:
                raise InvalidParameterError(
                    f"invalid parameter `omega`: the angular frequency must be > 0, got {w}")
            object.__setattr__(self, "omega", w)
        object.__setattr__(self, "alpha", a)
        object.__setattr__(self, "tau", tau)

    # -- description ----------------------------------------------------------------------
    @property
    def response_name(self) -> str:
        """``"Pi"`` for pressure perturbations (Π = Δx/(α P0)), ``"Sigma"`` for shear ones."""
        return "Sigma" if self.kind.startswith("sigma") else "Pi"

    @property
    def n_pulses(self) -> float:
        """n = τω/2π, the number of pulses (0 for the drop)."""
        return 0.0 if self.omega is None else self.tau * self.omega / (2 * math.pi)

    def steps_per_period(self, dt: float) -> float:
        """Time steps per period 2π/ω (inf for the square drop)."""
        return math.inf if self.omega is None else 2 * math.pi / (self.omega * dt)

    def check_resolution(self, dt: float, *, min_steps: float = MIN_STEPS_PER_PERIOD,
                         warn_steps: float = WARN_STEPS_PER_PERIOD) -> float:
        """Refuse a period resolved by fewer than ``min_steps`` steps, warn below ``warn_steps``.

        Returns the number of steps per period. The duration must also span at least one step.
        """
        if self.tau < dt:
            raise InvalidParameterError(
                f"invalid parameter `tau`: the duration {self.tau} is shorter than one time step "
                f"dt = {dt}; the perturbation would not act")
        n = self.steps_per_period(dt)
        if self.omega is None:  # the square drop: no period to resolve
            return n
        if n < min_steps:
            raise InvalidParameterError(
                f"invalid parameter `omega`: ω = {self.omega:.6g} ({self.omega / math.pi:.4g}π) gives a period "
                f"of {n:.3g} time steps (dt = {dt}), fewer than the {min_steps:g} required; lower ω below "
                f"{2 * math.pi / (min_steps * dt):.6g} or lower dt")
        if n < warn_steps:
            warnings.warn(f"perturbation {self.kind} at ω = {self.omega:.6g}: a period is only {n:.3g} time steps "
                          f"(dt = {dt}); below {warn_steps:g} the raised cosine is coarsely sampled",
                          UnderResolvedWarning, stacklevel=2)
        return n

    def normalisation(self, *, pressure: float, sigma: float) -> float:
        """α P0 for pressure kinds, α σ(t) for shear kinds: Π or Σ = Δx / normalisation."""
        return self.alpha * (sigma if self.kind.startswith("sigma") else pressure)

    def force_amplitude(self, fault, *, sigma: float | None = None) -> tuple[str, float]:
        """(axis, amplitude) of the force pulse on the top plate for this fault.

        ``sigma`` is σ(t) at the branch time (default: ``fault.shear_stress()`` now).
        """
        area = fault.params.area
        p0 = fault.params.pressure
        if self.kind == "P+":
            return "z", -self.alpha * p0 * area
        if self.kind in ("P-", DROP):
            return "z", +self.alpha * p0 * area
        s = fault.shear_stress() if sigma is None else sigma
        return "x", (1.0 if self.kind == "sigma+" else -1.0) * self.alpha * s * area

    def apply(self, fault, *, sigma: float | None = None, check: bool = True) -> None:
        """Add the force pulse to ``fault``'s top plate, starting at ``fault.time``.

        ``check`` applies :meth:`check_resolution` with the fault's dt first.
        """
        from granfault.fault.scene import TOP

        if check:
            self.check_resolution(fault.dt)
        axis, amp = self.force_amplitude(fault, sigma=sigma)
        try:
            fault.add_pulse(TOP, axis, amp, t_start=fault.time, duration=self.tau, omega=self.omega)
        except InvalidParameterError as e:
            raise InvalidParameterError(f"cannot apply {self.kind} to the top plate's {axis} motion: {e}") from e

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def periodic(kind: str, *, alpha: float, omega: float, tau: float = DEFAULT_TAU) -> Perturbation:
    """A periodic perturbation P± or σ± (docs/model.md §4) of amplitude α, frequency ω, duration τ.

    Example: ``periodic("P-", alpha=0.01, omega=1.4 * math.pi)`` lowers the pressure by up to
    1 % of P0 in 7 raised-cosine pulses over τ = 10.
    """
    if kind not in PERIODIC_KINDS:
        raise InvalidParameterError(
            f"invalid parameter `kind`: {kind!r}; periodic perturbations are {list(PERIODIC_KINDS)}")
    return Perturbation(kind, alpha, omega, tau)


def pressure_drop(alpha: float, *, duration: float = DROP_DURATION) -> Perturbation:
    """The susceptibility's perturbation: P0 lowered by α P0 for ``duration`` (default 0.1)."""
    return Perturbation(DROP, alpha, None, duration)


# -- branching ------------------------------------------------------------------------------
def branch(fault, *, stop_drive: bool = True, record: bool = False):
    """A replica of ``fault`` at its current time: an exact copy with the drive stopped.

    stop_drive : set V = 0 (default True, as every replica protocol requires); the spring's far
        end stays where it is, so σ changes only through the plate's own motion.
    record : keep the time-series recorder on (default False: replicas need no time series,
        and recording does not change the dynamics).
    """
    rep = fault.clone()
    _prepare_replica(rep, stop_drive, record)
    return rep


def branch_from_bytes(state: bytes, params, preparation: dict[str, Any] | None = None, *,
                      stop_drive: bool = True, record: bool = False, threads: int = 1):
    """A replica restored from saved state bytes (``Fault.to_bytes``): see :func:`branch`."""
    from granfault.fault.scene import Fault

    rep = Fault.restore(bytes(state), params, preparation or {}, threads=threads)
    _prepare_replica(rep, stop_drive, record)
    return rep


def _prepare_replica(rep, stop_drive: bool, record: bool) -> None:
    if not record:
        rep.record(None)
        rep._series = []
    if stop_drive:
        rep.set_drive_velocity(0.0)


def plate_x(fault) -> float:
    """x of the top plate (unwrapped: it keeps counting past Lx)."""
    from granfault.fault.scene import TOP

    return float(fault.body(TOP).pos[0])


# -- responses ------------------------------------------------------------------------------
def responses(fault, perturbations: Sequence[Perturbation], *, t_obs: float = 0.0,
              threads: int = 1) -> list[dict[str, Any]]:
    """Responses Δx, Π or Σ of ``fault`` (at its current time t) to each perturbation.

    One unperturbed replica per distinct τ and one perturbed replica per perturbation are
    branched (drive stopped) and run together in Rust (:func:`granfault.run_many`, no GIL) to
    t + τ + ``t_obs``. ``fault`` itself is not advanced.

    Returns one dict per perturbation (same order): ``t``, ``kind``, ``alpha``, ``omega``,
    ``tau``, ``t_obs``, ``steps_per_period``, ``sigma_t`` (σ at t), ``x_ref``, ``x_pert``,
    ``dx``, ``response`` (Π or Σ; NaN for α = 0) and ``response_name``.
    """
    from granfault.system import run_many

    t_obs = _finite(t_obs, "t_obs")
    if t_obs < 0:
        raise InvalidParameterError(f"invalid parameter `t_obs`: must be >= 0, got {t_obs}")
    for p in perturbations:
        if not isinstance(p, Perturbation):
            raise InvalidTypeError(f"invalid argument `perturbations`: expected Perturbation objects, got {p!r}")
        p.check_resolution(fault.dt)
    t0 = fault.time
    base = branch(fault)
    sigma = base.shear_stress()  # σ(t): with V = 0 set at t it equals the driven σ(t)
    p0 = fault.params.pressure
    out: list[dict[str, Any] | None] = [None] * len(perturbations)
    for tau in sorted({p.tau for p in perturbations}):
        idx = [k for k, p in enumerate(perturbations) if p.tau == tau]
        ref = base.clone()
        perts = []
        for k in idx:
            r = base.clone()
            perturbations[k].apply(r, sigma=sigma, check=False)
            perts.append(r)
        run_many([ref] + perts, until=t0 + tau + t_obs, threads=threads)
        x0 = plate_x(ref)
        for k, r in zip(idx, perts):
            p = perturbations[k]
            xa = plate_x(r)
            dx = xa - x0
            norm = p.normalisation(pressure=p0, sigma=sigma)
            out[k] = {"t": t0, "kind": p.kind, "alpha": p.alpha, "omega": p.omega, "tau": p.tau, "t_obs": t_obs,
                      "steps_per_period": p.steps_per_period(fault.dt), "sigma_t": sigma, "x_ref": x0,
                      "x_pert": xa, "dx": dx, "response": dx / norm if norm != 0 else math.nan,
                      "response_name": p.response_name}
    return out  # type: ignore[return-value]


def response(fault, perturbation: Perturbation, *, t_obs: float = 0.0, threads: int = 1) -> dict[str, Any]:
    """Response of ``fault`` at its current time to one perturbation (see :func:`responses`).

    Example::

        r = response(fault, periodic("P-", alpha=0.01, omega=1.4 * math.pi))
        r["dx"], r["response"]          # Δx (d) and Π− = Δx/(α P0)
    """
    return responses(fault, [perturbation], t_obs=t_obs, threads=threads)[0]


# -- susceptibility -------------------------------------------------------------------------
#: Rattler criterion (choice): a grain with fewer than this many contacts with the backbone
#: (grains or plate spheres) is a rattler; removed iteratively. With one contact a grain cannot
#: be in force balance, with two only when both forces are collinear (a measure-zero case), so
#: < 3 contacts cannot carry a generic load. (The stricter d + 1 = 4, applied iteratively, is a
#: 4-core of a contact network of mean coordination ≈ 4.7 and removes almost every grain of the
#: paper-geometry fault: 1145 of 1146 at t = 4000 of the quick run; 3 removes 74, 6.5 %.)
MIN_CONTACTS = 3


def rattlers(fault, *, min_contacts: int = MIN_CONTACTS) -> np.ndarray:
    """Boolean mask over the grains: True for a rattler (see :data:`MIN_CONTACTS`).

    Contacts are the touching pairs now (``fault.contacts()``, overlap > 0); plate spheres
    always count as backbone. Grains with fewer than ``min_contacts`` contacts with non-rattlers
    are removed, and the count is repeated until nothing changes (a grain held only by
    rattlers is a rattler too).
    """
    n = len(fault.positions())
    c = fault.contacts()
    i, j = c["i"].to_numpy(), c["j"].to_numpy()
    keep = c["overlap"].to_numpy() > 0
    i, j = i[keep], j[keep]
    ratt = np.zeros(n, bool)
    while True:
        back_i = (i >= n) | ~ratt[np.minimum(i, n - 1)]
        back_j = (j >= n) | ~ratt[np.minimum(j, n - 1)]
        cnt = np.zeros(n, np.int64)
        gi, gj = i < n, j < n
        np.add.at(cnt, i[gi & back_j], 1)
        np.add.at(cnt, j[gj & back_i], 1)
        new = ~ratt & (cnt < min_contacts)
        if not new.any():
            return ratt
        ratt |= new


@dataclass(frozen=True)
class RestCriterion:
    """When a replica counts as at rest, for the asymptotic positions of χ_α (a choice).

    ``statistic = "backbone_max"`` (default): the *largest* speed over the backbone grains
    (rattlers out, :func:`rattlers` with ``min_contacts``) and the top plate's speed are both
    below ``v_rest``. ``"median"``: the median speed over all grains (the earlier criterion,
    kept for comparison; much looser: half the grains may still move).

    The pair (perturbed, unperturbed) is compared at the first check, every ``check_every``
    time units after the perturbation ends, at which *both* are at rest. Convergence check:
    the pair then runs on until both are at rest by ``v_rest / tighten`` and is compared again
    (``chi_tight``; ``chi_change`` = |chi_tight/chi − 1|): when χ has stopped changing under a
    10× tighter criterion, the criterion is tight enough. A pair not at rest by ``max_time``
    after the branch is compared then and flagged (``at_rest = False``: it is slipping, χ is a
    lower bound of a diverging quantity).

    Defaults (choices): ``v_rest = 1e-4`` d per time unit (1 % of the drive velocity V = 0.01,
    now for every backbone grain), ``tighten = 10``, ``check_every = 1``, ``max_time = 200``.
    """

    v_rest: float = 1e-4
    check_every: float = 1.0
    max_time: float = 200.0
    statistic: str = "backbone_max"
    min_contacts: int = MIN_CONTACTS
    tighten: float = 10.0

    def __post_init__(self) -> None:
        for name in ("v_rest", "check_every", "max_time", "tighten"):
            v = _finite(getattr(self, name), name)
            if v <= 0:
                raise InvalidParameterError(f"invalid parameter `{name}`: must be > 0, got {v}")
        if self.tighten < 1:
            raise InvalidParameterError(f"invalid parameter `tighten`: must be >= 1, got {self.tighten}")
        if self.statistic not in ("backbone_max", "median"):
            raise InvalidParameterError(f"invalid parameter `statistic`: {self.statistic!r}; "
                                        "choose backbone_max or median")

    def speeds(self, fault) -> tuple[float, float]:
        """(grain speed statistic, |top plate velocity|) now."""
        from granfault.fault.scene import TOP

        v = np.linalg.norm(fault.velocities(), axis=1)
        if self.statistic == "median":
            g = float(np.median(v)) if len(v) else 0.0
        else:
            back = ~rattlers(fault, min_contacts=self.min_contacts)
            g = float(v[back].max()) if back.any() else 0.0
        return g, float(np.linalg.norm(fault.body(TOP).vel))

    def speed(self, fault) -> float:
        """The larger of the two :meth:`speeds`: at rest by threshold v when this is < v."""
        return max(self.speeds(fault))

    def at_rest(self, fault) -> bool:
        return self.speed(fault) < self.v_rest

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def chi_from_positions(r_alpha: np.ndarray, r_zero: np.ndarray, *, alpha: float, pressure: float,
                       mask: np.ndarray | None = None) -> float:
    """χ_α = (1/(α P0)) sqrt((1/N) Σ_i |r_i^α − r_i^0|²) (review Eq. 2.1), over the grains of
    ``mask`` (default all); NaN for α = 0."""
    d = np.asarray(r_alpha, float) - np.asarray(r_zero, float)
    if mask is not None:
        d = d[np.asarray(mask, bool)]
    rms = float(np.sqrt(np.mean(np.einsum("ij,ij->i", d, d)))) if len(d) else math.nan
    return rms / (alpha * pressure) if alpha > 0 else math.nan


def _compare(ref, pert, alpha: float, p0: float, rest: RestCriterion) -> dict[str, Any]:
    r0, ra = ref.positions(unwrapped=True), pert.positions(unwrapped=True)
    back = ~(rattlers(ref, min_contacts=rest.min_contacts) | rattlers(pert, min_contacts=rest.min_contacts))
    d = ra - r0
    d2 = np.einsum("ij,ij->i", d, d)
    rms_all = float(np.sqrt(np.mean(d2)))
    rms = float(np.sqrt(np.mean(d2[back]))) if back.any() else math.nan
    return {"chi": rms / (alpha * p0) if alpha > 0 else math.nan,
            "chi_all": rms_all / (alpha * p0) if alpha > 0 else math.nan,
            "rms_dr": rms, "rms_dr_all": rms_all, "n_backbone": int(back.sum()), "n_grains": len(back),
            "plate_dx": plate_x(pert) - plate_x(ref)}


def susceptibilities(fault, alphas: Sequence[float], *, duration: float = DROP_DURATION,
                     rest: RestCriterion = RestCriterion(), threads: int = 1) -> list[dict[str, Any]]:
    """χ_α(t) of ``fault`` at its current time t for each α (see the module docstring).

    One unperturbed replica and one replica per α with the pressure drop (α, ``duration``) are
    run together (drive stopped) in chunks of ``rest.check_every`` until each pair is at rest
    (:class:`RestCriterion`), then on to the tighter criterion, or until ``rest.max_time`` has
    passed. ``fault`` is not advanced. χ sums over the backbone grains (rattlers of either
    replica out, :func:`rattlers`); ``chi_all`` over all grains, as Eq. 2.1 writes it.

    Returns per α: ``t``, ``alpha``, ``duration``, ``chi``, ``chi_all``, ``rms_dr`` (backbone rms
    |r^α − r^0|, d), ``rms_dr_all``, ``n_backbone``, ``n_grains``, ``t_rest`` (time after t at
    which the pair was compared), ``at_rest``, ``plate_dx`` (x_α − x_0 of the top plate then),
    and the same comparison under ``v_rest / tighten``: ``chi_tight``, ``rms_dr_tight``,
    ``t_rest_tight``, ``at_rest_tight``, ``chi_change`` = |chi_tight/chi − 1|.
    """
    from granfault.system import run_many

    drops = [pressure_drop(a, duration=duration) for a in alphas]
    for d in drops:
        d.check_resolution(fault.dt)
    t0 = fault.time
    ref = branch(fault)
    perts = []
    for d in drops:
        r = ref.clone()
        d.apply(r, check=False)
        perts.append(r)
    p0 = fault.params.pressure
    out: list[dict[str, Any]] = [{} for _ in drops]
    stage = dict.fromkeys(range(len(drops)), 0)
    t_check = t0 + duration
    tight = rest.v_rest / rest.tighten
    while stage:
        t_check = min(t_check + rest.check_every, t0 + rest.max_time)
        run_many([ref] + [perts[k] for k in stage], until=t_check, threads=threads)
        final = ref.time >= t0 + rest.max_time - 1e-9
        v_ref = rest.speed(ref)
        for k in list(stage):
            v = max(v_ref, rest.speed(perts[k]))
            thr = rest.v_rest if stage[k] == 0 else tight
            if not (v < thr or final):
                continue
            c = _compare(ref, perts[k], drops[k].alpha, p0, rest)
            if stage[k] == 0:
                out[k] = {"t": t0, "alpha": drops[k].alpha, "duration": duration, **c,
                          "t_rest": ref.time - t0, "at_rest": bool(v < thr)}
            if stage[k] == 1 or v < tight or final:
                out[k].update(chi_tight=c["chi"], rms_dr_tight=c["rms_dr"], t_rest_tight=ref.time - t0,
                              at_rest_tight=bool(v < tight))
                ch = out[k]["chi"]
                out[k]["chi_change"] = abs(c["chi"] / ch - 1) if ch and math.isfinite(ch) else math.nan
                del stage[k]
            else:
                stage[k] = 1
    return out


def susceptibility(fault, alpha: float, *, duration: float = DROP_DURATION,
                   rest: RestCriterion = RestCriterion(), threads: int = 1) -> dict[str, Any]:
    """χ_α(t) for one α (see :func:`susceptibilities`)."""
    return susceptibilities(fault, [alpha], duration=duration, rest=rest, threads=threads)[0]


# -- endogenous frequency -------------------------------------------------------------------
def ringing_spectrum(fault, *, alpha: float = 0.05, duration: float = DROP_DURATION, window: float = 40.0,
                     sample_every: int = 4, threads: int = 1) -> dict[str, np.ndarray]:
    """Measure the fault's acoustic frequency from its ringing after a short pressure drop.

    A replica (drive stopped) gets the pressure drop (α, ``duration``); the unperturbed replica
    runs beside it. The difference of their grain velocities δv_i(t') is sampled every
    ``sample_every`` steps over ``window`` time units, and the returned power spectrum is
    S(ω) = Σ_i |∫ δv_{i,z}(t') e^{iωt'} dt'|² (z: the compressional mode across the gouge,
    which Eq. 4.1 describes), with a Hann window. **Choice:** using the difference removes the
    replica's own slow creep; using z selects the P-wave. ω_AF = argmax S (see
    :func:`granfault.replicas.response.peak_frequency`).

    Returns ``omega`` (rad per time unit) and ``power`` arrays, and ``t0`` the branch time.
    """
    t0 = fault.time
    ref = branch(fault)
    pert = ref.clone()
    pressure_drop(alpha, duration=duration).apply(pert)
    n = round(window / (fault.dt * sample_every))
    rows = []
    from granfault.system import run_many

    for k in range(n):
        run_many([ref, pert], until=t0 + (k + 1) * sample_every * fault.dt - 0.5 * fault.dt, threads=threads)
        rows.append(pert.velocities()[:, 2] - ref.velocities()[:, 2])
    v = np.array(rows)  # (n, N)
    v = v - v.mean(axis=0)
    v *= np.hanning(n)[:, None]
    h = fault.dt * sample_every
    spec = np.fft.rfft(v, axis=0) * h
    omega = 2 * math.pi * np.fft.rfftfreq(n, d=h)
    return {"omega": omega, "power": (np.abs(spec) ** 2).sum(axis=1), "t0": t0}
