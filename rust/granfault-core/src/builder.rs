//! Assembling a system: grains and rigid bodies into a [`State`].

use crate::body::{Body, Dof};
use crate::contact::ContactParams;
use crate::error::{invalid, Result};
use crate::math::{wrap_far, Vec3};
use crate::scheme::Scheme;
use crate::state::{Config, State};
use crate::validate::{auto_dt, MIN_CONTACT_STEPS};

impl Config {
    /// Defaults of the review (§2a) in a periodic box `lx` × `ly`; dt = 0 means "choose".
    pub fn new(lx: f64, ly: f64) -> Config {
        Config {
            lx,
            ly,
            gravity: Vec3::ZERO,
            grain_grain: ContactParams::default(),
            grain_body: ContactParams::default(),
            dt: 0.0,
            skin: 0.15,
            rotation: true,
            z_min: f64::NEG_INFINITY,
            z_max: f64::INFINITY,
            z_relative_to: None,
            max_overlap: 0.2,
            track_energy: false,
            min_contact_steps: MIN_CONTACT_STEPS,
            damping: 0.0,
            seed: 0,
            scheme: Scheme::Verlet,
        }
    }
}

/// A rigid body before assembly: its spheres in world coordinates and its laws.
#[derive(Debug, Clone)]
pub struct BodySpec {
    pub positions: Vec<Vec3>,
    pub radii: Vec<f64>,
    /// Total mass (default: the sum of its sphere masses at grain density, m = 1 for d = 1).
    pub mass: Option<f64>,
    /// Moment of inertia about z through the reference point (default: point masses of the spheres).
    pub inertia_z: Option<f64>,
    /// Reference point (default: the centroid of the sphere positions).
    pub reference: Option<Vec3>,
    pub dofs: [Dof; 3],
    pub rot: Dof,
    /// Its own grain–body contact class (default None: `Config::grain_body`).
    pub contact: Option<ContactParams>,
}

impl BodySpec {
    /// One fixed sphere of diameter 1 at `at` with mass `mass` and the shared contact class.
    pub fn fixed_sphere(at: Vec3, mass: f64) -> BodySpec {
        BodySpec {
            positions: vec![at],
            radii: vec![0.5],
            mass: Some(mass),
            inertia_z: None,
            reference: None,
            dofs: [Dof::Fixed, Dof::Fixed, Dof::Fixed],
            rot: Dof::Fixed,
            contact: None,
        }
    }
}

/// Mass of a sphere of radius r at the grain density (m = 1 for d = 1).
pub fn sphere_mass(r: f64) -> f64 {
    8.0 * r * r * r
}

#[derive(Debug, Clone)]
pub struct Builder {
    pub config: Config,
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    omega: Vec<Vec3>,
    radius: Vec<f64>,
    mass: Vec<f64>,
    bodies: Vec<BodySpec>,
}

impl Builder {
    pub fn new(config: Config) -> Builder {
        Builder {
            config,
            pos: vec![],
            vel: vec![],
            omega: vec![],
            radius: vec![],
            mass: vec![],
            bodies: vec![],
        }
    }

    /// Add one grain. Positions outside the box along x, y are wrapped in.
    pub fn grain(&mut self, pos: Vec3, vel: Vec3, radius: f64, mass: f64) -> &mut Self {
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(Vec3::ZERO);
        self.radius.push(radius);
        self.mass.push(mass);
        self
    }

    pub fn set_omega(&mut self, i: usize, omega: Vec3) {
        self.omega[i] = omega;
    }

    pub fn body(&mut self, spec: BodySpec) -> &mut Self {
        self.bodies.push(spec);
        self
    }

    pub fn n_grains(&self) -> usize {
        self.pos.len()
    }

    /// Assemble the state; `dt = 0` picks [`auto_dt`].
    // One function (~100 lines, formatted): the state's fields filled in their declaration order.
    pub fn build(self) -> Result<State> {
        let cfg = self.config;
        let (lx, ly) = (cfg.lx, cfg.ly);
        if !(lx.is_finite() && lx > 0.0 && ly.is_finite() && ly > 0.0) {
            return Err(invalid("lx", "box lengths must be finite and > 0"));
        }
        let ng = self.pos.len();
        let mut s = State {
            config: cfg,
            n_grains: ng,
            pos: self
                .pos
                .iter()
                .map(|p| Vec3::new(wrap_far(p.x, lx), wrap_far(p.y, ly), p.z))
                .collect(),
            vel: self.vel,
            omega: self.omega,
            force: vec![Vec3::ZERO; ng],
            torque: vec![Vec3::ZERO; ng],
            radius: self.radius,
            mass: self.mass,
            image: self
                .pos
                .iter()
                .map(|p| [(p.x / lx).floor() as i32, (p.y / ly).floor() as i32])
                .collect(),
            bodies: Vec::new(),
            contacts: Vec::new(),
            time: 0.0,
            step: 0,
            work_in: 0.0,
            dissipated: 0.0,
            energy_start: f64::NAN,
            forces_valid: false,
        };
        for (bi, spec) in self.bodies.into_iter().enumerate() {
            let k = spec.positions.len();
            if spec.radii.len() != k {
                return Err(invalid(
                    &format!("bodies[{bi}].radii"),
                    "needs one radius per sphere",
                ));
            }
            if k == 0 {
                return Err(invalid(
                    &format!("bodies[{bi}].positions"),
                    "a body needs at least one sphere",
                ));
            }
            if spec.positions.iter().any(|p| !p.is_finite())
                || spec.radii.iter().any(|r| !(r.is_finite() && *r > 0.0))
            {
                return Err(invalid(
                    &format!("bodies[{bi}]"),
                    "positions must be finite and radii > 0",
                ));
            }
            let reference = spec.reference.unwrap_or_else(|| {
                spec.positions.iter().fold(Vec3::ZERO, |a, p| a + *p) / k as f64
            });
            let offsets: Vec<Vec3> = spec.positions.iter().map(|p| *p - reference).collect();
            let mass = spec
                .mass
                .unwrap_or_else(|| spec.radii.iter().map(|&r| sphere_mass(r)).sum());
            let sphere_m = mass / k as f64;
            let inertia_z = spec.inertia_z.unwrap_or_else(|| {
                offsets
                    .iter()
                    .map(|o| sphere_m * (o.x * o.x + o.y * o.y))
                    .sum()
            });
            let first = s.pos.len();
            for (o, &r) in offsets.iter().zip(&spec.radii) {
                s.pos.push(reference + *o);
                s.vel.push(Vec3::ZERO);
                s.omega.push(Vec3::ZERO);
                s.force.push(Vec3::ZERO);
                s.torque.push(Vec3::ZERO);
                s.radius.push(r);
                s.mass.push(sphere_m);
            }
            s.bodies.push(Body {
                first,
                offsets,
                mass,
                inertia_z,
                pos: reference,
                vel: Vec3::ZERO,
                angle: 0.0,
                omega_z: 0.0,
                dofs: spec.dofs,
                rot: spec.rot,
                contact_force: Vec3::ZERO,
                contact_torque_z: 0.0,
                contact: spec.contact,
            });
        }
        if s.config.dt == 0.0 {
            s.config.dt = auto_dt(&s)
                .ok_or_else(|| invalid("dt", "no contacts possible: give dt explicitly"))?;
        }
        crate::validate::validate_state(&s)?;
        Ok(s)
    }
}
