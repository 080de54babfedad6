"""The vibrated scenes (review §3b–c): the shaken bed with a probe (:mod:`~granfault.vibration.bed`),
the vibrated fault (:mod:`~granfault.vibration.vibrated_fault`), frequency scans and the
detection of f1, f2 (:mod:`~granfault.vibration.scan`), the theory (Eqs. 3.8–3.11,
:mod:`~granfault.vibration.theory`), figures (:mod:`~granfault.vibration.plots`) and the
``granfault bed`` / ``vibrated-fault`` commands (:mod:`~granfault.vibration.cli`).
"""

from granfault.vibration.bed import BedParams, ShakenBed
from granfault.vibration.scan import ScanSpec, scan_bed, transitions_table
from granfault.vibration.vibrated_fault import scan_fault

__all__ = ["BedParams", "ScanSpec", "ShakenBed", "scan_bed", "scan_fault", "transitions_table"]
