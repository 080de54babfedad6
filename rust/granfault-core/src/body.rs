//! Rigid bodies made of glued spheres (plates, probes) and the laws that move them.
//!
//! A body has a reference point `pos` (for plates: the centre of mass of its spheres) and may
//! turn about the z axis through it (the vane). Each translational degree of freedom and the
//! rotation follows a [`Dof`] law: fixed, prescribed in time, or free under an external force.
//! Spheres of one body never interact with each other, nor with other bodies.

use crate::contact::ContactParams;
use crate::error::{invalid, Result};
use crate::math::Vec3;
use std::f64::consts::PI;

/// A prescribed motion q(t) = base + velocity·t + amplitude·sin(2π f t + phase).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub base: f64,
    pub velocity: f64,
    pub amplitude: f64,
    /// Frequency f (cycles per unit time), not angular.
    pub frequency: f64,
    pub phase: f64,
}

impl Motion {
    pub fn position(&self, t: f64) -> f64 {
        self.base
            + self.velocity * t
            + self.amplitude * (2.0 * PI * self.frequency * t + self.phase).sin()
    }
    pub fn velocity(&self, t: f64) -> f64 {
        let w = 2.0 * PI * self.frequency;
        self.velocity + self.amplitude * w * (w * t + self.phase).cos()
    }
    /// Largest acceleration |A (2πf)²|.
    pub fn peak_acceleration(&self) -> f64 {
        let w = 2.0 * PI * self.frequency;
        self.amplitude.abs() * w * w
    }
}

/// A linear spring F = k (anchor + velocity (t − t_ref) − q): the drive of the fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    pub k: f64,
    pub anchor: f64,
    pub velocity: f64,
    pub t_ref: f64,
}

impl Spring {
    pub fn anchor_at(&self, t: f64) -> f64 {
        self.anchor + self.velocity * (t - self.t_ref)
    }
    pub fn force(&self, t: f64, q: f64) -> f64 {
        self.k * (self.anchor_at(t) - q)
    }
}

/// Time profile of an added force pulse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PulseShape {
    /// `amplitude` on [t_start, t_start + duration).
    Square,
    /// (amplitude/2)·[1 − cos(ω (t − t_start))] on [t_start, t_start + duration): the review's
    /// P± and σ± perturbations, (α P0/2)[1 − sin(π/2 + ω(t − t0))].
    Raised { omega: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse {
    pub amplitude: f64,
    pub shape: PulseShape,
    pub t_start: f64,
    pub duration: f64,
}

impl Pulse {
    /// Finite amplitude, start and ω, finite duration > 0.
    pub fn is_valid(&self) -> bool {
        let omega = match self.shape {
            PulseShape::Square => 0.0,
            PulseShape::Raised { omega } => omega,
        };
        [self.amplitude, self.t_start, omega]
            .iter()
            .all(|v| v.is_finite())
            && self.duration.is_finite()
            && self.duration > 0.0
    }
    pub fn value(&self, t: f64) -> f64 {
        let s = t - self.t_start;
        if s < 0.0 || s >= self.duration {
            return 0.0;
        }
        match self.shape {
            PulseShape::Square => self.amplitude,
            PulseShape::Raised { omega } => 0.5 * self.amplitude * (1.0 - (omega * s).cos()),
        }
    }
}

/// External force (or torque) on a free degree of freedom: constant + spring + pulses.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForceLaw {
    pub constant: f64,
    pub spring: Option<Spring>,
    pub pulses: Vec<Pulse>,
}

impl ForceLaw {
    pub fn value(&self, t: f64, q: f64) -> f64 {
        let mut f = self.constant;
        if let Some(s) = &self.spring {
            f += s.force(t, q);
        }
        for p in &self.pulses {
            f += p.value(t);
        }
        f
    }
}

/// How one degree of freedom of a body moves.
#[derive(Debug, Clone, PartialEq)]
pub enum Dof {
    Fixed,
    Prescribed(Motion),
    Free(ForceLaw),
}

impl Dof {
    pub fn is_free(&self) -> bool {
        matches!(self, Dof::Free(_))
    }
}

