//! The rigid bodies in the step: their laws set from outside, the first half kick and drift
//! of their free degrees of freedom (prescribed ones follow their motion), the final half kick,
//! and their spheres' placement (shared out to the team).

use super::Engine;
use crate::body::{Dof, ForceLaw, Pulse};
use crate::body_place::{PlaceJob, Placement};
use crate::error::Result;
use crate::math::{rotate_z, Vec3};
use crate::parallel::{split_at_offsets, Exec};
use crate::state::State;

impl Engine {
    /// Set the velocity of body `b` (its free degrees of freedom; e.g. to quench a preparation).
    pub fn set_body_velocity(&mut self, b: usize, vel: Vec3) -> Result<()> {
        self.checkpoint = None;
        let n = self.state.bodies.len();
        let body =
            self.state.bodies.get_mut(b).ok_or_else(|| {
                crate::error::invalid("body", format!("no body {b} ({n} bodies)"))
            })?;
        if !vel.is_finite() {
            return Err(crate::error::invalid("vel", "must be finite"));
        }
        for k in 0..3 {
            if body.dofs[k].is_free() {
                body.vel[k] = vel[k];
            }
        }
        Ok(())
    }

    /// Replace the law of one degree of freedom of body `b` (axis 0–2: x, y, z; 3: rotation),
    /// from the current time on. Checked like a new system (vibration resolution ...); the
    /// contact masses follow (a body that becomes free contributes its mass to m_eff).
    pub fn set_body_law(&mut self, b: usize, axis: usize, law: Dof) -> Result<()> {
        self.body_law(b, axis)?;
        self.checkpoint = None;
        // try the law in place (a replica's branch sets laws: no copy of the state), and put
        // the old one back if the system is not valid with it
        fn slot(s: &mut State, b: usize, axis: usize) -> &mut Dof {
            let body = &mut s.bodies[b];
            if axis < 3 {
                &mut body.dofs[axis]
            } else {
                &mut body.rot
            }
        }
        let was_movable = self.state.bodies[b].movable();
        let old = std::mem::replace(slot(&mut self.state, b, axis), law);
        // the rest of the system depends on a body's laws only through whether it moves (its
        // contacts' effective mass, so the time step's check: the whole system is checked again
        // then) and through the time step resolving its vibrations
        let moves = self.state.bodies[b].movable();
        let (s, body) = (&self.state, &self.state.bodies[b]);
        let valid = body.validate(b).and_then(|()| {
            if moves != was_movable {
                crate::validate::validate_config(&s.config, s)
            } else {
                crate::validate::validate_body_motion(&s.config, b, body)
            }
        });
        if let Err(e) = valid {
            *slot(&mut self.state, b, axis) = old;
            return Err(e);
        }
        if moves != was_movable {
            let body = &self.state.bodies[b];
            self.work.inv_mass_contact[body.first..body.first + body.count()]
                .fill(body.inv_contact_mass());
            self.work.uniform = self.uniform_tables();
        }
        Ok(())
    }

    /// The law of one degree of freedom (`axis` 0–2 for x, y, z, 3 for the rotation).
    fn body_law(&self, b: usize, axis: usize) -> Result<&Dof> {
        let body = self
            .state
            .bodies
            .get(b)
            .filter(|_| axis <= 3)
            .ok_or_else(|| crate::error::invalid("body", format!("no body {b} or axis {axis}")))?;
        Ok(if axis < 3 {
            &body.dofs[axis]
        } else {
            &body.rot
        })
    }

    /// Change the drive velocity (length/time) of the spring on a free degree of freedom from
    /// now on; the spring's far end continues from where it is now. What a replica's branch
    /// does to stop the drive, without a round trip of the law through Python.
    pub fn set_spring_velocity(&mut self, b: usize, axis: usize, velocity: f64) -> Result<()> {
        let t = self.state.time;
        let mut law = self.body_law(b, axis)?.clone();
        let spring = match &mut law {
            Dof::Free(ForceLaw {
                spring: Some(s), ..
            }) => s,
            _ => {
                return Err(crate::error::invalid(
                    "velocity",
                    format!(
                    "body {b} axis {axis} has no drive spring: its law is not free with a spring"
                ),
                ))
            }
        };
        spring.anchor = spring.anchor_at(t);
        spring.t_ref = t;
        spring.velocity = velocity;
        self.set_body_law(b, axis, law)
    }

    /// Add a force pulse to a free degree of freedom (the perturbation protocols' pulses).
    pub fn add_pulse(&mut self, b: usize, axis: usize, pulse: Pulse) -> Result<()> {
        let mut law = self.body_law(b, axis)?.clone();
        match &mut law {
            Dof::Free(f) => f.pulses.push(pulse),
            _ => {
                return Err(crate::error::invalid(
                    "pulse",
                    format!("body {b} axis {axis} is not free: a force pulse needs a free degree of freedom"),
                ))
            }
        }
        self.set_body_law(b, axis, law)
    }

