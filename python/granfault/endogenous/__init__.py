"""Endogenous acoustic oscillations (review §4c–d): V = 0 replicas sampled before a slip
(:mod:`~granfault.endogenous.protocol`), the velocity correlations and spectra
(:mod:`~granfault.endogenous.velocity_correlation`), velocity angles
(:mod:`~granfault.endogenous.velocity_angles`), rattlers (:mod:`~granfault.endogenous.rattlers`),
grain trajectories and orbits (:mod:`~granfault.endogenous.trajectories`,
:mod:`~granfault.endogenous.orbits`), figures (:mod:`~granfault.endogenous.plots`) and the
``granfault endogenous`` commands (:mod:`~granfault.endogenous.cli`).
"""

from granfault.endogenous.protocol import VelocityRecord, analyse, endogenous_scan, sample_velocities

__all__ = ["VelocityRecord", "analyse", "endogenous_scan", "sample_velocities"]