/// A rigid body. Its spheres are particles `first .. first + offsets.len()` of the system.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub first: usize,
    /// Sphere positions relative to `pos` in the body frame (angle 0).
    pub offsets: Vec<Vec3>,
    pub mass: f64,
    /// Moment of inertia about the z axis through `pos` (used only if the rotation is free).
    pub inertia_z: f64,
    /// Reference point (unwrapped: x keeps growing as a plate slides).
    pub pos: Vec3,
    pub vel: Vec3,
    /// Rotation angle about z (radians) and its rate.
    pub angle: f64,
    pub omega_z: f64,
    /// Laws for x, y, z and the rotation about z.
    pub dofs: [Dof; 3],
    pub rot: Dof,
    /// Contact force and torque (about z through `pos`) on the body at the last force evaluation.
    pub contact_force: Vec3,
    pub contact_torque_z: f64,
    /// The law between a grain and this body's spheres when it has its own contact class
    /// (None: `Config::grain_body`, the default).
    pub contact: Option<ContactParams>,
}

impl Body {
    pub fn count(&self) -> usize {
        self.offsets.len()
    }

    /// True when any degree of freedom responds to forces (then contacts use the body mass).
    pub fn movable(&self) -> bool {
        self.dofs.iter().any(Dof::is_free) || self.rot.is_free()
    }

    /// What each of its spheres brings to a contact's effective mass 1/(1/m_i + 1/m_j): 1/M
    /// when the body moves, 0 when it does not (an immobile plate is infinitely heavy).
    pub fn inv_contact_mass(&self) -> f64 {
        if self.movable() {
            1.0 / self.mass
        } else {
            0.0
        }
    }

    /// True when the body never moves.
    pub fn immobile(&self) -> bool {
        self.dofs.iter().all(|d| matches!(d, Dof::Fixed)) && matches!(self.rot, Dof::Fixed)
    }

    /// External force along each axis at time t (0 for non-free axes).
    pub fn external_force(&self, t: f64) -> Vec3 {
        let mut f = [0.0; 3];
        for (k, d) in self.dofs.iter().enumerate() {
            if let Dof::Free(law) = d {
                f[k] = law.value(t, self.pos[k]);
            }
        }
        Vec3::from_array(f)
    }

    pub fn external_torque_z(&self, t: f64) -> f64 {
        match &self.rot {
            Dof::Free(law) => law.value(t, self.angle),
            _ => 0.0,
        }
    }

    pub fn validate(&self, index: usize) -> Result<()> {
        let name = |f: &str| format!("bodies[{index}].{f}");
        if self.offsets.is_empty() {
            return Err(invalid(
                &name("positions"),
                "a body needs at least one sphere",
            ));
        }
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(invalid(
                &name("mass"),
                format!("must be > 0, got {}", self.mass),
            ));
        }
        if self.rot.is_free() && !(self.inertia_z.is_finite() && self.inertia_z > 0.0) {
            return Err(invalid(
                &name("inertia_z"),
                "a freely turning body needs inertia_z > 0",
            ));
        }
        let axes = ["x", "y", "z", "rotation"];
        for (k, d) in self
            .dofs
            .iter()
            .chain(std::iter::once(&self.rot))
            .enumerate()
        {
            match d {
                Dof::Prescribed(m) => {
                    let ok = [m.base, m.velocity, m.amplitude, m.frequency, m.phase]
                        .iter()
                        .all(|v| v.is_finite());
                    if !ok || m.amplitude < 0.0 || m.frequency < 0.0 {
                        return Err(invalid(
                            &name(axes[k]),
                            "vibration needs finite values with amplitude >= 0 and frequency >= 0",
                        ));
                    }
                }
                Dof::Free(law) => {
                    if !law.constant.is_finite() {
                        return Err(invalid(&name(axes[k]), "the constant force must be finite"));
                    }
                    if let Some(s) = &law.spring {
                        if !(s.k.is_finite()
                            && s.k >= 0.0
                            && s.velocity.is_finite()
                            && s.anchor.is_finite())
                        {
                            return Err(invalid(
                                &name(axes[k]),
                                "spring needs finite k >= 0, anchor and velocity",
                            ));
                        }
                    }
                    if !law.pulses.iter().all(Pulse::is_valid) {
                        return Err(invalid(
                            &name(axes[k]),
                            "a pulse needs a finite amplitude, start and omega, and a finite duration > 0",
                        ));
                    }
                }
                Dof::Fixed => {}
            }
        }
        Ok(())
    }
}
