//! Recovery from a failed step: the guard that judges a step (finite values, overlaps below the
//! limit, grains within the z bounds), the checkpoints, and the exact replay from the last one.

use super::Engine;
use crate::error::{Error, Instability, Result};
use crate::parallel::Exec;
use crate::pass::stats::NO_PAIR;
use crate::state::State;

/// Steps between checkpoints: the replay after a failure costs at most this many steps, a
/// checkpoint costs about one (so short `steps` calls in a loop do not pay one each).
pub(super) const CHECKPOINT_EVERY: u64 = 1000;

impl Engine {
    /// Whether a checkpoint is taken before step `step` (none yet, or the last one is
    /// [`CHECKPOINT_EVERY`] steps old).
    pub(super) fn checkpoint_due(&self, step: u64) -> bool {
        self.checkpoint
            .as_ref()
            .is_none_or(|c| step - c.step >= CHECKPOINT_EVERY)
    }

    /// Restore the checkpoint and replay the `good` steps that succeeded since it (without
    /// sampling: their samples are in the recorder already).
    pub(super) fn recover(&mut self, checkpoint: State, good: u64, err: Error) -> Error {
        let rec = self.recorder.take();
        let isa = self.work.isa.clone();
        let fresh = Engine::from_valid_state(checkpoint, self.work.threads, isa);
        self.state = fresh.state;
        self.work = fresh.work;
        for _ in 0..good {
            // the same steps again: deterministic, so they succeed again
            let _ = self.step_once(Exec::Serial, None, false);
        }
        self.recorder = rec;
        match err {
            Error::Unstable {
                kind,
                step,
                time,
                particle,
                detail,
                ..
            } => Error::Unstable {
                kind,
                step,
                time,
                particle,
                detail,
                restored_step: self.state.step,
            },
            other => other,
        }
    }

    pub(super) fn guard(&self) -> Result<()> {
        let s = &self.state;
        let unstable = |kind, particle: usize, detail: String| Error::Unstable {
            kind,
            step: s.step,
            time: s.time,
            particle,
            detail,
            restored_step: s.step,
        };
        let (first_bad, kind, z_bad) = self.work.bad_grain;
        let bad = (first_bad != usize::MAX && kind == 0).then_some(first_bad);
        if let Some(i) = bad {
            return Err(unstable(
                Instability::NonFinite,
                i,
                "position, velocity or force is not finite; reduce dt (let granfault choose it) or check \
                 stiffness, damping and applied forces"
                    .into(),
            ));
        }
        for (bi, b) in s.bodies.iter().enumerate() {
            if !(b.pos.is_finite() && b.vel.is_finite() && b.contact_force.is_finite()) {
                return Err(unstable(
                    Instability::NonFinite,
                    b.first,
                    format!("body {bi} has a non-finite position, velocity or force; reduce dt"),
                ));
            }
        }
        let st = &self.work.stats;
        if st.max_pair != NO_PAIR && st.max_overlap > s.config.max_overlap {
            let p = st.max_pair as usize;
            let (i, j) = (self.work.nl.first[p], self.work.nl.nbr[p]);
            return Err(unstable(
                Instability::Overlap,
                i as usize,
                format!(
                    "spheres {i} and {j} overlap by {:.3} of a diameter (limit {}); the load is too large \
                     for k_n or dt is too coarse: raise kn, lower the pressure/velocities, or reduce dt",
                    st.max_overlap, s.config.max_overlap
                ),
            ));
        }
        let (zlo, zhi) = s.z_bounds();
        {
            if first_bad != usize::MAX && kind == 1 {
                let i = first_bad;
                return Err(unstable(
                    Instability::Escaped,
                    i,
                    format!(
                        "grain {i} left the allowed range z in [{zlo}, {zhi}] (z = {:.4}); the plates \
                         have a gap it slipped through, or the run blew up: reduce dt or close the plates",
                        z_bad
                    ),
                ));
            }
        }
        Ok(())
    }
}
