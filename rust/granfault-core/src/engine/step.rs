//! The step pipeline, stage by stage (see [`super`] for the loop): the grains' kick–drift
//! ([`crate::kick_drift`], unless the last force pass did it), the bodies' first half
//! ([`super::bodies`]), the list check ([`super::list`]), the force pass with the final kick
//! ([`crate::pass`]), the bodies' final half kick, the energy books ([`super::energy`]) and the
//! guard ([`super::recovery`]).

use super::fallback::PROBE_STEPS;
use super::list::REPLAN_EVERY;
use super::Engine;
use crate::contact::{with_kernel, Law};
use crate::error::Result;
use crate::kick_drift::{DriftConsts, DriftJob};
use crate::math::{rotate_z, Vec3};
use crate::parallel::team::with_team;
use crate::parallel::{split_at_offsets, Exec};
use crate::pass::{force_pass, PairConsts, PassInput};

impl Engine {
    /// Advance `n` steps. On instability the engine is left at the last good step (it replays
    /// from the last checkpoint, which is exact) and the error says where and why.
    ///
    /// With more than one thread the steps run on a team of spinning threads. When the machine
    /// has more runnable threads than cores (other jobs), a team waits a time slice whenever
    /// one of its threads is not running, and runs slower than one thread. So the team watches
    /// its sections: when, in two windows of [`PROBE_STEPS`] steps in a row, more than a third
    /// of their time was spent waiting for a thread beyond what its share took, the steps
    /// continue on the calling thread alone, for
    /// [`BACKOFF_MIN`] steps at first and twice as long after each new fallback (at most
    /// [`BACKOFF_MAX`]), then the team is tried again. The results do not depend on it.
    ///
    /// While the instruction set is being measured ([`super::IsaChoice`]), the first steps run
    /// in timed blocks, one candidate each.
    pub fn steps(&mut self, n: u64) -> Result<()> {
        self.with_isa_trial(n, Engine::steps_on_team)
    }

    fn steps_on_team(&mut self, n: u64) -> Result<()> {
        if self.work.threads == 1 {
            return self.run_steps(n, Exec::Serial);
        }
        // the rest of a fallback on this thread, then the team
        let alone = self
            .work
            .serial_until
            .saturating_sub(self.state.step)
            .min(n);
        self.run_steps(alone, Exec::Serial)?;
        if alone == n {
            return Ok(());
        }
        with_team(self.work.threads, |team| {
            self.run_steps(n - alone, Exec::Team(team))
        })
    }

    /// Like [`Engine::steps`] but on the calling thread alone, whatever `threads` says (used
    /// to run many replicas side by side; results do not depend on it).
    pub fn steps_serial(&mut self, n: u64) -> Result<()> {
        self.with_isa_trial(n, |e, n| e.run_steps(n, Exec::Serial))
    }

    fn run_steps(&mut self, n: u64, mut exec: Exec) -> Result<()> {
        // Some(d²): the grains of this step were kicked and drifted by the last force pass
        let mut drifted = None;
        for k in 0..n {
            if self.work.probe.0 >= PROBE_STEPS {
                exec = self.watch_team(exec);
            }
            if self.checkpoint_due(self.state.step) {
                self.checkpoint = Some(self.export_state());
            }
            let before = self.state.step;
            // the next step's drift goes into this pass unless the state between them is read
            // (by a recorder sample, a checkpoint, or the caller after the last step)
            let after = before + 1;
            let sampled = self
                .recorder
                .as_ref()
                .is_some_and(|r| after.is_multiple_of(r.interval));
            let fuse = k + 1 < n && !sampled && !self.checkpoint_due(after);
            match self.step_once(exec, drifted, fuse) {
                Ok(d2) => drifted = d2,
                Err(e) => {
                    let cp = self
                        .checkpoint
                        .take()
                        .expect("a checkpoint precedes every step");
                    let good = before - cp.step;
                    return Err(self.recover(cp, good, e));
                }
            }
            self.sample();
            if matches!(exec, Exec::Team(_)) {
                self.work.probe.0 += 1;
            }
        }
        // a probe window may span calls (a caller that steps in short chunks)
        if let Exec::Team(team) = exec {
            self.add_lost(team);
        }
        Ok(())
    }

