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
    block::register(m)?;
    Ok(())
}
