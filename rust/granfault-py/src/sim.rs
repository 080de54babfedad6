//! The `Simulation` handle: a thin wrapper of `granfault_core::Engine`.

use crate::conv::*;
use crate::errors::{bad_type, bad_value, to_py};
use granfault_core::body::{Dof, Pulse, PulseShape};
use granfault_core::builder::{BodySpec, Builder};
use granfault_core::record::Recorder;
use granfault_core::snapshot;
use granfault_core::validate::{contact_scales, dt_warnings};
use granfault_core::{Config, Engine, Vec3};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};

/// Particle-steps per GIL-free chunk: about 50 ms of work between Ctrl-C checks.
const CHUNK_WORK: u64 = 2_000_000;

#[pyclass(module = "granfault._core", name = "Simulation")]
pub struct Simulation {
    pub(crate) engine: Engine,
}

fn config_from(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Config> {
    let lx = f64_or(d, "lx", f64::NAN)?;
    let ly = f64_or(d, "ly", f64::NAN)?;
    let mut c = Config::new(lx, ly);
    if let Some(g) = d.get_item("gravity")? {
        if !g.is_none() {
            c.gravity = vec3_of(py, &g, "gravity")?;
        }
    }
    c.grain_grain = contact_params(py, sub_dict(d, "grain_grain")?, "grain_grain")?;
    c.grain_body = contact_params(py, sub_dict(d, "grain_body")?, "grain_body")?;
    c.dt = f64_or(d, "dt", 0.0)?;
    c.skin = f64_or(d, "skin", c.skin)?;
    if let Some(r) = d.get_item("rotation")? {
        c.rotation = r
            .extract()
            .map_err(|_| bad_type(py, "rotation", "expected a bool"))?;
    }
    if let Some(r) = d.get_item("track_energy")? {
        c.track_energy = r
            .extract()
            .map_err(|_| bad_type(py, "track_energy", "expected a bool"))?;
    }
    c.z_min = f64_or(d, "z_min", c.z_min)?;
    c.z_max = f64_or(d, "z_max", c.z_max)?;
    if let Some(r) = d.get_item("z_relative_to")? {
        if !r.is_none() {
            let (a, b): (usize, usize) = r
                .extract()
                .map_err(|_| bad_type(py, "z_relative_to", "expected two body indices"))?;
            c.z_relative_to = Some((a, b));
        }
    }
    c.max_overlap = f64_or(d, "max_overlap", c.max_overlap)?;
    c.min_contact_steps = f64_or(d, "min_contact_steps", c.min_contact_steps)?;
    c.damping = f64_or(d, "damping", c.damping)?;
    c.scheme = scheme_of(py, d.get_item("scheme")?)?;
    if let Some(s) = d.get_item("seed")? {
        c.seed = s
            .extract()
            .map_err(|_| bad_type(py, "seed", "expected an integer >= 0"))?;
    }
    if c.dt == 0.0 && d.get_item("dt")?.is_some_and(|v| !v.is_none()) {
        return Err(bad_value(
            py,
            "dt",
            "must be > 0 (or None to let granfault choose)",
        ));
    }
    Ok(c)
}

fn body_from(py: Python<'_>, d: &Bound<'_, PyDict>, index: usize) -> PyResult<BodySpec> {
    let name = |f: &str| format!("bodies[{index}].{f}");
    let pos = d
        .get_item("positions")?
        .ok_or_else(|| bad_value(py, &name("positions"), "is required"))?;
    let positions = vec3s(py, &pos, &name("positions"), None)?;
    let n = positions.len();
    let radii = match d.get_item("radii")? {
        Some(r) => floats(py, &r, &name("radii"), n)?,
        None => vec![0.5; n],
    };
    let reference = match d.get_item("reference")? {
        Some(r) if !r.is_none() => Some(vec3_of(py, &r, &name("reference"))?),
        _ => None,
    };
    let mut dofs = [Dof::Fixed, Dof::Fixed, Dof::Fixed];
    for (k, ax) in ["x", "y", "z"].iter().enumerate() {
        dofs[k] = dof(py, sub_dict(d, ax)?, &name(ax))?;
    }
    Ok(BodySpec {
        positions,
        radii,
        mass: opt_f64(d, "mass")?,
        inertia_z: opt_f64(d, "inertia_z")?,
        reference,
        dofs,
        rot: dof(py, sub_dict(d, "rotation")?, &name("rotation"))?,
        contact: match sub_dict(d, "contact")? {
            Some(c) => Some(contact_params(py, Some(c), &name("contact"))?),
            None => None,
        },
    })
}

impl Simulation {
    fn body_index(&self, py: Python<'_>, b: usize) -> PyResult<usize> {
        let n = self.engine.state().bodies.len();
        if b >= n {
            return Err(bad_value(
                py,
                "body",
                &format!("index {b} out of range: the system has {n} bodies"),
            ));
        }
        Ok(b)
    }

    /// Run `n` steps in GIL-free chunks, checking for Ctrl-C between chunks.
    fn run_steps(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let per = (CHUNK_WORK / self.engine.state().n_spheres().max(1) as u64).max(1);
        let mut left = n;
        while left > 0 {
            let k = left.min(per);
            let eng = &mut self.engine;
            py.detach(|| eng.steps(k)).map_err(|e| to_py(py, e))?;
            left -= k;
            if let Err(e) = py.check_signals() {
                if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
                    let step = self.engine.state().step;
                    return Err(to_py(py, granfault_core::Error::Interrupted { step }));
                }
                return Err(e);
            }
        }
        Ok(())
    }
}