    pub(super) fn move_bodies_first_half(&mut self, h: f64, dt: f64, t_new: f64) {
        let t = self.state.time;
        let g = self.state.config.gravity;
        for b in self.state.bodies.iter_mut() {
            let ext = b.external_force(t);
            for k in 0..3 {
                match &b.dofs[k] {
                    Dof::Free(_) => {
                        let ftot = b.contact_force[k] + ext[k] + b.mass * g[k];
                        b.vel[k] += h * ftot / b.mass;
                        b.pos[k] += dt * b.vel[k];
                    }
                    Dof::Prescribed(m) => {
                        b.pos[k] = m.position(t_new);
                        b.vel[k] = m.velocity(t_new);
                    }
                    Dof::Fixed => b.vel[k] = 0.0,
                }
            }
            match &b.rot {
                Dof::Free(_) => {
                    let tq = b.contact_torque_z + b.external_torque_z(t);
                    b.omega_z += h * tq / b.inertia_z;
                    b.angle += dt * b.omega_z;
                }
                Dof::Prescribed(m) => {
                    b.angle = m.position(t_new);
                    b.omega_z = m.velocity(t_new);
                }
                Dof::Fixed => b.omega_z = 0.0,
            }
        }
    }

    /// The final half kick of the free body degrees of freedom (the grains get theirs in the
    /// force pass). Their spheres' velocities follow, unless the pass was `fused` with the next
    /// step's drift: then the next step places the spheres, velocities included, before
    /// anything reads them.
    pub(super) fn kick_bodies_second_half(&mut self, h: f64, fused: bool) {
        let s = &mut self.state;
        let t = s.time;
        let g = s.config.gravity;
        for b in s.bodies.iter_mut() {
            let ext = b.external_force(t);
            for k in 0..3 {
                if b.dofs[k].is_free() {
                    b.vel[k] += h * (b.contact_force[k] + ext[k] + b.mass * g[k]) / b.mass;
                }
            }
            if b.rot.is_free() {
                b.omega_z += h * (b.contact_torque_z + b.external_torque_z(t)) / b.inertia_z;
            }
        }
        // body sphere velocities follow the (now synchronised) body velocity
        if !fused {
            self.body_sphere_velocities();
        }
    }

    /// Positions, velocities and spins of body spheres from their bodies; returns the largest
    /// squared displacement of a body sphere since the last list build. Immobile bodies are
    /// placed once (at construction) and skipped afterwards; `exec` shares the spheres out.
    pub(super) fn place_body_spheres(&mut self, exec: Exec) -> f64 {
        let (lx, ly) = (self.state.config.lx, self.state.config.ly);
        let s = &mut self.state;
        let refp = &self.work.nl.ref_pos;
        let isa = self.work.isa.current();
        let fresh = refp.len() == s.pos.len();
        let bodies = &s.bodies;
        // with a team, each moving body's spheres in as many pieces as it has threads: a
        // plate's spheres are rewritten every step, and their stores cost most where another
        // core holds the lines (3–8 µs of a ~130 µs 2-thread step of the small fault, serially)
        let parts = exec.threads();
        let pieces = &mut self.work.pieces;
        pieces.clear();
        pieces.extend(
            bodies
                .iter()
                .enumerate()
                .filter(|(_, b)| !(b.immobile() && fresh))
                .flat_map(|(bi, b)| {
                    let n = b.offsets.len();
                    (0..parts)
                        .map(move |k| (bi, b.first + n * k / parts, b.first + n * (k + 1) / parts))
                })
                .filter(|p| p.2 > p.1),
        );
        let pieces = &pieces[..];
        let cuts = || pieces.iter().map(|&(_, a, b)| (a, b));
        let mut xs = split_at_offsets(&mut s.pos[..], cuts());
        let mut vs = split_at_offsets(&mut s.vel[..], cuts());
        let mut os = split_at_offsets(&mut s.omega[..], cuts());
        let jobs = pieces.iter().map(|&(bi, first, _)| PlaceJob {
            body: &bodies[bi],
            first,
            x: xs.next().expect("piece"),
            v: vs.next().expect("piece"),
            o: os.next().expect("piece"),
        });
        let ref_pos = fresh.then_some(&refp[..]);
        exec.fold(
            jobs,
            |job| {
                crate::simd::dispatch(
                    isa,
                    Placement {
                        job,
                        lx,
                        ly,
                        ref_pos,
                    },
                )
            },
            0.0,
            f64::max,
        )
    }

    /// Velocities of the spheres of moving bodies after the final kick.
    fn body_sphere_velocities(&mut self) {
        let s = &mut self.state;
        for b in &s.bodies {
            if b.immobile() {
                continue;
            }
            let w = Vec3::new(0.0, 0.0, b.omega_z);
            for (k, off) in b.offsets.iter().enumerate() {
                let arm = if b.omega_z == 0.0 {
                    Vec3::ZERO
                } else {
                    rotate_z(*off, b.angle)
                };
                s.vel[b.first + k] = b.vel + w.cross(arm);
            }
        }
    }
}
