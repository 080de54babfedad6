//! Bindings of the analytic reference cases.

use crate::errors::to_py;
use granfault_core::accuracy::binary_collision;
use granfault_core::contact::{ContactParams, LawKind};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One binary collision (see `granfault_core::accuracy::binary_collision`): a grain (d = m = 1)
/// hits a second grain or (`wall=True`) an immovable sphere at speed `v0` and impact angle
/// `angle_deg`; `phase` ∈ [0, 1) shifts the contact onset within a step; `scheme` integrates
/// it ("verlet" or "onset"); `law` "hooke" or "hertz" (whose e holds at impact speed `v_ref`).
/// Returns restitution, duration, energy_ratio, cap_ratio.
#[pyfunction]
#[pyo3(signature = (*, kn=2000.0, kt=None, restitution=0.8, gamma_t=0.0, mu=0.0, wall=false, v0=1.0, angle_deg=0.0, dt, phase=0.0, scheme=None, law="hooke", v_ref=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn collision<'py>(
    py: Python<'py>,
    kn: f64,
    kt: Option<f64>,
    restitution: f64,
    gamma_t: f64,
    mu: f64,
    wall: bool,
    v0: f64,
    angle_deg: f64,
    dt: f64,
    phase: f64,
    scheme: Option<Bound<'py, PyAny>>,
    law: &str,
    v_ref: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let scheme = crate::conv::scheme_of(py, scheme)?;
    let law = match law {
        "hooke" => LawKind::HookeSilbert,
        "hertz" => LawKind::HertzMindlin,
        other => {
            return Err(crate::errors::bad_value(
                py,
                "law",
                &format!("expected \"hooke\" or \"hertz\", got {other:?}"),
            ))
        }
    };
    let p = ContactParams {
        kn,
        kt: kt.unwrap_or(kn * 2.0 / 7.0),
        restitution,
        gamma_t,
        mu,
        law,
        v_ref,
    };
    p.validate("contact").map_err(|e| to_py(py, e))?;

    if !(v0.is_finite() && v0 > 0.0) {
        return Err(crate::errors::bad_value(
            py,
            "v0",
            "the approach speed must be > 0",
        ));
    }
    if !(0.0..90.0).contains(&angle_deg) {
        return Err(crate::errors::bad_value(
            py,
            "angle_deg",
            "must lie in [0, 90)",
        ));
    }
    let c = py
        .detach(|| binary_collision(p, scheme, wall, v0, angle_deg, dt, phase))
        .map_err(|e| to_py(py, e))?;
    let d = PyDict::new(py);
    d.set_item("restitution", c.restitution)?;
    d.set_item("duration", c.duration)?;
    d.set_item("energy_ratio", c.energy_ratio)?;
    d.set_item("cap_ratio", c.cap_ratio)?;
    Ok(d)
}

/// The dimensionless Hertzian collision x'' = −sqrt(x)(x + ζ x') from x = 0, x' = 1
/// (`granfault_core::contact::hertz::collision`): restitution, duration, x_max.
#[pyfunction]
pub fn hertz_collision<'py>(py: Python<'py>, zeta: f64) -> PyResult<Bound<'py, PyDict>> {
    if !(zeta.is_finite() && zeta >= 0.0) {
        return Err(crate::errors::bad_value(
            py,
            "zeta",
            "must be a finite number >= 0",
        ));
    }
    let c = granfault_core::contact::hertz::collision(zeta);
    let d = PyDict::new(py);
    d.set_item("restitution", c.restitution)?;
    d.set_item("duration", c.duration)?;
    d.set_item("x_max", c.x_max)?;
    Ok(d)
}

/// The ζ whose dimensionless Hertzian collision has restitution `e` in (0, 1]
/// (`granfault_core::contact::hertz::zeta_for`).
#[pyfunction]
pub fn hertz_zeta(py: Python<'_>, e: f64) -> PyResult<f64> {
    if !(e > 0.0 && e <= 1.0) {
        return Err(crate::errors::bad_value(
            py,
            "restitution",
            "must lie in (0, 1]",
        ));
    }
    Ok(granfault_core::contact::hertz::zeta_for(e))
}
