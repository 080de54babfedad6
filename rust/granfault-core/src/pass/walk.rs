//! Step 2 of the force pass: the row walk of one range — its spheres' foreign sums, then its
//! rows in blocks (screen, gather and the law's lane form; then the lanes' results added in
//! row order, Newton pairs to both spheres), each grain kicked and screened once its row is
//! done, or the range's kick and drift at its end (see [`super`]).

use super::pairs::{add_to, block_stats, cap_in_lanes, gather, gather_lanes, keep_force, lane_out, law_lanes_isa, screen_span, torque_on, Shared};
use super::stats::StepStats;
use super::Slot;
use crate::contact::lanes::{Lanes, CAP};
use crate::contact::{Law, PairOut};
use crate::kick_drift::{bad_kind, Bad, DriftJob, NO_BAD};
use crate::math::Vec3;
use crate::simd::{self, at, at_mut, Kernel};

/// Step 2 of one row range: its spheres' sums and its pairs' springs and slots.
pub(super) struct RangeJob<'s> {
    pub a: usize,
    pub b: usize,
    /// Drifted positions and image counts of the range's grains (written when the pass drifts).
    pub x_next: &'s mut [Vec3],
    pub img: &'s mut [[i32; 2]],
    pub f: &'s mut [Vec3],
    pub t: &'s mut [Vec3],
    pub v: &'s mut [Vec3],
    pub o: &'s mut [Vec3],
    pub body: &'s mut Vec<(u32, PairOut)>,
    pub pf: &'s mut [Vec3],
    pub xi: &'s mut [Vec3],
    pub diss: &'s mut [f64],
    pub lanes: &'s mut Lanes,
    pub body_lanes: &'s mut Lanes,
    /// The rows where the range's blocks start.
    pub blocks: &'s [u32],
    /// The end of the range's spheres with foreign contributions (see [`foreign_ends`]).
    pub foreign_to: usize,
}

/// What a range returns: its statistics, its first bad grain (index, kind), its wall seconds,
/// its grains' largest squared displacement (when the pass drifts).
pub(super) type RangeOutcome = (StepStats, Bad, f64, f64);

/// A [`RangeJob`] with what it reads (the foreign slots, the body spheres' velocities and
/// spins), for [`crate::simd::dispatch`].
pub(super) struct RangeRun<'s, L, const F: bool, const R: bool, const E: bool> {
    pub job: RangeJob<'s>,
    pub sh: &'s Shared<'s, L>,
    pub foreign: &'s [Slot],
    pub bodies: (&'s [Vec3], &'s [Vec3]),
}

impl<L: Law, const F: bool, const R: bool, const E: bool> Kernel for RangeRun<'_, L, F, R, E> {
    type Out = RangeOutcome;

    #[inline(always)]
    fn run(self) -> RangeOutcome {
        self.job.run_body::<L, F, R, E>(self.sh, self.foreign, self.bodies)
    }
}