#[pymethods]
impl Simulation {
    /// Build from a config dict, grain arrays and a list of body dicts (see `granfault.System`).
    #[staticmethod]
    #[pyo3(signature = (config, positions, radii, masses, velocities=None, omegas=None, bodies=None, threads=1))]
    #[allow(clippy::too_many_arguments)]
    fn build(
        py: Python<'_>,
        config: &Bound<'_, PyDict>,
        positions: &Bound<'_, PyAny>,
        radii: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        velocities: Option<&Bound<'_, PyAny>>,
        omegas: Option<&Bound<'_, PyAny>>,
        bodies: Option<&Bound<'_, PyList>>,
        threads: usize,
    ) -> PyResult<Simulation> {
        let cfg = config_from(py, config)?;
        let pos = vec3s(py, positions, "positions", None)?;
        let n = pos.len();
        let r = floats(py, radii, "radii", n)?;
        let m = floats(py, masses, "masses", n)?;
        let v = match velocities {
            Some(v) if !v.is_none() => vec3s(py, v, "velocities", Some(n))?,
            _ => vec![Vec3::ZERO; n],
        };
        let mut b = Builder::new(cfg);
        for i in 0..n {
            b.grain(pos[i], v[i], r[i], m[i]);
        }
        if let Some(o) = omegas {
            if !o.is_none() {
                for (i, w) in vec3s(py, o, "omegas", Some(n))?.into_iter().enumerate() {
                    b.set_omega(i, w);
                }
            }
        }
        if let Some(list) = bodies {
            for (k, item) in list.iter().enumerate() {
                let d = item
                    .cast_into::<PyDict>()
                    .map_err(|_| bad_type(py, "bodies", "each body must be a dict"))?;
                b.body(body_from(py, &d, k)?);
            }
        }
        let state = b.build().map_err(|e| to_py(py, e))?;
        let engine = py
            .detach(|| Engine::new(state, threads))
            .map_err(|e| to_py(py, e))?;
        let st = engine.stats();
        let limit = engine.state().config.max_overlap;
        if st.max_overlap > limit {
            return Err(bad_value(
                py,
                "positions",
                &format!(
                    "spheres overlap by {:.3} of a diameter at the start (limit {limit}); separate them \
                     (plates must not cut into the gouge)",
                    st.max_overlap
                ),
            ));
        }
        Ok(Simulation { engine })
    }

    /// Advance exactly `n` time steps.
    fn steps(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.run_steps(py, n)
    }

    /// Advance to the absolute time `until` (whole steps: stops at the first step with t ≥ until).
    fn run(&mut self, py: Python<'_>, until: f64) -> PyResult<u64> {
        if !until.is_finite() {
            return Err(bad_value(py, "until", "must be a finite time"));
        }
        let n = self.engine.steps_until(until);
        self.run_steps(py, n)?;
        Ok(n)
    }

