//! Bindings of the single-block models: conversion and error mapping only.
//!
//! Parameters cross as a dict with every field of `BlockParams` (the Python dataclass
//! `granfault.block.BlockParams` builds it); results come back as dicts of numpy arrays.
use granfault_core::block::{
    bouncing_reference, integrate::EventRecord, phase_diagram, run, stick_slip_reference,
    validate_grid, BlockError, BlockParams, Model, PhaseConfig, PhasePoint, PlateTangential,
    RunConfig, Scheme, Summary,
};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Map a core error to the package's exception classes (granfault.errors).
fn to_py(py: Python<'_>, e: BlockError) -> PyErr {
    let cls = match e {
        BlockError::InvalidParameter { .. } => "InvalidParameterError",
        BlockError::Unstable { .. } => "InstabilityError",
    };
    match py.import("granfault.errors").and_then(|m| m.getattr(cls)) {
        Ok(c) => match c.call1((e.to_string(),)) {
            Ok(obj) => PyErr::from_value(obj),
            Err(err) => err,
        },
        Err(err) => err,
    }
}

fn get_f64(d: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    match d.get_item(key)? {
        Some(v) => v.extract::<f64>(),
        None => Err(pyo3::exceptions::PyKeyError::new_err(format!(
            "block parameters: missing key {key:?}"
        ))),
    }
}

fn get_str(d: &Bound<'_, PyDict>, key: &str) -> PyResult<String> {
    match d.get_item(key)? {
        Some(v) => v.extract::<String>(),
        None => Err(pyo3::exceptions::PyKeyError::new_err(format!(
            "block parameters: missing key {key:?}"
        ))),
    }
}

fn params_from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<BlockParams> {
    let model_s: String = match d.get_item("model")? {
        Some(v) => v.extract()?,
        None => {
            return Err(pyo3::exceptions::PyKeyError::new_err(
                "block parameters: missing key \"model\"",
            ))
        }
    };
    let model = Model::parse(&model_s).map_err(|e| to_py(py, e))?;
    let p = BlockParams {
        model,
        mass: get_f64(d, "mass")?,
        k_d: get_f64(d, "k_d")?,
        v_d: get_f64(d, "v_d")?,
        k_n: get_f64(d, "k_n")?,
        gamma_n: get_f64(d, "gamma_n")?,
        k_t: get_f64(d, "k_t")?,
        gamma_t: get_f64(d, "gamma_t")?,
        mu_s: get_f64(d, "mu_s")?,
        g: get_f64(d, "g")?,
        p_l: get_f64(d, "p_l")?,
        amp: get_f64(d, "amp")?,
        freq: get_f64(d, "freq")?,
        amp_x: get_f64(d, "amp_x")?,
        k_x: get_f64(d, "k_x")?,
        plate_tangential: PlateTangential::parse(&get_str(d, "plate_tangential")?)
            .map_err(|e| to_py(py, e))?,
    };
    p.validate().map_err(|e| to_py(py, e))?;
    Ok(p)
}

fn params_to_dict<'py>(py: Python<'py>, p: &BlockParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("model", p.model.name())?;
    for (k, v) in [
        ("mass", p.mass),
        ("k_d", p.k_d),
        ("v_d", p.v_d),
        ("k_n", p.k_n),
        ("gamma_n", p.gamma_n),
        ("k_t", p.k_t),
        ("gamma_t", p.gamma_t),
        ("mu_s", p.mu_s),
        ("g", p.g),
        ("p_l", p.p_l),
        ("amp", p.amp),
        ("freq", p.freq),
        ("amp_x", p.amp_x),
        ("k_x", p.k_x),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("plate_tangential", p.plate_tangential.name())?;
    Ok(d)
}

fn summary_to_dict<'py>(py: Python<'py>, s: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("phi", s.phi)?;
    d.set_item("t_avg", s.t_avg)?;
    d.set_item("mean_v_ratio", s.mean_v_ratio)?;
    d.set_item("flight_fraction", s.flight_fraction)?;
    d.set_item("unloaded_fraction", s.unloaded_fraction)?;
    d.set_item("stuck_fraction", s.stuck_fraction)?;
    d.set_item("n_touchdowns", s.n_touchdowns)?;
    d.set_item("n_liftoffs", s.n_liftoffs)?;
    d.set_item("n_resets", s.n_resets)?;
    d.set_item("n_rhs", s.n_rhs)?;
    Ok(d)
}

