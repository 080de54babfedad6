"""Backbone and rattlers of a packing (review §4d: the backbone is the almost rigid structure of
grains always in contact; rattlers, < 10 % in the review, sit in the cages of the backbone and
most of the time do not interact).

Two criteria, both counted over the snapshots of a window:

- **mean contact count** (the first version, kept for comparison): a grain is a rattler when its
  number of touching contacts (any overlap), averaged over the snapshots, is below
  ``min_contacts`` = 4 (d + 1).
- **held by force-bearing contacts** (adopted; **choices** in capitals below). At each snapshot a
  contact is *force-bearing* when its overlap — its elastic normal force k_n δ, the same k_n for
  every contact — is at least FORCE_FRACTION = 0.05 of the mean over all contacts at that
  snapshot (a touch twenty times weaker than the typical contact bears almost no load). A grain
  is *held* when it has at least MIN_CONTACTS = 3 force-bearing contacts with plate spheres or
  with other held grains; grains that are not held are removed one round at a time until nothing
  changes (a grain leaning only on rattlers is not held either). Three, not the frictionless
  d + 1 = 4: with friction the tangential forces let a sphere balance force and torque on three
  contacts, and on the quick fault (mean coordination 4.5, close to the frictional isostatic 4)
  the iterative removal with 4 empties the whole packing — no grain is left held. A grain is
  a **rattler** when it is held at fewer than MIN_HELD_FRACTION = 1/2 of the snapshots ("most of
  the time do not interact").

Contacts come as ``System.contacts()`` gives them (a polars DataFrame; any mapping of columns
works): sphere indices ``i``, ``j`` (grains are the first ``n_grains`` spheres, plate spheres
follow) and ``overlap``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import polars as pl

from granfault.errors import InvalidParameterError

__all__ = [
    "FORCE_FRACTION",
    "MIN_CONTACTS",
    "MIN_HELD_FRACTION",
    "MIN_MEAN_CONTACTS",
    "contact_counts",
    "held",
    "rattlers_by_contacts",
    "rattlers_by_holding",
]

#: Fewest force-bearing contacts of a held grain (choice: d = 3 for frictional spheres, see above).
MIN_CONTACTS = 3
#: Fewest mean touching contacts of a backbone grain in the first criterion (d + 1).
MIN_MEAN_CONTACTS = 4.0
#: Smallest normal force of a force-bearing contact, as a fraction of the mean (choice).
FORCE_FRACTION = 0.05
#: Smallest fraction of snapshots at which a backbone grain is held (choice).
MIN_HELD_FRACTION = 0.5


def _check_fraction(value: float, name: str, *, closed_top: bool = True) -> float:
    v = float(value)
    if not (math.isfinite(v) and 0 <= v and (v <= 1 if closed_top else v < 1)):
        raise InvalidParameterError(f"invalid parameter `{name}`: a fraction in [0, 1], got {value}")
    return v


def contact_counts(contacts: pl.DataFrame | Mapping[str, Any], n_grains: int) -> np.ndarray:
    """Number of touching contacts of each grain (with grains and plate spheres), as floats."""
    i, j = np.asarray(contacts["i"]), np.asarray(contacts["j"])
    size = int(max(n_grains, i.max(initial=-1) + 1, j.max(initial=-1) + 1))
    n = np.bincount(i, minlength=size) + np.bincount(j, minlength=size)
    return n[:n_grains].astype(float)


def held(contacts: pl.DataFrame | Mapping[str, Any], n_grains: int, *, min_contacts: int = MIN_CONTACTS,
         force_fraction: float = FORCE_FRACTION) -> np.ndarray:
    """Boolean mask (n_grains,) of the grains held by force-bearing contacts at one snapshot.

    Spheres with index ≥ ``n_grains`` (plates) always hold. See the module doc for the rule.
    """
    if isinstance(min_contacts, bool) or not isinstance(min_contacts, (int, np.integer)) or min_contacts < 1:
        raise InvalidParameterError(f"invalid parameter `min_contacts`: an integer >= 1, got {min_contacts!r}")
    force_fraction = _check_fraction(force_fraction, "force_fraction", closed_top=False)
    i, j, ov = (np.asarray(contacts[k]) for k in ("i", "j", "overlap"))
    keep = ov >= force_fraction * ov.mean() if len(ov) else np.zeros(0, bool)
    i, j = i[keep], j[keep]
    n_spheres = int(max(n_grains, i.max(initial=-1) + 1, j.max(initial=-1) + 1))
    ok = np.ones(n_spheres, bool)
    ok[:n_grains] = True
    while True:
        # a contact counts for i when j holds, and for j when i holds
        count = (np.bincount(i, weights=ok[j], minlength=n_spheres)
                 + np.bincount(j, weights=ok[i], minlength=n_spheres))
        drop = ok[:n_grains] & (count[:n_grains] < min_contacts)
        if not drop.any():
            return ok[:n_grains].copy()
        ok[:n_grains] &= ~drop


def rattlers_by_contacts(mean_contacts: np.ndarray, *, min_contacts: float = MIN_MEAN_CONTACTS) -> np.ndarray:
    """Rattlers by the first criterion: mean touching-contact count below ``min_contacts``."""
    if not min_contacts > 0:
        raise InvalidParameterError(f"invalid parameter `min_contacts`: must be > 0, got {min_contacts}")
    return np.asarray(mean_contacts) < min_contacts


def rattlers_by_holding(held_snapshots: np.ndarray | Sequence[np.ndarray], *,
                        min_held_fraction: float = MIN_HELD_FRACTION) -> np.ndarray:
    """Rattlers by the adopted criterion: held (:func:`held`) at fewer than ``min_held_fraction``
    of the snapshots; ``held_snapshots`` is (n_snapshots, n_grains) booleans."""
    h = np.asarray(held_snapshots, dtype=bool)
    if h.ndim != 2 or h.shape[0] < 1:
        raise InvalidParameterError(f"invalid parameter `held_snapshots`: expected (n_snapshots, n_grains), "
                                    f"got shape {h.shape}")
    f = _check_fraction(min_held_fraction, "min_held_fraction")
    return h.mean(axis=0) < f
