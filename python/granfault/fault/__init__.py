"""The granular fault under spring drive (review §2): the scene (:mod:`~granfault.fault.scene`),
its slip catalogue (:mod:`~granfault.fault.slips`), Gutenberg–Richter statistics
(:mod:`~granfault.fault.gutenberg`), figures (:mod:`~granfault.fault.plots`) and the
``granfault run fault`` / ``resume`` commands (:mod:`~granfault.fault.cli`).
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
from granfault.fault.slips import SlipCriterion, detect_slips, empty_catalogue, settled_slips, slip_criterion

__all__ = [
    "BOTTOM",
    "TOP",
    "Fault",
    "FaultParams",
    "GutenbergRichter",
    "LargeSlipStats",
    "PowerLawFit",
    "SlipCriterion",
    "detect_slips",
    "empty_catalogue",
    "fit_power_law",
    "gutenberg_richter",
    "large_slip_stats",
    "params_from_dict",
    "settled_slips",
    "size_distribution",
    "slip_criterion",
]
