//! The recorder's samples: each quantity of a sample read from the state, the step's counts
//! and the energy books (whose terms a sample computes once).

use super::energy::EnergyMemo;
use super::Engine;
use crate::body::Dof;
use crate::record::Quantity;

impl Engine {
    fn quantity(&self, q: Quantity, memo: &mut EnergyMemo) -> f64 {
        let s = &self.state;
        match q {
            Quantity::Time => s.time,
            Quantity::Step => s.step as f64,
            Quantity::BodyPos(b, a) => s.bodies[b].pos[a],
            Quantity::BodyVel(b, a) => s.bodies[b].vel[a],
            Quantity::BodyContactForce(b, a) => s.bodies[b].contact_force[a],
            Quantity::BodyExternalForce(b, a) => s.bodies[b].external_force(s.time)[a],
            Quantity::BodySpringForce(b, a) => match &s.bodies[b].dofs[a] {
                Dof::Free(law) => law
                    .spring
                    .map_or(0.0, |sp| sp.force(s.time, s.bodies[b].pos[a])),
                _ => 0.0,
            },
            Quantity::BodyAngle(b) => s.bodies[b].angle,
            Quantity::BodyOmega(b) => s.bodies[b].omega_z,
            Quantity::KineticTranslational => memo.kinetic_t(self),
            Quantity::KineticRotational => memo.kinetic_r(self),
            Quantity::ContactsGrainGrain => self.work.stats.contacts_gg as f64,
            Quantity::ContactsGrainBody => self.work.stats.contacts_gb as f64,
            Quantity::Sliding => self.work.stats.sliding as f64,
            Quantity::MaxOverlap => self.work.stats.max_overlap,
            Quantity::ElasticEnergy => memo.elastic(self),
            Quantity::Builds => self.work.nl.builds as f64,
            Quantity::Energy => memo.mechanical(self),
            Quantity::WorkIn => self.state.work_in,
            Quantity::Dissipated => self.state.dissipated,
            Quantity::EnergyResidual => self.energy_residual_with(memo),
        }
    }

    pub(super) fn sample(&mut self) {
        let Some(rec) = self.recorder.as_ref() else {
            return;
        };
        if !self.state.step.is_multiple_of(rec.interval) {
            return;
        }
        // the energies share their terms: each O(N) sum once per sample
        let mut memo = EnergyMemo::default();
        let values: Vec<f64> = rec
            .quantities
            .iter()
            .map(|&q| self.quantity(q, &mut memo))
            .collect();
        let rec = self.recorder.as_mut().expect("recorder");
        for (c, v) in rec.columns.iter_mut().zip(values) {
            c.push(v);
        }
    }
}