    /// One step. `drifted`: the last pass already gave the grains this step's first half kick
    /// and drift (with their largest squared displacement); `fuse`: this pass gives them the
    /// next step's and returns their displacement (the state is then mid-step until the next
    /// call).
    pub(super) fn step_once(
        &mut self,
        exec: Exec,
        drifted: Option<f64>,
        fuse: bool,
    ) -> Result<Option<f64>> {
        let switches = (
            self.work.friction,
            self.work.rotation,
            self.state.config.track_energy,
        );
        with_kernel!(self.work.law, self.state.config.scheme, L => match switches {
            (false, _, false) => self.step_generic::<L, false, false, false>(exec, drifted, fuse),
            (false, _, true) => self.step_generic::<L, false, false, true>(exec, drifted, fuse),
            (true, false, false) => self.step_generic::<L, true, false, false>(exec, drifted, fuse),
            (true, false, true) => self.step_generic::<L, true, false, true>(exec, drifted, fuse),
            (true, true, false) => self.step_generic::<L, true, true, false>(exec, drifted, fuse),
            (true, true, true) => self.step_generic::<L, true, true, true>(exec, drifted, fuse),
        })
    }

    fn step_generic<L: Law, const F: bool, const R: bool, const E: bool>(
        &mut self,
        exec: Exec,
        drifted: Option<f64>,
        fuse: bool,
    ) -> Result<Option<f64>> {
        let dt = self.state.config.dt;
        let h = 0.5 * dt;
        // kick + drift + wrap of the grains, and their largest displacement since the last list
        // build, in one pass (unless the last force pass did it)
        let grain_disp2 = match drifted {
            Some(d2) => d2,
            None => self.drift_grains::<R>(exec),
        };
        let t_new = self.state.time + dt;
        if E {
            self.keep_body_books();
        }
        self.move_bodies_first_half(h, dt, t_new);
        self.state.time = t_new;
        self.state.step += 1;
        let body_disp2 = self.place_body_spheres(exec);

        let skin = self.work.skin;
        if grain_disp2.max(body_disp2) > 0.25 * skin * skin {
            self.rebuild_list();
        }
        let next_disp2 = self.forces_generic::<L, F, R, E>(Some(h), fuse, exec);
        if self.work.threads > 1 && self.work.steps_since_plan >= REPLAN_EVERY {
            self.partition();
        }
        self.kick_bodies_second_half(h, fuse);
        if E {
            self.book_body_work();
        }
        self.guard().map(|()| fuse.then_some(next_disp2))
    }

    /// The grains' first half kick, drift and wrap (the kick–drift stage, each thread the grains
    /// of its force-pass range: they stay in its cache); returns their largest squared
    /// displacement since the last list build.
    fn drift_grains<const R: bool>(&mut self, exec: Exec) -> f64 {
        let ng = self.state.n_grains;
        let s = &mut self.state;
        let w = &self.work;
        let isa = w.isa.current();
        let k = DriftConsts::new(
            &s.config,
            &w.inv_mass,
            &w.inv_inertia,
            &w.nl.ref_pos,
            s.pos.len(),
            None,
        );
        // the force pass's row ranges: each thread drifts the grains it will sum (in cache)
        let whole = [(0, ng)];
        let cuts: &[(usize, usize)] = match exec {
            Exec::Team(_) if !w.forces.ranges.is_empty() => &w.forces.ranges,
            _ => &whole,
        };
        let mut xs = split_at_offsets(&mut s.pos[..ng], cuts.iter().copied());
        let mut vs = split_at_offsets(&mut s.vel[..ng], cuts.iter().copied());
        let mut os = split_at_offsets(&mut s.omega[..ng], cuts.iter().copied());
        let mut is = split_at_offsets(&mut s.image[..], cuts.iter().copied());
        let (force, torque) = (&s.force, &s.torque);
        let jobs = cuts.iter().map(|&(a, b)| DriftJob {
            base: a,
            x: xs.next().expect("range"),
            from: None,
            f: &force[a..b],
            t: &torque[a..b],
            v: vs.next().expect("range"),
            o: os.next().expect("range"),
            img: is.next().expect("range"),
        });
        exec.fold(
            jobs,
            |job| crate::simd::drift::<R>(isa, &k, job).0,
            0.0,
            f64::max,
        )
    }

