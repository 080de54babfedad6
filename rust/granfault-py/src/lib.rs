//! pyo3 bindings of granfault: conversion and error mapping only.
use pyo3::prelude::*;

mod accuracy;
mod block;
mod conv;
mod errors;
mod replicas;
mod sim;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<sim::Simulation>()?;
    m.add_function(wrap_pyfunction!(replicas::run_many, m)?)?;
    m.add_function(wrap_pyfunction!(accuracy::collision, m)?)?;
    m.add_function(wrap_pyfunction!(accuracy::hertz_collision, m)?)?;
    m.add_function(wrap_pyfunction!(accuracy::hertz_zeta, m)?)?;
    m.add(
        "SNAPSHOT_FORMAT_VERSION",
        granfault_core::snapshot::FORMAT_VERSION,
    )?;
    m.add_function(wrap_pyfunction!(instruction_sets, m)?)?;
    m.add_function(wrap_pyfunction!(instruction_set_trial_steps, m)?)?;
    block::register(m)?;
    Ok(())
}

/// The instruction sets this CPU runs the force pass with, narrowest first (base, avx2).
#[pyfunction]
fn instruction_sets() -> Vec<&'static str> {
    granfault_core::available_isas()
        .into_iter()
        .map(|i| i.name())
        .collect()
}

/// Steps an engine's measurement of the instruction set takes on this CPU (0 with one version).
#[pyfunction]
fn instruction_set_trial_steps() -> u64 {
    granfault_core::engine::IsaChoice::trial_steps()
}
