//! Step 1 of the force pass with several ranges: the foreign pairs (second member in a later
//! range), evaluated in a parallel section of their own into a buffer of slots that the ranges
//! then read in pair order (see [`super`]).

use super::pairs::{cap_in_lanes, gather_lanes, keep_force, lane_out, law_lanes_isa, Shared};
use super::stats::StepStats;
use super::Slot;
use crate::contact::lanes::{Lanes, CAP, LANES};
use crate::contact::{Law, PairOut};
use crate::math::Vec3;
use crate::simd::Kernel;

/// Mark slots not touching before a screen fills the touching ones (the rest of a slot is
/// read only where it touches).
#[inline(always)]
fn untouch(slots: &mut [Slot]) {
    for s in slots {
        s.touching = false;
    }
}

/// Step 1 share: the foreign pairs (second member in a later range) of rows a..b, into the
/// buffer.
pub(super) struct ForeignJob<'s> {
    pub a: usize,
    pub b: usize,
    pub slots: &'s mut [Slot],
    pub pf: &'s mut [Vec3],
    pub xi: &'s mut [Vec3],
    pub lanes: &'s mut Lanes,
}

/// A [`ForeignJob`] with what it reads (the grains' velocities and spins), for
/// [`crate::simd::dispatch`].
pub(super) struct ForeignRun<'s, L, const F: bool, const R: bool, const E: bool> {
    pub job: ForeignJob<'s>,
    pub sh: &'s Shared<'s, L>,
    pub vel: &'s [Vec3],
    pub omega: &'s [Vec3],
}

impl<L: Law, const F: bool, const R: bool, const E: bool> Kernel for ForeignRun<'_, L, F, R, E> {
    type Out = StepStats;

    #[inline(always)]
    fn run(self) -> StepStats {
        self.job
            .run_body::<L, F, R, E>(self.sh, self.vel, self.omega)
    }
}

impl ForeignJob<'_> {
    #[inline(always)]
    fn run_body<L: Law, const F: bool, const R: bool, const E: bool>(
        self,
        sh: &Shared<L>,
        vel: &[Vec3],
        omega: &[Vec3],
    ) -> StepStats {
        let mut acc = StepStats::empty();
        // `base`: the share's first pair (springs, pair forces); `fbase`: its first foreign slot
        let (base, fbase) = (sh.start[self.a] as usize, sh.foreign_at[self.a] as usize);
        let slot = |i: usize, p: usize| sh.foreign_slot(i, p) - fbase;
        let ForeignJob {
            a,
            b,
            slots,
            pf,
            xi,
            lanes,
        } = self;
        let mut next = a;
        while next < b {
            // a block of rows whose touching foreign pairs fill the lanes, as in a range
            let r0 = next;
            let cap_here = cap_in_lanes(lanes);
            lanes.n = 0;
            while next < b && lanes.n < LANES {
                let (q1, q2) = (sh.cuts[next].0 as usize, sh.cuts[next].1 as usize);
                if q1 == q2 {
                    // most rows of a share have no foreign pair (only those near the cut do)
                    next += 1;
                    continue;
                }
                if lanes.n + (q2 - q1).next_multiple_of(4) > CAP {
                    break;
                }
                untouch(&mut slots[slot(next, q1)..slot(next, q2)]);
                // a row's foreign pairs are few (one or two): the scalar screen, without the
                // set-up of a vector loop
                sh.screen_lanes::<F>(next, q1, q2, xi, base, lanes);
                next += 1;
            }
            if next == r0 {
                // a row too long for the lanes: pair by pair
                let i = next;
                next += 1;
                let (q1, q2) = (sh.cuts[i].0 as usize, sh.cuts[i].1 as usize);
                untouch(&mut slots[slot(i, q1)..slot(i, q2)]);
                let take = |p: usize, _: usize, c: &PairOut| {
                    slots[slot(i, p)] = Slot {
                        o: *c,
                        touching: true,
                    }
                };
                acc.contacts_gg += sh.row_by_pairs::<F, R, E, false>(
                    i,
                    (q1, q2),
                    (vel[i], omega[i]),
                    (&mut *xi, &mut *pf, base),
                    &mut acc,
                    |j| (vel[j], omega[j]),
                    take,
                );
                continue;
            }
            acc.contacts_gg += lanes.n as u64;
            gather_lanes::<L, F, R>(sh, lanes, (vel, omega, &*xi), 0, base);
            law_lanes_isa::<L, F, R, E>(sh.inp.isa, &sh.k.gg, lanes, sh.k.dt, cap_here);
            for k in 0..lanes.n {
                let (p, i, j) = (
                    lanes.p[k] as usize,
                    lanes.i[k] as usize,
                    lanes.j[k] as usize,
                );
                let c = lane_out::<L, F, R, E, false>(
                    sh,
                    lanes,
                    k,
                    (i, vel[i], omega[i]),
                    (j, vel[j], omega[j]),
                    xi,
                    base,
                    &mut acc,
                );
                slots[slot(i, p)] = Slot {
                    o: c,
                    touching: true,
                };
                keep_force(pf, p - base, c.force);
            }
        }
        acc
    }
}
