"""Single-block models A, B, C under vertical vibration (review §3a; issue 7).

Public API::

    BlockParams(model="A", ...)                      # parameters, documented defaults
    simulate(params, *, dt, t_end, t_transient, scheme, record_every, record_events, root_tol)
    stick_slip_reference(params, t), stick_slip_reset_times(params, t_end), bouncing_reference(params, t)
    PhaseProtocol(t_transient, t_avg, dt_max, steps_per_period, threads)
    phase_diagram(params, freqs, amps, *, protocol) -> PhaseDiagram(table, metadata, wall_seconds)
    sliding_onset(table), reentrant_amplitudes(table), reentrance_frequency(table), compare_phases(t1, t2)
    velocity_scan(params, v_ds, vibrations), stiffness_scan(params, k_ns, amps_scaled, ratios) -> Scan
    stick_slip_above_line(stiffness_table)
    work_precision(cases, dts, *, repeats) -> (table, metadata)
    detachment_amplitude(f, g), unloading_amplitude(f, ...), recovery_frequency(...)
    restitution(k_n=, gamma_n=), gamma_n_for_restitution(e, k_n=)   # BlockParams.with_stiffness(k_n)
    plot_phase_diagram, plot_velocity_scan, plot_stiffness_scan, plot_work_precision, plot_trajectory
"""

from granfault.block.accuracy import work_precision
from granfault.block.params import MODELS, PLATE_TANGENTIAL, BlockParams
from granfault.block.phase import (
    PHI_STICK_SLIP,
    STUCK_MIN,
    PhaseDiagram,
    PhaseProtocol,
    compare_phases,
    default_dt_max,
    phase_diagram,
    reentrance_frequency,
    reentrant_amplitudes,
    sliding_onset,
)
from granfault.block.plots import (
    plot_phase_diagram,
    plot_stiffness_scan,
    plot_trajectory,
    plot_velocity_scan,
    plot_work_precision,
)
from granfault.block.run import (
    BlockRun,
    bouncing_reference,
    simulate,
    stick_slip_reference,
    stick_slip_reset_times,
)
from granfault.block.scan import Scan, stick_slip_above_line, stiffness_scan, velocity_scan
from granfault.block.theory import (
    detachment_amplitude,
    gamma_n_for_restitution,
    recovery_frequency,
    restitution,
    unloading_amplitude,
)

__all__ = [
    "MODELS",
    "PHI_STICK_SLIP",
    "PLATE_TANGENTIAL",
    "STUCK_MIN",
    "BlockParams",
    "BlockRun",
    "PhaseDiagram",
    "PhaseProtocol",
    "Scan",
    "bouncing_reference",
    "compare_phases",
    "default_dt_max",
    "detachment_amplitude",
    "gamma_n_for_restitution",
    "phase_diagram",
    "plot_phase_diagram",
    "plot_stiffness_scan",
    "plot_trajectory",
    "plot_velocity_scan",
    "plot_work_precision",
    "recovery_frequency",
    "reentrance_frequency",
    "reentrant_amplitudes",
    "restitution",
    "simulate",
    "sliding_onset",
    "stick_slip_above_line",
    "stick_slip_reference",
    "stick_slip_reset_times",
    "stiffness_scan",
    "unloading_amplitude",
    "velocity_scan",
    "work_precision",
]
