"""The energy guard: a run whose energy books stop closing is stopped, never left to blow up.

The engine stops a run on non-finite values, on an overlap past ``max_overlap`` and on a grain
leaving its z range. None of these sees an integration that *pumps energy* in while the overlaps
stay under the guard (a contact resolved by fewer steps than the stability limit, deliberately
allowed by a lowered ``min_contact_steps``). This module adds that check on the Python side of
:meth:`granfault.System.run` / :meth:`~granfault.System.steps`:

* when the system keeps its energy books (``track_energy=True``: every driven fault, the
  accuracy packings), every :data:`CHECK_EVERY` steps the balance residual
  E − E(0) − W_in + D is compared with the energy scale max(|W_in|, D, |E(0)|);
* if ``|residual| > limit · scale`` (either sign: energy created by the integration, or energy
  lost that the books do not count, which leaves the run without an error indicator), with
  ``limit`` = :attr:`granfault.System.energy_guard` (default :data:`ENERGY_RESIDUAL_LIMIT` = 0.5),
  the run stops with :class:`~granfault.InstabilityError` (``reason="energy"``) naming the step,
  the grain with the largest kinetic energy, the residual, the bound and the fix.

**Why the residual, and why 0.5.** Exact dynamics close the books exactly (residual 0); velocity
Verlet closes them to first order in dt, so a stable run's residual stays a small fraction of
the scale (~1e-4 for the review's fault at the automatic dt, ~0.02 per time unit for an elastic
packing at 5 steps per contact; the worst stable cells of the stability matrix reach ~0.4, see
``docs/stability.md``) while an unstable one grows it exponentially. Kinetic
energy growth is *not* a usable criterion: a compressed elastic packing released at rest
legitimately raises its kinetic energy tenfold, and a drive may pump any amount in. A residual
of half of all the energy the run ever had or received is no longer an accuracy question: the
run's energetics are meaningless, so it is stopped. The state is left at the step of detection
(not restored: the check runs between chunks of steps), and what was recorded is kept.

Without energy books (``track_energy=False``) only the engine's guards run (state it when it
matters: build with ``track_energy=True``). ``system.energy_guard = None`` switches the check
off for one system (e.g. to measure a drift deliberately).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from granfault.errors import InstabilityError

__all__ = ["CHECK_EVERY", "ENERGY_RESIDUAL_LIMIT", "check_energy", "steps_until"]

#: Default bound on |E − E(0) − W + D| / max(|W|, D, |E(0)|) (see the module docstring).
ENERGY_RESIDUAL_LIMIT = 0.5

#: Steps between two checks of the energy books (a choice: the check costs about one step).
CHECK_EVERY = 100


def steps_until(time: float, dt: float, until: float) -> int:
    """Steps the engine takes to reach ``until`` from ``time`` (the engine's rule: first t ≥ until)."""
    return max(0, math.ceil((until - time) / dt - 1e-6))


def check_energy(system: Any, limit: float | None) -> None:
    """Raise :class:`InstabilityError` if ``system``'s energy books are off by more than
    ``limit`` of their scale (no-op when ``limit`` is None or the books are not kept)."""
    if limit is None:
        return
    books = system._sim.energy_books()
    res, scale = books["residual"], books["scale"]
    if math.isnan(res) and not math.isnan(books["energy"]):
        return  # no books (track_energy=False)
    if math.isfinite(res) and abs(res) <= limit * scale:
        return
    if math.isfinite(res) and scale == 0.0 and abs(res) <= 1e-12 * max(1, system._sim.n_grains):
        return
    v = np.asarray(system._sim.velocities(True))
    m = np.asarray(system._sim.masses(True))
    ke = 0.5 * m * np.einsum("ij,ij->i", v, v) if len(m) else np.zeros(0)
    particle = int(np.nanargmax(np.where(np.isfinite(ke), ke, np.inf))) if len(ke) else -1
    step, t = system._sim.step, system._sim.time
    rel = res / scale if scale > 0 else math.inf
    msg = (f"run unstable at step {step} (t = {t:.6f}), particle {particle}: the energy books do not close "
           f"(residual E - E0 - W + D = {res:.4g}, {rel:.3g} of the energy scale max(|W|, D, |E0|) = {scale:.4g}; "
           f"limit {limit:g}); " + (
               "energy is being created by the integration: reduce dt (dt=None lets granfault choose ~10 steps "
               "per contact) or keep min_contact_steps at its default" if not res < 0 else
               "energy is lost without being booked as dissipation (the books, not the integration: the case "
               "seen is e = 1 with mu >> 1, whose residual does not shrink with dt): lower mu or add normal "
               "damping (e < 1), or set energy_guard=None to run without the books' check")
           + f"; the state is that of "
           f"step {step} (not restored), and what was recorded up to then is kept")
    raise InstabilityError(msg, step=step, particle=particle, reason="energy", restored_step=None)