impl RangeJob<'_> {
    #[inline(always)]
    fn run_body<L: Law, const F: bool, const R: bool, const E: bool>(
        self,
        sh: &Shared<L>,
        foreign: &[Slot],
        (vel_b, omega_b): (&[Vec3], &[Vec3]),
    ) -> RangeOutcome {
        let clock = std::time::Instant::now();
        let (a, b, ng) = (self.a, self.b, sh.ng);
        let RangeJob { x_next, img, f, t, v, o, body: bo, pf, xi: xr, diss: dr, lanes, body_lanes: bl, blocks, foreign_to, .. } = self;
        let mut acc = StepStats::empty();
        let mut bad = NO_BAD;
        let base = sh.start[a] as usize;
        bo.clear();
        // foreign contributions first: they have the lowest pair ids (the spheres past
        // `foreign_to` have none; the first range has none, said outright: without it the walk
        // ran 2 % more instructions on one thread)
        let to = if a == 0 { a } else { foreign_to.clamp(a, b) };
        f[to - a..].fill(Vec3::ZERO);
        t[to - a..].fill(Vec3::ZERO);
        for jj in a..to {
            let (mut fj, mut tj) = (Vec3::ZERO, Vec3::ZERO);
            for &p in &sh.rev_pair[sh.rev_start[jj] as usize..sh.rev_start[jj + 1] as usize] {
                let i = sh.first[p as usize] as usize;
                if i >= a {
                    break;
                }
                let sl = &foreign[sh.foreign_slot(i, p as usize)];
                if sl.touching {
                    add_to::<F>(&mut fj, &mut tj, &sl.o, sh.radius[jj], true);
                }
            }
            f[jj - a] = fj;
            t[jj - a] = tj;
        }
        // the rows kick and screen their grains when the pass does not drift
        let kick_here = sh.inp.kick.filter(|_| sh.inp.drift.is_none());
        let has_foreign = !foreign.is_empty();
        let prefetch = ng >= PREFETCH_FROM;
        // the pair forces are kept when the pass does not drift (`pf` is empty otherwise)
        let keep = !pf.is_empty();
        for (nb, &r0) in blocks.iter().enumerate() {
            // 1. a block of rows with at most CAP listed pairs in all, their touching local
            // pairs in the lanes (a row with more is a block of its own, evaluated pair by pair)
            let r0 = r0 as usize;
            let next = blocks.get(nb + 1).map_or(b, |&r| r as usize);
            let (cap_here, cap_body) = (cap_in_lanes(lanes), cap_in_lanes(bl));
            (lanes.n, bl.n) = (0, 0);
            let p0 = sh.start[r0] as usize;
            let long_row = sh.start[next] as usize - p0 > CAP;
            if !long_row {
                if prefetch {
                    simd::prefetch_partners((sh.nbr, sh.pos), (&*v, &*o, &*f, &*t), a, b, sh.start[next] as usize);
                }
                screen_span::<L, F>(sh, lanes, Some(&mut *bl), (r0, next), (p0, sh.start[next] as usize), b, xr, base);
                gather_lanes::<L, F, R>(sh, lanes, (&*v, &*o, &*xr), a, base);
                acc.contacts_gg += lanes.n as u64;
                law_lanes_isa::<L, F, R, E>(&sh.k.gg, lanes, sh.k.dt, cap_here);
                block_stats(lanes, &mut acc);
                if bl.n > 0 {
                    gather::<L, F, R, true>(sh, bl, (&*v, &*o, &*xr), (vel_b, omega_b, ng), a, base);
                    acc.contacts_gb += bl.n as u64;
                    law_lanes_isa::<L, F, R, E>(&sh.k.gb, bl, sh.k.dt, cap_body);
                }
            }
            // 2. the local lanes in order: what goes to the second member (its force and
            // torque, in the order the rows would add it: a half list pairs a row only with
            // later spheres, whose own rows come after), the spring and the pair force; a
            // sliding lane left uncapped is evaluated again and its results put in the lane.
            // The first members' sums follow row by row, from the lanes. Two loops, not one:
            // together they held more values than the registers.
            let (mut k, mut kb) = (0, 0);
            // counts known to be within the arrays: no bounds checks on the lanes below
            let (nl, nb) = (lanes.n.min(CAP), bl.n.min(CAP));
            for q in 0..nl {
                let (p, i, j) = (lanes.p[q] as usize, lanes.i[q] as usize, lanes.j[q] as usize);
                if lanes.sliding[q] > 0.5 && !lanes.capped {
                    let c = lane_out::<L, F, R, E, false>(sh, lanes, q, (i, v[i - a], o[i - a]), (j, v[j - a], o[j - a]), xr, base, &mut acc);
                    keep_force(pf, p - base, c.force);
                    add_to::<F>(&mut f[j - a], &mut t[j - a], &c, sh.radius[j], true);
                    let ti = torque_on(&c, sh.radius[i]);
                    (lanes.fx[q], lanes.fy[q], lanes.fz[q]) = c.force.into();
                    (lanes.tix[q], lanes.tiy[q], lanes.tiz[q]) = ti.into();
                    lanes.dissipated[q] = c.dissipated;
                    continue;
                }
                let force = Vec3::new(lanes.fx[q], lanes.fy[q], lanes.fz[q]);
                debug_assert!(j > i && j < b && p >= base && (!F || p - base < xr.len()) && (!keep || p - base < pf.len()));
                // SAFETY: a local lane's second member is in (i, b) (a half list: j > i ≥ a;
                // the screen keeps j < b) and its pair is the range's (springs and pair
                // forces hold the range's pairs from `base`). The most frequent path of the
                // pass: its bounds checks were a fifth of its instructions.
                unsafe {
                    if keep {
                        *pf.get_unchecked_mut(p - base) = force;
                    }
                    *f.get_unchecked_mut(j - a) -= force;
                    if F {
                        *xr.get_unchecked_mut(p - base) = Vec3::new(lanes.sx[q], lanes.sy[q], lanes.sz[q]);
                        *t.get_unchecked_mut(j - a) += Vec3::new(lanes.tjx[q], lanes.tjy[q], lanes.tjz[q]);
                    }
                }
            }
            // 3. the block's rows in order: local pairs' sums, then the rest of each row
            // one copy of the row loop per case, so that the common one (no long row) carries no
            // registers for the long row's paths
            macro_rules! rows {
                ($long:expr, $foreign:expr) => {
                for i in r0..next {
                    // SAFETY (the row's own entries below, unchecked): a ≤ i < b ≤ n_grains, so the
                    // per-grain arrays hold i (`start`, n + 1 long, i + 1 too) and the range's
                    // slices i − a; the bounds checks were a tenth of the walk's instructions
                    debug_assert!(a <= i && i < b && b <= ng && v.len() == b - a && o.len() == b - a && f.len() == b - a && t.len() == b - a);
                    // the row's position, radius and velocities are read where they are needed: read
                    // at the top, they were held on the stack across the row for rare paths
                    let (mut fi, mut ti) = unsafe { (at(f, i - a), at(t, i - a)) };
                    let mut di = 0.0;
                    // local pairs: both spheres are this range's (Newton's third law)
                    while k < nl && lanes.i[k] as usize == i {
                        fi += Vec3::new(lanes.fx[k], lanes.fy[k], lanes.fz[k]);
                        if F {
                            ti += Vec3::new(lanes.tix[k], lanes.tiy[k], lanes.tiz[k]);
                        }
                        di += lanes.dissipated[k];
                        k += 1;
                    }
                    if $long {
                        let (lo, q1, ri) = (sh.start[i] as usize, sh.cuts[i].0 as usize, sh.radius[i]);
                        let (vs, os) = (&*v, &*o);
                        let take = |_: usize, j: usize, c: &PairOut| {
                            add_to::<F>(&mut fi, &mut ti, c, ri, false);
                            add_to::<F>(&mut f[j - a], &mut t[j - a], c, sh.radius[j], true);
                            di += c.dissipated;
                        };
                        acc.contacts_gg += sh.row_by_pairs::<F, R, E, false>(i, (lo, q1), (vs[i - a], os[i - a]), (&mut *xr, &mut *pf, base), &mut acc, |j| (vs[j - a], os[j - a]), take);
                    }
                    // foreign pairs: evaluated in step 1 (none on one thread)
                    if $foreign {
                        let ri = unsafe { at(sh.radius, i) };
                        for sl in &foreign[sh.foreign_at[i] as usize..sh.foreign_at[i + 1] as usize] {
                            if sl.touching {
                                add_to::<F>(&mut fi, &mut ti, &sl.o, ri, false);
                                di += sl.o.dissipated;
                            }
                        }
                    }
                    // grain–body pairs: the body sphere's share goes to the list
                    while kb < nb && bl.i[kb] as usize == i {
                        let (p, j) = (bl.p[kb] as usize, bl.j[kb] as usize);
                        let (ri, me) = unsafe { (at(sh.radius, i), (i, at(v, i - a), at(o, i - a))) };
                        let c = lane_out::<L, F, R, E, true>(sh, bl, kb, me, (j, vel_b[j - ng], omega_b[j - ng]), xr, base, &mut acc);
                        bo.push((j as u32, c));
                        keep_force(pf, p - base, c.force);
                        add_to::<F>(&mut fi, &mut ti, &c, ri, false);
                        di += c.dissipated;
                        kb += 1;
                    }
                    if $long {
                        // not in the lanes: pair by pair
                        let (q2, hi, ri) = (sh.cuts[i].1 as usize, sh.start[i + 1] as usize, sh.radius[i]);
                        let take = |_: usize, j: usize, c: &PairOut| {
                            bo.push((j as u32, *c));
                            add_to::<F>(&mut fi, &mut ti, c, ri, false);
                            di += c.dissipated;
                        };
                        acc.contacts_gb += sh.row_by_pairs::<F, R, E, true>(i, (q2, hi), (v[i - a], o[i - a]), (&mut *xr, &mut *pf, base), &mut acc, |j| (vel_b[j - ng], omega_b[j - ng]), take);
                    }
                    fi += sh.inp.gravity * unsafe { at(sh.mass, i) };
                    unsafe {
                        *at_mut(f, i - a) = fi;
                        *at_mut(t, i - a) = ti;
                    }
                    if E {
                        debug_assert!(dr.len() == b - a);
                        unsafe { *at_mut(dr, i - a) = di };
                    }
                    // the final kick and the guard's screen, unless the drift below does them
                    let Some(h) = kick_here else { continue };
                    let pi = unsafe { at(sh.pos, i) };
                    let vi = unsafe { at_mut(v, i - a) };
                    *vi += fi * (h * unsafe { at(sh.inp.inv_mass, i) });
                    if R {
                        unsafe { *at_mut(o, i - a) += ti * (h * at(sh.inp.inv_inertia, i)) };
                    }
                    if let (Some(kind), usize::MAX) = (bad_kind(pi, *vi, fi, sh.inp.z_bounds), bad.0) {
                        bad = (i, kind, pi.z);
                    }
                }
                };
            }
            // foreign pairs in the block's rows (a layer's worth of the range's last rows)
            let foreign_here = has_foreign && sh.foreign_at[r0] != sh.foreign_at[next];
            match (long_row, foreign_here) {
                (false, false) => rows!(false, false),
                (false, true) => rows!(false, true),
                (true, _) => rows!(true, foreign_here),
            }
        }
        // the final kick, the guard's screen and the next step's kick and drift: every pair of
        // this step with the range's grains is done
        let disp2 = match &sh.inp.drift {
            Some(dk) => {
                let (d2, b) = simd::drift::<R>(dk, DriftJob { base: a, x: x_next, from: Some(&sh.pos[a..b]), f: &*f, t: &*t, v, o, img });
                bad = b;
                d2
            }
            None => 0.0,
        };
        (acc, bad, clock.elapsed().as_secs_f64(), disp2)
    }
}

/// Systems of at least this many grains prefetch their blocks' partners, for any number of
/// ranges: what lies between a row and its partners a layer up is what must stay in cache, and
/// a layer does not shrink with the range. Below, that stays in L2 and the prefetches only cost
/// instructions (measured on the AMD EPYC, 1 thread: +14 % per step at 10³ grains, +3 % at
/// 9·10³, −14 % at 2·10⁴, −19 % at 3.6·10⁴).
const PREFETCH_FROM: usize = 12_000;
