"""The granular fault under spring drive (review §2): the scene (:mod:`~granfault.fault.scene`),
its slip catalogue (:mod:`~granfault.fault.slips`), Gutenberg–Richter statistics
(:mod:`~granfault.fault.gutenberg`), goodness of fit, rival laws, the large-slip bump, inter-event
times and stress drops (:mod:`~granfault.fault.statistics`), figures (:mod:`~granfault.fault.plots`) and the
``granfault run fault`` / ``resume`` commands (:mod:`~granfault.fault.cli`) and ``granfault figure
statistics`` (:mod:`~granfault.fault.stats_cli`).
"""

from granfault.fault.gutenberg import (
    GutenbergRichter,
    LargeSlipStats,
    PowerLawFit,
    fit_power_law,
    gutenberg_richter,
    large_slip_stats,
    size_distribution,
)
from granfault.fault.scene import BOTTOM, TOP, Fault, FaultParams, params_from_dict
from granfault.fault.slips import (
    SlipCriterion,
    detect_slips,
    empty_catalogue,
    inter_event_times,
    settled_slips,
    slip_criterion,
)
from granfault.fault.statistics import (
    Bump,
    SlipStatistics,
    TailStatistics,
    fit_exponential,
    fit_lognormal,
    large_slip_bump,
    likelihood_ratio,
    power_law_p_value,
    slip_statistics,
    summary_table,
    tail_statistics,
)

__all__ = [
    "BOTTOM",
    "TOP",
    "Bump",
    "Fault",
    "FaultParams",
    "GutenbergRichter",
    "LargeSlipStats",
    "PowerLawFit",
    "SlipCriterion",
    "SlipStatistics",
    "TailStatistics",
    "detect_slips",
    "empty_catalogue",
    "fit_exponential",
    "fit_lognormal",
    "fit_power_law",
    "gutenberg_richter",
    "inter_event_times",
    "large_slip_bump",
    "large_slip_stats",
    "likelihood_ratio",
    "params_from_dict",
    "power_law_p_value",
    "settled_slips",
    "size_distribution",
    "slip_criterion",
    "slip_statistics",
    "summary_table",
    "tail_statistics",
]
