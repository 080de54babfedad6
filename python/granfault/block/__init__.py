"""Single-block models A, B, C under vertical vibration (review §3a; issue 7).

Public API::

    BlockParams(model="A", ...)                      # parameters, documented defaults
    simulate(params, *, dt, t_end, t_transient, scheme, record_every, record_events, root_tol)
    stick_slip_reference(params, t), stick_slip_reset_times(params, t_end), bouncing_reference(params, t)
    PhaseProtocol(t_transient, t_avg, dt_max, steps_per_period, threads)
    phase_diagram(params, freqs, amps, *, protocol) -> PhaseDiagram(table, metadata, wall_seconds)
    sliding_onset(table), reentrant_amplitudes(table)
    work_precision(cases, dts, *, repeats) -> (table, metadata)
    detachment_amplitude(f, g), unloading_amplitude(f, ...), recovery_frequency(...)
    plot_phase_diagram, plot_work_precision, plot_trajectory   # figures (granfault.figures rule)
"""

from granfault.block.accuracy import work_precision
from granfault.block.params import MODELS, BlockParams
from granfault.block.phase import (
    PHI_STICK_SLIP,
    PhaseDiagram,
    PhaseProtocol,
    phase_diagram,
    reentrant_amplitudes,
    sliding_onset,
)
from granfault.block.plots import plot_phase_diagram, plot_trajectory, plot_work_precision
from granfault.block.run import (
    BlockRun,
    bouncing_reference,
    simulate,
    stick_slip_reference,
    stick_slip_reset_times,
)
from granfault.block.theory import detachment_amplitude, recovery_frequency, unloading_amplitude

__all__ = [
    "MODELS",
    "PHI_STICK_SLIP",
    "BlockParams",
    "BlockRun",
    "PhaseDiagram",
    "PhaseProtocol",
    "bouncing_reference",
    "detachment_amplitude",
    "phase_diagram",
    "plot_phase_diagram",
    "plot_trajectory",
    "plot_work_precision",
    "recovery_frequency",
    "reentrant_amplitudes",
    "simulate",
    "sliding_onset",
    "stick_slip_reference",
    "stick_slip_reset_times",
    "unloading_amplitude",
    "work_precision",
]