/// Default parameters of model "A", "B" or "C" as a dict (all values are documented choices).
#[pyfunction]
fn block_default_params<'py>(py: Python<'py>, model: &str) -> PyResult<Bound<'py, PyDict>> {
    let m = Model::parse(model).map_err(|e| to_py(py, e))?;
    params_to_dict(py, &BlockParams::defaults(m))
}

/// Integrate one block; returns {"summary", "trajectory", "events", "final", "wall_seconds"}.
#[pyfunction]
#[pyo3(signature = (params, *, dt, t_end, t_transient=0.0, scheme="event", record_every=0, record_events=false, root_tol=1e-12))]
#[allow(clippy::too_many_arguments)]
fn block_run<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    dt: f64,
    t_end: f64,
    t_transient: f64,
    scheme: &str,
    record_every: usize,
    record_events: bool,
    root_tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from_dict(py, params)?;
    let scheme = Scheme::parse(scheme).map_err(|e| to_py(py, e))?;
    let cfg = RunConfig {
        dt,
        t_end,
        t_transient,
        record_every,
        record_events,
        root_tol,
        scheme,
    };
    let out = py.detach(|| run(&p, &cfg)).map_err(|e| to_py(py, e))?;
    let d = PyDict::new(py);
    d.set_item("summary", summary_to_dict(py, &out.summary)?)?;
    let tr = PyDict::new(py);
    let t = out.trajectory;
    tr.set_item("t", t.t.into_pyarray(py))?;
    tr.set_item("x", t.x.into_pyarray(py))?;
    tr.set_item("v", t.v.into_pyarray(py))?;
    tr.set_item("z", t.z.into_pyarray(py))?;
    tr.set_item("w", t.w.into_pyarray(py))?;
    tr.set_item("f_shear", t.f_shear.into_pyarray(py))?;
    tr.set_item("normal", t.normal.into_pyarray(py))?;
    tr.set_item("overlap", t.overlap.into_pyarray(py))?;
    tr.set_item("mode", t.mode.into_pyarray(py))?;
    d.set_item("trajectory", tr)?;
    d.set_item("events", events_to_dict(py, &out.events)?)?;
    let f = PyDict::new(py);
    let s = out.final_state;
    for (k, v) in [
        ("t", s.t),
        ("x", s.x),
        ("v", s.v),
        ("z", s.z),
        ("w", s.w),
        ("f_shear", s.f_shear),
    ] {
        f.set_item(k, v)?;
    }
    f.set_item("mode", out.final_mode.code())?;
    d.set_item("final", f)?;
    d.set_item("wall_seconds", out.wall_seconds)?;
    Ok(d)
}

fn events_to_dict<'py>(py: Python<'py>, ev: &[EventRecord]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "t",
        ev.iter().map(|e| e.t).collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item("kind", ev.iter().map(|e| e.kind.name()).collect::<Vec<_>>())?;
    d.set_item(
        "f_before",
        ev.iter()
            .map(|e| e.f_before)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "normal",
        ev.iter()
            .map(|e| e.normal)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    Ok(d)
}

