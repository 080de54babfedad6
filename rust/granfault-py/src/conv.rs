//! Conversions between Python objects (dicts, numpy arrays) and engine types.

use crate::errors::{bad_type, bad_value};
use granfault_core::body::{Dof, ForceLaw, Motion, Pulse, PulseShape, Spring};
use granfault_core::contact::{ContactParams, LawKind};
use granfault_core::scheme::Scheme;
use granfault_core::Vec3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A float from a dict, or `default` when absent or None.
pub fn f64_or(d: &Bound<'_, PyDict>, key: &str, default: f64) -> PyResult<f64> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => v
            .extract::<f64>()
            .map_err(|_| bad_type(d.py(), key, "expected a number")),
        _ => Ok(default),
    }
}

pub fn opt_f64(d: &Bound<'_, PyDict>, key: &str) -> PyResult<Option<f64>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => Ok(Some(
            v.extract::<f64>()
                .map_err(|_| bad_type(d.py(), key, "expected a number"))?,
        )),
        _ => Ok(None),
    }
}

pub fn sub_dict<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyDict>>> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => Ok(Some(
            v.cast_into::<PyDict>()
                .map_err(|_| bad_type(d.py(), key, "expected a dict"))?,
        )),
        _ => Ok(None),
    }
}

/// An (n, 3) float array as vectors; `n` is checked when given.
pub fn vec3s(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: Option<usize>,
) -> PyResult<Vec<Vec3>> {
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|_| bad_type(py, name, "expected an array of floats with shape (n, 3)"))?;
    let arr = arr
        .cast_into::<PyArray2<f64>>()
        .map_err(|_| bad_type(py, name, "expected a 2-d array of shape (n, 3)"))?;
    let shape = arr.shape().to_vec();
    if shape[1] != 3 || n.is_some_and(|n| n != shape[0]) {
        let want = n.map_or("(n, 3)".to_string(), |n| format!("({n}, 3)"));
        return Err(bad_type(
            py,
            name,
            &format!("expected shape {want}, got {shape:?}"),
        ));
    }
    let ro = arr.readonly();
    let s = ro.as_slice()?;
    Ok(s.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect())
}

/// A length-n float array (a scalar broadcasts).
pub fn floats(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(vec![x; n]);
    }
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|_| bad_type(py, name, "expected a number or a 1-d array of floats"))?;
    let arr = arr
        .cast_into::<PyArray1<f64>>()
        .map_err(|_| bad_type(py, name, "expected a 1-d array"))?;
    if arr.len() != n {
        return Err(bad_type(
            py,
            name,
            &format!("expected {n} values, got {}", arr.len()),
        ));
    }
    Ok(arr.readonly().as_slice()?.to_vec())
}

pub fn vec3_of(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    let v: Vec<f64> = obj
        .extract()
        .map_err(|_| bad_type(py, name, "expected three numbers"))?;
    if v.len() != 3 {
        return Err(bad_type(py, name, "expected three numbers"));
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

pub fn array2<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|p| p.to_array()).collect();
    PyArray1::from_vec(py, flat)
        .reshape([v.len(), 3])
        .expect("reshape")
}

pub fn array1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A dict of named float columns as numpy arrays.
pub fn columns<'py>(py: Python<'py>, cols: Vec<(&str, Vec<f64>)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in cols {
        d.set_item(name, array1(py, v))?;
    }
    Ok(d)
}

pub fn contact_params(
    py: Python<'_>,
    d: Option<Bound<'_, PyDict>>,
    class: &str,
) -> PyResult<ContactParams> {
    let def = ContactParams::default();
    let Some(d) = d else { return Ok(def) };
    let kn = f64_or(&d, "kn", def.kn)?;
    let law = match d.get_item("law")? {
        Some(v) if !v.is_none() => {
            let name: String = v.extract().map_err(|_| {
                bad_type(
                    py,
                    &format!("{class}.law"),
                    "expected \"hooke\" or \"hertz\"",
                )
            })?;
            match name.as_str() {
                "hooke" => LawKind::HookeSilbert,
                "hertz" => LawKind::HertzMindlin,
                _ => {
                    return Err(bad_value(
                        py,
                        &format!("{class}.law"),
                        &format!("{name:?} is not a contact law: use \"hooke\" or \"hertz\""),
                    ))
                }
            }
        }
        _ => def.law,
    };
    let p = ContactParams {
        kn,
        kt: f64_or(&d, "kt", kn * 2.0 / 7.0)?,
        restitution: f64_or(&d, "restitution", def.restitution)?,
        gamma_t: f64_or(&d, "gamma_t", def.gamma_t)?,
        mu: f64_or(&d, "mu", def.mu)?,
        law,
        v_ref: f64_or(&d, "v_ref", def.v_ref)?,
    };
    p.validate(class).map_err(|e| crate::errors::to_py(py, e))?;
    Ok(p)
}

pub fn contact_dict<'py>(py: Python<'py>, p: &ContactParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kn", p.kn)?;
    d.set_item("kt", p.kt)?;
    d.set_item("restitution", p.restitution)?;
    d.set_item("gamma_t", p.gamma_t)?;
    d.set_item("mu", p.mu)?;
    d.set_item("law", p.law.name())?;
    d.set_item("v_ref", p.v_ref)?;
    Ok(d)
}

