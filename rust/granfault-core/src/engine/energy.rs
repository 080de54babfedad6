//! The energy books and the observables they are made of: kinetic, elastic (by the contact
//! law) and potential energy, the work the bodies exchange with the grains (trapezoid rule over
//! a step), the balance residual, momenta.

use super::Engine;
use crate::body::Dof;
use crate::math::Vec3;

/// A body's coordinates and forces at the start of a step (energy books).
#[derive(Clone)]
pub(super) struct BodyBooks {
    pos: Vec3,
    angle: f64,
    ext: Vec3,
    ext_tz: f64,
    fc: Vec3,
    tc: f64,
}

impl Engine {
    /// Keep the positions and forces of the bodies before a step (for the work they exchange).
    pub(super) fn keep_body_books(&mut self) {
        let t = self.state.time;
        let books = &mut self.work.books_before;
        books.clear();
        books.extend(self.state.bodies.iter().map(|b| BodyBooks {
            pos: b.pos,
            angle: b.angle,
            ext: b.external_force(t),
            ext_tz: b.external_torque_z(t),
            fc: b.contact_force,
            tc: b.contact_torque_z,
        }));
    }

    /// Work done on the system during the step (trapezoid rule): applied forces on free
    /// degrees of freedom, and prescribed motions pushing the grains (−contact force · Δq),
    /// from the books kept before it.
    pub(super) fn book_body_work(&mut self) {
        let t = self.state.time;
        let mut w = 0.0;
        for (b, old) in self.state.bodies.iter().zip(&self.work.books_before) {
            let ext = b.external_force(t);
            for k in 0..3 {
                let dq = b.pos[k] - old.pos[k];
                match &b.dofs[k] {
                    Dof::Free(_) => w += 0.5 * (old.ext[k] + ext[k]) * dq,
                    Dof::Prescribed(_) => w -= 0.5 * (old.fc[k] + b.contact_force[k]) * dq,
                    Dof::Fixed => {}
                }
            }
            let da = b.angle - old.angle;
            match &b.rot {
                Dof::Free(_) => w += 0.5 * (old.ext_tz + b.external_torque_z(t)) * da,
                Dof::Prescribed(_) => w -= 0.5 * (old.tc + b.contact_torque_z) * da,
                Dof::Fixed => {}
            }
        }
        self.state.work_in += w;
    }

    /// Mechanical energy: kinetic (grains, free body dofs) + elastic + gravitational potential.
    pub fn mechanical_energy(&self) -> f64 {
        self.mechanical_energy_with(&mut EnergyMemo::default())
    }

    /// [`Engine::mechanical_energy`] reusing (and filling) the terms in `m`.
    pub(super) fn mechanical_energy_with(&self, m: &mut EnergyMemo) -> f64 {
        let s = &self.state;
        let g = s.config.gravity;
        let mut e = m.kinetic_t(self) + m.kinetic_r(self) + m.elastic(self);
        for i in 0..s.n_grains {
            e -= s.mass[i] * g.dot(s.unwrapped(i));
        }
        for b in &s.bodies {
            for k in 0..3 {
                if b.dofs[k].is_free() {
                    e += 0.5 * b.mass * b.vel[k] * b.vel[k] - b.mass * g[k] * b.pos[k];
                }
            }
            if b.rot.is_free() {
                e += 0.5 * b.inertia_z * b.omega_z * b.omega_z;
            }
        }
        e
    }

    /// Energy balance residual E(t) − E(0) − W_in + D (0 for exact integration), or NaN when
    /// the books are off. The scale to compare it with is [`Engine::energy_scale`].
    pub fn energy_residual(&self) -> f64 {
        self.energy_residual_with(&mut EnergyMemo::default())
    }

    pub(super) fn energy_residual_with(&self, m: &mut EnergyMemo) -> f64 {
        let s = &self.state;
        if !s.config.track_energy {
            return f64::NAN;
        }
        m.mechanical(self) - s.energy_start - s.work_in + s.dissipated
    }

    /// max(|W_in|, D, |E(0)|): what the residual is relative to.
    pub fn energy_scale(&self) -> f64 {
        let s = &self.state;
        s.work_in.abs().max(s.dissipated).max(s.energy_start.abs())
    }

    /// Σ ½ m v² over grains.
    pub fn kinetic_translational(&self) -> f64 {
        let s = &self.state;
        (0..s.n_grains)
            .map(|i| 0.5 * s.mass[i] * s.vel[i].length_squared())
            .sum()
    }

    /// Σ ½ I ω² over grains.
    pub fn kinetic_rotational(&self) -> f64 {
        let s = &self.state;
        (0..s.n_grains)
            .map(|i| 0.5 * s.inertia(i) * s.omega[i].length_squared())
            .sum()
    }

    /// The elastic energy over touching pairs (Hooke–Silbert: Σ ½ k_n δ² + ½ k_t |ξ|²).
    pub fn elastic_energy(&self) -> f64 {
        let nl = &self.work.nl;
        let ng = self.state.n_grains;
        let mut e = 0.0;
        for p in 0..nl.n_pairs() {
            let (i, j) = (nl.first[p] as usize, nl.nbr[p] as usize);
            let delta =
                self.state.radius[i] + self.state.radius[j] - self.separation(i, j).length();
            if delta > 0.0 {
                let c = match (&self.work.body_k, j < ng) {
                    (_, true) => &self.work.gg,
                    (Some(k), false) => &k[j - ng],
                    (None, false) => &self.work.gb,
                };
                let xi = if self.work.friction {
                    nl.xi[p]
                } else {
                    Vec3::ZERO
                };
                let (ri, rj) = (self.state.radius[i], self.state.radius[j]);
                e = self.work.law.add_elastic_energy(
                    e,
                    c,
                    delta,
                    ri * rj / (ri + rj),
                    xi,
                    self.work.friction,
                );
            }
        }
        e
    }

    /// Total linear momentum of the grains.
    pub fn momentum(&self) -> Vec3 {
        let s = &self.state;
        (0..s.n_grains).fold(Vec3::ZERO, |acc, i| acc + s.vel[i] * s.mass[i])
    }

    /// Total angular momentum of the grains about the origin (unwrapped positions + spins).
    pub fn angular_momentum(&self) -> Vec3 {
        let s = &self.state;
        (0..s.n_grains).fold(Vec3::ZERO, |acc, i| {
            acc + s.unwrapped(i).cross(s.vel[i] * s.mass[i]) + s.omega[i] * s.inertia(i)
        })
    }
}

/// Energy terms computed at most once per recorder sample.
#[derive(Default)]
pub(super) struct EnergyMemo {
    kinetic_t: Option<f64>,
    kinetic_r: Option<f64>,
    elastic: Option<f64>,
    mechanical: Option<f64>,
}

impl EnergyMemo {
    pub(super) fn kinetic_t(&mut self, e: &Engine) -> f64 {
        *self
            .kinetic_t
            .get_or_insert_with(|| e.kinetic_translational())
    }
    pub(super) fn kinetic_r(&mut self, e: &Engine) -> f64 {
        *self.kinetic_r.get_or_insert_with(|| e.kinetic_rotational())
    }
    pub(super) fn elastic(&mut self, e: &Engine) -> f64 {
        *self.elastic.get_or_insert_with(|| e.elastic_energy())
    }
    pub(super) fn mechanical(&mut self, e: &Engine) -> f64 {
        if let Some(m) = self.mechanical {
            return m;
        }
        let m = e.mechanical_energy_with(self);
        self.mechanical = Some(m);
        m
    }
}