/// φ over the grid freqs × amps (frequency-major), computed in parallel with the GIL released,
/// in chunks of frequencies with a Ctrl-C check between chunks. Returns a dict of numpy columns.
#[pyfunction]
#[pyo3(signature = (params, freqs, amps, *, t_transient=100.0, t_avg=400.0, dt_max=2e-3, steps_per_period=40.0, threads=0))]
#[allow(clippy::too_many_arguments)]
fn block_phase_diagram<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    freqs: PyReadonlyArray1<'py, f64>,
    amps: PyReadonlyArray1<'py, f64>,
    t_transient: f64,
    t_avg: f64,
    dt_max: f64,
    steps_per_period: f64,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from_dict(py, params)?;
    let freqs = freqs.as_slice()?.to_vec();
    let amps = amps.as_slice()?.to_vec();
    let cfg = PhaseConfig {
        t_transient,
        t_avg,
        dt_max,
        steps_per_period,
        threads,
    };
    validate_grid(&p, &freqs, &amps, &cfg).map_err(|e| to_py(py, e))?;
    // Chunks of frequencies: the GIL is released for each, Ctrl-C is checked between them.
    let chunk = 4usize;
    let mut points = Vec::with_capacity(freqs.len() * amps.len());
    for fs in freqs.chunks(chunk) {
        let part = py
            .detach(|| phase_diagram(&p, fs, &amps, &cfg))
            .map_err(|e| to_py(py, e))?;
        points.extend(part);
        if py.check_signals().is_err() {
            let interrupted = py.import("granfault.errors")?.getattr("Interrupted")?;
            return Err(PyErr::from_value(
                interrupted.call1(("phase diagram interrupted by Ctrl-C",))?,
            ));
        }
    }
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&PhasePoint) -> f64| points.iter().map(f).collect::<Vec<f64>>();
    d.set_item("freq", col(&|q| q.freq).into_pyarray(py))?;
    d.set_item("amp", col(&|q| q.amp).into_pyarray(py))?;
    d.set_item("dt", col(&|q| q.dt).into_pyarray(py))?;
    d.set_item("phi", col(&|q| q.summary.phi).into_pyarray(py))?;
    d.set_item("t_avg", col(&|q| q.summary.t_avg).into_pyarray(py))?;
    d.set_item(
        "mean_v_ratio",
        col(&|q| q.summary.mean_v_ratio).into_pyarray(py),
    )?;
    d.set_item(
        "flight_fraction",
        col(&|q| q.summary.flight_fraction).into_pyarray(py),
    )?;
    d.set_item(
        "unloaded_fraction",
        col(&|q| q.summary.unloaded_fraction).into_pyarray(py),
    )?;
    d.set_item(
        "stuck_fraction",
        col(&|q| q.summary.stuck_fraction).into_pyarray(py),
    )?;
    let icol = |f: &dyn Fn(&PhasePoint) -> u64| points.iter().map(f).collect::<Vec<u64>>();
    d.set_item(
        "n_liftoffs",
        icol(&|q| q.summary.n_liftoffs).into_pyarray(py),
    )?;
    d.set_item("n_resets", icol(&|q| q.summary.n_resets).into_pyarray(py))?;
    Ok(d)
}

/// The piecewise-analytic solution of model A without vibration at times `t`:
/// {"t", "x", "v", "f_shear", "reset_times"}.
#[pyfunction]
fn block_stick_slip_reference<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    t: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from_dict(py, params)?;
    let t = t.as_slice()?.to_vec();
    let r = py
        .detach(|| stick_slip_reference(&p, &t))
        .map_err(|e| to_py(py, e))?;
    crate::conv::columns(
        py,
        vec![
            ("t", r.t),
            ("x", r.x),
            ("v", r.v),
            ("f_shear", r.f_shear),
            ("reset_times", r.reset_times),
        ],
    )
}

/// The piecewise-analytic normal motion of model A on the vibrating plate at times `t`:
/// {"t", "z", "w", "touchdown_times", "liftoff_times"}.
#[pyfunction]
fn block_bouncing_reference<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    t: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from_dict(py, params)?;
    let t = t.as_slice()?.to_vec();
    let r = py
        .detach(|| bouncing_reference(&p, &t))
        .map_err(|e| to_py(py, e))?;
    crate::conv::columns(
        py,
        vec![
            ("t", r.t),
            ("z", r.z),
            ("w", r.w),
            ("touchdown_times", r.touchdown_times),
            ("liftoff_times", r.liftoff_times),
        ],
    )
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(block_default_params, m)?)?;
    m.add_function(wrap_pyfunction!(block_run, m)?)?;
    m.add_function(wrap_pyfunction!(block_phase_diagram, m)?)?;
    m.add_function(wrap_pyfunction!(block_stick_slip_reference, m)?)?;
    m.add_function(wrap_pyfunction!(block_bouncing_reference, m)?)?;
    Ok(())
}