    #[getter]
    fn time(&self) -> f64 {
        self.engine.state().time
    }
    #[getter]
    fn step(&self) -> u64 {
        self.engine.state().step
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.engine.state().config.dt
    }
    #[setter]
    fn set_dt(&mut self, py: Python<'_>, dt: f64) -> PyResult<()> {
        self.engine.set_dt(dt).map_err(|e| to_py(py, e))
    }
    /// The integration scheme's name ("verlet" or "onset").
    #[getter]
    fn scheme(&self) -> &'static str {
        self.engine.state().config.scheme.name()
    }
    #[setter]
    fn set_scheme(&mut self, py: Python<'_>, scheme: Bound<'_, PyAny>) -> PyResult<()> {
        let s = scheme_of(py, Some(scheme))?;
        self.engine.set_scheme(s).map_err(|e| to_py(py, e))
    }
    #[getter]
    fn n_grains(&self) -> usize {
        self.engine.state().n_grains
    }
    #[getter]
    fn n_spheres(&self) -> usize {
        self.engine.state().n_spheres()
    }
    #[getter]
    fn n_bodies(&self) -> usize {
        self.engine.state().bodies.len()
    }
    #[getter]
    fn threads(&self) -> usize {
        self.engine.threads()
    }
    #[setter]
    fn set_threads(&mut self, py: Python<'_>, n: usize) -> PyResult<()> {
        self.engine.set_threads(n).map_err(|e| to_py(py, e))
    }
    #[getter]
    fn has_history(&self) -> bool {
        self.engine.has_history()
    }
    #[getter]
    fn history_bytes(&self) -> usize {
        self.engine.history_bytes()
    }
    #[getter]
    fn n_pairs(&self) -> usize {
        self.engine.n_pairs()
    }
    #[getter]
    fn neighbor_builds(&self) -> u64 {
        self.engine.neighbor_builds()
    }

    /// Grain positions (wrapped into the box), or all spheres with `grains_only=False`.
    #[pyo3(signature = (grains_only=true))]
    fn positions<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray2<f64>> {
        let s = self.engine.state();
        array2(
            py,
            if grains_only {
                &s.pos[..s.n_grains]
            } else {
                &s.pos
            },
        )
    }
    fn unwrapped_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = self.engine.state();
        let v: Vec<Vec3> = (0..s.n_grains).map(|i| s.unwrapped(i)).collect();
        array2(py, &v)
    }
    #[pyo3(signature = (grains_only=true))]
    fn velocities<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray2<f64>> {
        let s = self.engine.state();
        array2(
            py,
            if grains_only {
                &s.vel[..s.n_grains]
            } else {
                &s.vel
            },
        )
    }
    #[pyo3(signature = (grains_only=true))]
    fn omegas<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray2<f64>> {
        let s = self.engine.state();
        array2(
            py,
            if grains_only {
                &s.omega[..s.n_grains]
            } else {
                &s.omega
            },
        )
    }
    #[pyo3(signature = (grains_only=true))]
    fn forces<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray2<f64>> {
        let s = self.engine.state();
        array2(
            py,
            if grains_only {
                &s.force[..s.n_grains]
            } else {
                &s.force
            },
        )
    }
    #[pyo3(signature = (grains_only=true))]
    fn torques<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray2<f64>> {
        let s = self.engine.state();
        array2(
            py,
            if grains_only {
                &s.torque[..s.n_grains]
            } else {
                &s.torque
            },
        )
    }
    #[pyo3(signature = (grains_only=true))]
    fn radii<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray1<f64>> {
        let s = self.engine.state();
        array1(
            py,
            if grains_only {
                s.radius[..s.n_grains].to_vec()
            } else {
                s.radius.clone()
            },
        )
    }
    #[pyo3(signature = (grains_only=true))]
    fn masses<'py>(&self, py: Python<'py>, grains_only: bool) -> Bound<'py, PyArray1<f64>> {
        let s = self.engine.state();
        array1(
            py,
            if grains_only {
                s.mass[..s.n_grains].to_vec()
            } else {
                s.mass.clone()
            },
        )
    }
    /// Body index of every sphere: −1 for grains.
    fn sphere_bodies<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = self.engine.state();
        let mut v = vec![-1.0; s.n_spheres()];
        for (b, body) in s.bodies.iter().enumerate() {
            v[body.first..body.first + body.count()]
                .iter_mut()
                .for_each(|x| *x = b as f64);
        }
        array1(py, v)
    }

    /// Overwrite grain velocities (and optionally spins): e.g. to quench a packing.
    #[pyo3(signature = (velocities, omegas=None))]
    fn set_velocities(
        &mut self,
        py: Python<'_>,
        velocities: &Bound<'_, PyAny>,
        omegas: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let n = self.engine.state().n_grains;
        let v = vec3s(py, velocities, "velocities", Some(n))?;
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad_value(py, "velocities", "must be finite"));
        }
        let w = match omegas {
            Some(o) if !o.is_none() => Some(vec3s(py, o, "omegas", Some(n))?),
            _ => None,
        };
        self.engine.set_grain_velocities(&v, w.as_deref());
        Ok(())
    }

    /// Touching pairs: dict of `i`, `j` (sphere indices), `overlap`, `force` (n, 3) on i.
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.engine.contacts();
        let d = PyDict::new(py);
        d.set_item("i", array1(py, c.iter().map(|x| x.0 as f64).collect()))?;
        d.set_item("j", array1(py, c.iter().map(|x| x.1 as f64).collect()))?;
        d.set_item("overlap", array1(py, c.iter().map(|x| x.2).collect()))?;
        d.set_item(
            "force",
            array2(py, &c.iter().map(|x| x.3).collect::<Vec<_>>()),
        )?;
        Ok(d)
    }

    fn kinetic_energy(&self) -> f64 {
        self.engine.kinetic_translational()
    }
    fn rotational_energy(&self) -> f64 {
        self.engine.kinetic_rotational()
    }
    fn elastic_energy(&self) -> f64 {
        self.engine.elastic_energy()
    }
    /// Energy books: energy (mechanical), work_in, dissipated, residual, scale (NaN residual when off).
    fn energy_books<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.engine.state();
        let d = PyDict::new(py);
        d.set_item("energy", self.engine.mechanical_energy())?;
        d.set_item("work_in", s.work_in)?;
        d.set_item("dissipated", s.dissipated)?;
        d.set_item("residual", self.engine.energy_residual())?;
        d.set_item("scale", self.engine.energy_scale())?;
        Ok(d)
    }
    fn momentum(&self) -> [f64; 3] {
        self.engine.momentum().to_array()
    }
    fn angular_momentum(&self) -> [f64; 3] {
        self.engine.angular_momentum().to_array()
    }
    /// Counts of the last force evaluation: contacts_gg, contacts_gb, sliding, max_overlap.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.engine.stats();
        let d = PyDict::new(py);
        d.set_item("contacts_gg", s.contacts_gg)?;
        d.set_item("contacts_gb", s.contacts_gb)?;
        d.set_item("sliding", s.sliding)?;
        d.set_item("max_overlap", s.max_overlap)?;
        Ok(d)
    }

    /// State of body `b`: pos, vel, angle, omega, mass, contact_force, contact_torque_z, external_force.
    fn body<'py>(&self, py: Python<'py>, b: usize) -> PyResult<Bound<'py, PyDict>> {
        let b = self.body_index(py, b)?;
        let s = self.engine.state();
        let body = &s.bodies[b];
        let d = PyDict::new(py);
        d.set_item("pos", body.pos.to_array())?;
        d.set_item("vel", body.vel.to_array())?;
        d.set_item("angle", body.angle)?;
        d.set_item("omega", body.omega_z)?;
        d.set_item("mass", body.mass)?;
        d.set_item("inertia_z", body.inertia_z)?;
        d.set_item("n_spheres", body.count())?;
        d.set_item("first_sphere", body.first)?;
        d.set_item("contact_force", body.contact_force.to_array())?;
        d.set_item("contact_torque_z", body.contact_torque_z)?;
        d.set_item("external_force", body.external_force(s.time).to_array())?;
        match &body.contact {
            Some(p) => d.set_item("contact", contact_dict(py, p)?)?,
            None => d.set_item("contact", py.None())?,
        }
        Ok(d)
    }

    /// The law of one degree of freedom of body `b` (`axis` in x, y, z, rotation) as a dict.
    fn law<'py>(&self, py: Python<'py>, b: usize, axis: &str) -> PyResult<Bound<'py, PyDict>> {
        let b = self.body_index(py, b)?;
        let k = axis_index(py, axis)?;
        let body = &self.engine.state().bodies[b];
        dof_dict(py, if k < 3 { &body.dofs[k] } else { &body.rot })
    }

    /// Replace the law of one degree of freedom (takes effect from the current time).
    fn set_law(
        &mut self,
        py: Python<'_>,
        b: usize,
        axis: &str,
        law: &Bound<'_, PyDict>,
    ) -> PyResult<()> {
        let b = self.body_index(py, b)?;
        let k = axis_index(py, axis)?;
        let d = dof(py, Some(law.clone()), &format!("bodies[{b}].{axis}"))?;
        self.engine.set_body_law(b, k, d).map_err(|e| to_py(py, e))
    }

    /// Change the drive velocity of the spring on `axis` of body `b` from now on; the
    /// spring's far end continues from where it is (no round trip of the law as a dict).
    fn set_spring_velocity(
        &mut self,
        py: Python<'_>,
        b: usize,
        axis: &str,
        velocity: f64,
    ) -> PyResult<()> {
        let b = self.body_index(py, b)?;
        let k = axis_index(py, axis)?;
        self.engine
            .set_spring_velocity(b, k, velocity)
            .map_err(|e| to_py(py, e))
    }

    /// Add a force pulse (force units; a raised cosine of angular frequency `omega`, or a
    /// square pulse for None) from `t_start` for `duration` to the free `axis` of body `b`.
    #[pyo3(signature = (b, axis, amplitude, t_start, duration, omega=None))]
    // one argument per pulse parameter: the Python signature the stub and the users call
    #[allow(clippy::too_many_arguments)]
    fn add_pulse(
        &mut self,
        py: Python<'_>,
        b: usize,
        axis: &str,
        amplitude: f64,
        t_start: f64,
        duration: f64,
        omega: Option<f64>,
    ) -> PyResult<()> {
        let b = self.body_index(py, b)?;
        let k = axis_index(py, axis)?;
        let shape = omega.map_or(PulseShape::Square, |omega| PulseShape::Raised { omega });
        let pulse = Pulse {
            amplitude,
            shape,
            t_start,
            duration,
        };
        self.engine.add_pulse(b, k, pulse).map_err(|e| to_py(py, e))
    }

    /// Sample the named quantities every `interval` steps (replaces any recorder; None removes it).
    #[pyo3(signature = (interval, names=None))]
    fn set_recorder(
        &mut self,
        py: Python<'_>,
        interval: u64,
        names: Option<Vec<String>>,
    ) -> PyResult<()> {
        match names {
            None => self.engine.set_recorder(None),
            Some(n) => {
                let r = Recorder::new(interval, &n, self.engine.state().bodies.len())
                    .map_err(|e| to_py(py, e))?;
                self.engine.set_recorder(Some(r));
            }
        }
        Ok(())
    }

    /// Samples the recorder holds (0 without one).
    fn n_recorded(&self) -> usize {
        self.engine
            .recorder()
            .map_or(0, |r| r.columns.first().map_or(0, |c| c.len()))
    }

    /// Recorded columns as a dict of numpy arrays; `clear=True` empties the recorder.
    #[pyo3(signature = (clear=false))]
    fn recorded<'py>(&mut self, py: Python<'py>, clear: bool) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let Some(r) = self.engine.recorder_mut() {
            for (name, col) in r.names.iter().zip(&r.columns) {
                d.set_item(name, array1(py, col.clone()))?;
            }
            if clear {
                r.clear();
            }
        }
        Ok(d)
    }

    /// Configuration as a dict (the same keys `build` accepts).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.engine.state().config;
        let d = PyDict::new(py);
        d.set_item("lx", c.lx)?;
        d.set_item("ly", c.ly)?;
        d.set_item("gravity", c.gravity.to_array())?;
        d.set_item("grain_grain", contact_dict(py, &c.grain_grain)?)?;
        d.set_item("grain_body", contact_dict(py, &c.grain_body)?)?;
        d.set_item("dt", c.dt)?;
        d.set_item("skin", c.skin)?;
        d.set_item("rotation", c.rotation)?;
        d.set_item("track_energy", c.track_energy)?;
        d.set_item("z_min", c.z_min)?;
        d.set_item("z_max", c.z_max)?;
        d.set_item("z_relative_to", c.z_relative_to)?;
        d.set_item("max_overlap", c.max_overlap)?;
        d.set_item("min_contact_steps", c.min_contact_steps)?;
        d.set_item("damping", c.damping)?;
        d.set_item("seed", c.seed)?;
        d.set_item("scheme", c.scheme.name())?;
        Ok(d)
    }

    /// The stiffest contact of each class: class, meff, t_c, t_0, gamma_n, steps (t_0/dt).
    fn contact_scales<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let s = self.engine.state();
        let out = PyList::empty(py);
        for c in contact_scales(s) {
            let d = PyDict::new(py);
            d.set_item("class", c.class)?;
            d.set_item("meff", c.meff)?;
            d.set_item("t_c", c.t_c)?;
            d.set_item("t_0", c.t_0)?;
            d.set_item("gamma_n", c.gamma_n)?;
            d.set_item("steps_per_contact", c.t_0 / s.config.dt)?;
            out.append(d)?;
        }
        Ok(out)
    }

    fn dt_warnings(&self) -> Vec<String> {
        dt_warnings(self.engine.state())
    }

    /// The force pass's instruction set: isa (base, avx2), how (measured, measuring,
    /// forced, only) and trial_ns_per_particle_step {isa: ns} (the fastest trial block of each
    /// candidate; empty unless measured).
    fn instruction_set<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.engine.isa_choice();
        let d = PyDict::new(py);
        d.set_item("isa", c.current().name())?;
        d.set_item("how", c.how().name())?;
        let per = PyDict::new(py);
        let n = self.engine.state().n_spheres().max(1) as f64;
        for (isa, ns) in c.timings() {
            per.set_item(isa.name(), ns / n)?;
        }
        d.set_item("trial_ns_per_particle_step", per)?;
        Ok(d)
    }

    /// Force the instruction set `name` (base, avx2), or with `auto` measure it again
    /// on the next steps. The bits do not change.
    fn set_instruction_set(&mut self, py: Python<'_>, name: &str) -> PyResult<()> {
        if name == "auto" {
            self.engine.measure_isa();
            return Ok(());
        }
        let isa = granfault_core::Isa::from_name(name)
            .ok_or_else(|| bad_value(py, "isa", &granfault_core::engine::unknown_isa(name)))?;
        self.engine.force_isa(isa).map_err(|e| to_py(py, e))
    }

    /// An exact, independent copy (continues bit for bit like the original).
    fn clone(&self) -> Simulation {
        Simulation {
            engine: self.engine.clone(),
        }
    }
    fn __copy__(&self) -> Simulation {
        self.clone()
    }
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Simulation {
        self.clone()
    }

    /// The full state as versioned, checksummed bytes.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &snapshot::to_bytes(&self.engine.export_state()))
    }

    #[staticmethod]
    #[pyo3(signature = (data, threads=1))]
    fn from_bytes(py: Python<'_>, data: &[u8], threads: usize) -> PyResult<Simulation> {
        let state = snapshot::from_bytes(data).map_err(|e| to_py(py, e))?;
        let engine = py
            .detach(|| Engine::new(state, threads))
            .map_err(|e| to_py(py, e))?;
        Ok(Simulation { engine })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let cls = slf.get_type();
        let ctor = cls.getattr("from_bytes")?;
        let bytes = slf.borrow().to_bytes(py);
        PyTuple::new(
            py,
            [
                ctor.into_any(),
                PyTuple::new(py, [bytes.into_any()])?.into_any(),
            ],
        )
    }
}