    /// Evaluate forces and torques at the current positions (updates the tangential history).
    pub(super) fn compute_forces(&mut self) {
        let switches = (self.work.friction, self.work.rotation);
        with_kernel!(self.work.law, self.state.config.scheme, L => match switches {
            (false, _) => {
                self.forces_generic::<L, false, false, false>(None, false, Exec::Serial);
            }
            (true, false) => {
                self.forces_generic::<L, true, false, false>(None, false, Exec::Serial);
            }
            (true, true) => {
                self.forces_generic::<L, true, true, false>(None, false, Exec::Serial);
            }
        })
    }

    /// Contact forces at the current positions; with `kick = Some(dt/2)` the same pass also
    /// gives the grains their final half kick and screens them for the guard, and with `drift`
    /// the next step's first half kick and drift, returning the grains' largest squared
    /// displacement since the last list build (fewer parallel sections per step: what limits
    /// scaling on small systems is synchronisation).
    fn forces_generic<L: Law, const F: bool, const R: bool, const E: bool>(
        &mut self,
        kick: Option<f64>,
        drift: bool,
        exec: Exec,
    ) -> f64 {
        let w = &mut self.work;
        let s = &mut self.state;
        // the fused drift reads the list's reference positions while the pass holds the list
        let ref_pos = std::mem::take(&mut w.nl.ref_pos);
        let z_bounds = s.z_bounds();
        let inp = PassInput {
            k: PairConsts {
                lx: s.config.lx,
                ly: s.config.ly,
                dt: s.config.dt,
                n_grains: s.n_grains,
                gg: w.gg,
                gb: w.gb,
                body_k: w.body_k.as_deref(),
                uniform: w.uniform.as_ref(),
                inv_m: &w.inv_mass_contact,
                inv_diam: &w.inv_diam,
                radius: w.uniform_radius,
            },
            inv_mass: &w.inv_mass,
            inv_inertia: &w.inv_inertia,
            kick,
            drift: (drift && kick.is_some()).then(|| {
                DriftConsts::new(
                    &s.config,
                    &w.inv_mass,
                    &w.inv_inertia,
                    &ref_pos,
                    s.pos.len(),
                    Some(z_bounds),
                )
            }),
            z_bounds,
            gravity: s.config.gravity,
            damping: s.config.damping,
            isa: w.isa.current(),
        };
        let out = force_pass::<L, F, R, E>(&inp, s, &mut w.nl, &mut w.forces, exec);
        w.nl.ref_pos = ref_pos;
        w.stats = out.stats;
        w.bad_grain = out.bad;
        w.steps_since_plan += 1;
        if E {
            s.dissipated += out.dissipated;
        }
        // body totals: fixed sphere order, sequential
        for b in s.bodies.iter_mut() {
            let mut fsum = Vec3::ZERO;
            let mut tz = 0.0;
            for (k, off) in b.offsets.iter().enumerate() {
                let i = b.first + k;
                let arm = rotate_z(*off, b.angle);
                fsum += s.force[i];
                tz += arm.cross(s.force[i]).z + s.torque[i].z;
            }
            b.contact_force = fsum;
            b.contact_torque_z = tz;
        }
        out.drift_disp2
    }
}
