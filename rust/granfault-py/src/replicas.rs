//! Running many simulations (replicas) side by side without the GIL.

use crate::errors::{bad_value, to_py};
use crate::sim::Simulation;
use granfault_core::Engine;
use pyo3::prelude::*;
use rayon::prelude::*;

/// Advance every simulation to absolute time `until` on one pool of `threads` workers.
///
/// Each replica's own force loops run on the same pool, so the result of every replica is
/// bitwise what it would be alone, whatever `threads`. Ctrl-C is checked between chunks of
/// `chunk` time units. Errors: the first replica (in list order) that failed raises; the others
/// have reached `until` or the chunk boundary where the run stopped.
#[pyfunction]
#[pyo3(signature = (sims, until, threads=1, chunk=10.0))]
pub fn run_many(
    py: Python<'_>,
    sims: Vec<PyRefMut<'_, Simulation>>,
    until: f64,
    threads: usize,
    chunk: f64,
) -> PyResult<()> {
    if !until.is_finite() {
        return Err(bad_value(py, "until", "must be a finite time"));
    }
    if !(chunk.is_finite() && chunk > 0.0) {
        return Err(bad_value(py, "chunk", "must be > 0"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| bad_value(py, "threads", &e.to_string()))?;
    let mut sims = sims;
    let mut engines: Vec<&mut Engine> = sims.iter_mut().map(|s| &mut s.engine).collect();
    let start = engines
        .iter()
        .map(|e| e.state().time)
        .fold(f64::INFINITY, f64::min);
    let mut t = start;
    loop {
        t = (t + chunk).min(until);
        let target = t;
        let results: Vec<granfault_core::Result<()>> = py.detach(|| {
            pool.install(|| {
                engines
                    .par_iter_mut()
                    .map(|e| {
                        let n = e.steps_until(target);
                        e.steps_serial(n)
                    })
                    .collect()
            })
        });
        if let Some(err) = results.into_iter().find_map(|r| r.err()) {
            return Err(to_py(py, err));
        }
        if let Err(e) = py.check_signals() {
            if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
                let step = engines.first().map_or(0, |e| e.state().step);
                return Err(to_py(py, granfault_core::Error::Interrupted { step }));
            }
            return Err(e);
        }
        if t >= until {
            return Ok(());
        }
    }
}
