"""Replicas of a running fault branched before a slip (review §2b, §4c): the perturbation
protocols (:mod:`~granfault.replicas.protocol`), the scans over branch points and perturbation
grids (:mod:`~granfault.replicas.scan`), the analysis of their tables
(:mod:`~granfault.replicas.response`), figures (:mod:`~granfault.replicas.plots`) and the
``granfault scan`` / ``figure`` commands (:mod:`~granfault.replicas.cli`).
"""

from granfault.replicas.protocol import (
    Perturbation,
    RestCriterion,
    branch,
    branch_from_bytes,
    periodic,
    pressure_drop,
    response,
    responses,
    ringing_spectrum,
    susceptibilities,
    susceptibility,
)
from granfault.replicas.scan import (
    BranchPoint,
    ResponseGrid,
    branch_states,
    branch_times,
    load_states,
    scan_response,
    scan_susceptibility,
    slip_info,
    states_from_run,
)

__all__ = [
    "BranchPoint",
    "Perturbation",
    "ResponseGrid",
    "RestCriterion",
    "branch",
    "branch_from_bytes",
    "branch_states",
    "branch_times",
    "load_states",
    "periodic",
    "pressure_drop",
    "response",
    "responses",
    "ringing_spectrum",
    "scan_response",
    "scan_susceptibility",
    "slip_info",
    "states_from_run",
    "susceptibilities",
    "susceptibility",
]