/// A degree-of-freedom law from `{"kind": "fixed" | "prescribed" | "free", ...}`.
pub fn dof(py: Python<'_>, d: Option<Bound<'_, PyDict>>, name: &str) -> PyResult<Dof> {
    let Some(d) = d else { return Ok(Dof::Fixed) };
    let kind: String = match d.get_item("kind")? {
        Some(k) => k
            .extract()
            .map_err(|_| bad_type(py, name, "`kind` must be a string"))?,
        None => {
            return Err(bad_value(
                py,
                name,
                "needs a `kind`: fixed, prescribed or free",
            ))
        }
    };
    match kind.as_str() {
        "fixed" => Ok(Dof::Fixed),
        "prescribed" => Ok(Dof::Prescribed(Motion {
            base: f64_or(&d, "base", 0.0)?,
            velocity: f64_or(&d, "velocity", 0.0)?,
            amplitude: f64_or(&d, "amplitude", 0.0)?,
            frequency: f64_or(&d, "frequency", 0.0)?,
            phase: f64_or(&d, "phase", 0.0)?,
        })),
        "free" => {
            let spring = match sub_dict(&d, "spring")? {
                Some(s) => Some(Spring {
                    k: f64_or(&s, "k", 1.0)?,
                    anchor: f64_or(&s, "anchor", 0.0)?,
                    velocity: f64_or(&s, "velocity", 0.0)?,
                    t_ref: f64_or(&s, "t_ref", 0.0)?,
                }),
                None => None,
            };
            let mut pulses = Vec::new();
            if let Some(list) = d.get_item("pulses")? {
                if !list.is_none() {
                    let list = list
                        .cast_into::<PyList>()
                        .map_err(|_| bad_type(py, name, "`pulses` must be a list"))?;
                    for p in list.iter() {
                        let p = p
                            .cast_into::<PyDict>()
                            .map_err(|_| bad_type(py, name, "each pulse must be a dict"))?;
                        pulses.push(pulse(py, &p, name)?);
                    }
                }
            }
            Ok(Dof::Free(ForceLaw {
                constant: f64_or(&d, "constant", 0.0)?,
                spring,
                pulses,
            }))
        }
        other => Err(bad_value(
            py,
            name,
            &format!("unknown kind `{other}`: use fixed, prescribed or free"),
        )),
    }
}

pub fn pulse(py: Python<'_>, p: &Bound<'_, PyDict>, name: &str) -> PyResult<Pulse> {
    let omega = opt_f64(p, "omega")?;
    let shape = match omega {
        None => PulseShape::Square,
        Some(w) => PulseShape::Raised { omega: w },
    };
    let duration = f64_or(p, "duration", 0.0)?;
    let amplitude = f64_or(p, "amplitude", 0.0)?;
    if !(duration.is_finite() && duration > 0.0) {
        return Err(bad_value(
            py,
            &format!("{name}.duration"),
            "a pulse needs a finite duration > 0",
        ));
    }
    if !amplitude.is_finite() {
        return Err(bad_value(
            py,
            &format!("{name}.amplitude"),
            "must be finite",
        ));
    }
    Ok(Pulse {
        amplitude,
        shape,
        t_start: f64_or(p, "t_start", 0.0)?,
        duration,
    })
}

pub fn dof_dict<'py>(py: Python<'py>, d: &Dof) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    match d {
        Dof::Fixed => out.set_item("kind", "fixed")?,
        Dof::Prescribed(m) => {
            out.set_item("kind", "prescribed")?;
            out.set_item("base", m.base)?;
            out.set_item("velocity", m.velocity)?;
            out.set_item("amplitude", m.amplitude)?;
            out.set_item("frequency", m.frequency)?;
            out.set_item("phase", m.phase)?;
        }
        Dof::Free(law) => {
            out.set_item("kind", "free")?;
            out.set_item("constant", law.constant)?;
            match &law.spring {
                Some(s) => {
                    let sd = PyDict::new(py);
                    sd.set_item("k", s.k)?;
                    sd.set_item("anchor", s.anchor)?;
                    sd.set_item("velocity", s.velocity)?;
                    sd.set_item("t_ref", s.t_ref)?;
                    out.set_item("spring", sd)?;
                }
                None => out.set_item("spring", py.None())?,
            }
            let pl = PyList::empty(py);
            for p in &law.pulses {
                let pd = PyDict::new(py);
                pd.set_item("amplitude", p.amplitude)?;
                pd.set_item("t_start", p.t_start)?;
                pd.set_item("duration", p.duration)?;
                match p.shape {
                    PulseShape::Square => pd.set_item("omega", py.None())?,
                    PulseShape::Raised { omega } => pd.set_item("omega", omega)?,
                }
                pl.append(pd)?;
            }
            out.set_item("pulses", pl)?;
        }
    }
    Ok(out)
}

pub const AXES: [&str; 4] = ["x", "y", "z", "rotation"];

pub fn axis_index(py: Python<'_>, axis: &str) -> PyResult<usize> {
    AXES.iter().position(|a| *a == axis).ok_or_else(|| {
        bad_value(
            py,
            "axis",
            &format!("`{axis}` is not one of x, y, z, rotation"),
        )
    })
}

/// The integration scheme named by `v` ("verlet" or "onset"; None or absent: Verlet).
pub fn scheme_of(py: Python<'_>, v: Option<Bound<'_, PyAny>>) -> PyResult<Scheme> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(Scheme::Verlet);
    };
    let known = || {
        Scheme::ALL
            .iter()
            .map(|s| format!("\"{}\"", s.name()))
            .collect::<Vec<_>>()
            .join(" or ")
    };
    let name: String = v
        .extract()
        .map_err(|_| bad_type(py, "scheme", &format!("expected {}", known())))?;
    Scheme::from_name(&name).ok_or_else(|| {
        bad_value(
            py,
            "scheme",
            &format!("unknown integration scheme {name:?}: expected {}", known()),
        )
    })
}
