//! What every job of the force pass reads ([`Shared`]) and the per-pair work they share: the
//! branch-free screens of listed pairs, the scalar gather of the lanes' inputs (and the
//! dispatch to the vector ones of [`crate::simd`]), the law applied pair by pair or on the
//! lanes (by the law's two forms, [`Law`]), and the lanes' statistics.

use std::marker::PhantomData;

use super::stats::StepStats;
use super::{PairConsts, PassInput};
use crate::contact::lanes::{Lanes, CAP, LANE_WIDTH};
use crate::contact::{ContactConsts, Law, PairGeom, PairOut};
use crate::math::{min_image, Vec3};
use crate::simd::{self, Isa, Kernel, SpanInput};

/// Torque contribution of a pair on a sphere of radius `r`: its lever arm is r − δ/2.
#[inline(always)]
pub(super) fn torque_on(o: &PairOut, r: f64) -> Vec3 {
    o.torque_arm * (r - o.half_delta)
}

/// Accumulated sum of one sphere (force, torque) from a pair contribution with sign ±1 on F.
#[inline(always)]
pub(super) fn add_to<const F: bool>(f: &mut Vec3, t: &mut Vec3, o: &PairOut, r: f64, newton: bool) {
    if newton {
        *f -= o.force;
    } else {
        *f += o.force;
    }
    if F {
        *t += torque_on(o, r);
    }
}

/// Clear a spring unless `touching`, by a mask on its bits and a plain store (a select that
/// the compiler makes a masked store is slow on AMD cores).
#[inline(always)]
fn keep_if(x: &mut Vec3, touching: bool) {
    let m = (touching as u64).wrapping_neg();
    *x = Vec3::from_array(x.to_array().map(|c| f64::from_bits(c.to_bits() & m)));
}

/// Keep a pair's force for `Engine::contacts` (`pf` is empty when the pass does not keep them).
#[inline(always)]
pub(super) fn keep_force(pf: &mut [Vec3], at: usize, force: Vec3) {
    if let Some(x) = pf.get_mut(at) {
        *x = force;
    }
}

/// The spring of pair `at` of a range, or a scratch value when there is no history.
#[inline(always)]
fn spring_at<'s, const F: bool>(
    xi: &'s mut [Vec3],
    at: usize,
    scratch: &'s mut Vec3,
) -> &'s mut Vec3 {
    if F {
        &mut xi[at]
    } else {
        scratch
    }
}

/// What every range reads.
pub(super) struct Shared<'s, L> {
    pub k: &'s PairConsts<'s>,
    pub inp: &'s PassInput<'s>,
    pub ng: usize,
    pub start: &'s [u32],
    pub nbr: &'s [u32],
    pub first: &'s [u32],
    pub rev_start: &'s [u32],
    pub rev_pair: &'s [u32],
    pub pos: &'s [Vec3],
    pub radius: &'s [f64],
    pub mass: &'s [f64],
    pub cuts: &'s [(u32, u32)],
    pub foreign_at: &'s [u32],
    /// The loops that fill the lanes: AVX2 ([`crate::simd`]), or `Base`, the scalar ones here.
    pub fill: Isa,
    /// The contact law (a type: the pass is monomorphised over it).
    pub law: PhantomData<fn() -> L>,
}

/// Listed pairs screened per batch (the touching ones of a batch are then evaluated together).
const BATCH: usize = 32;

/// The touching pairs of one batch of a row, in pair order: pair id, separation r_i − r_j
/// (minimum image), |r_i − r_j|².
struct Touching {
    n: usize,
    p: [u32; BATCH],
    d: [Vec3; BATCH],
    r2: [f64; BATCH],
}

impl Touching {
    fn new() -> Self {
        Touching {
            n: 0,
            p: [0; BATCH],
            d: [Vec3::ZERO; BATCH],
            r2: [0.0; BATCH],
        }
    }

    /// (pair id, separation, r²) of the touching pairs found by the last screen.
    #[inline(always)]
    fn iter(&self) -> impl Iterator<Item = (usize, Vec3, f64)> + '_ {
        (0..self.n).map(|k| (self.p[k] as usize, self.d[k], self.r2[k]))
    }
}

impl<L: Law> Shared<'_, L> {
    /// The slot of foreign pair `p` of row `i` (see [`ForceBuffers::foreign_at`]).
    #[inline(always)]
    pub(super) fn foreign_slot(&self, i: usize, p: usize) -> usize {
        self.foreign_at[i] as usize + p - self.cuts[i].0 as usize
    }

    /// Screen the listed pairs `lo..hi` (at most [`BATCH`]) of the sphere at `pi` with radius
    /// `ri`: the touching ones into `out`, the springs of the others cleared (`xi` holds the
    /// springs of pairs `base..`). Without branches: about half the listed pairs touch, in no
    /// predictable pattern, so a branch per pair would mispredict often.
    #[inline(always)]
    fn screen<const F: bool>(
        &self,
        lo: usize,
        hi: usize,
        (pi, ri): (Vec3, f64),
        xi: &mut [Vec3],
        base: usize,
        out: &mut Touching,
    ) {
        let k = self.k;
        let mut n = 0;
        for p in lo..hi {
            let j = self.nbr[p] as usize;
            let d = separation(k, pi, self.pos[j]);
            let rs = ri + self.radius[j];
            let r2 = d.length_squared();
            let touching = r2 < rs * rs;
            out.p[n] = p as u32;
            out.d[n] = d;
            out.r2[n] = r2;
            n += touching as usize;
            if F {
                keep_if(&mut xi[p - base], touching);
            }
        }
        out.n = n;
    }

    /// Row `i`'s listed pairs `lo..hi` one by one (a row too long for the lanes), in pair order:
    /// screened `BATCH` at a time, each touching pair's law (`BODY`: with a body sphere, j's
    /// velocity and spin from `vel_j(j)`) kept in `pf` and handed to `take(p, j, out)`; the
    /// springs of pairs `base..` in `xi`. Returns how many touch.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn row_by_pairs<const F: bool, const R: bool, const E: bool, const BODY: bool>(
        &self,
        i: usize,
        (lo, hi): (usize, usize),
        (vi, oi): (Vec3, Vec3),
        (xi, pf, base): (&mut [Vec3], &mut [Vec3], usize),
        acc: &mut StepStats,
        vel_j: impl Fn(usize) -> (Vec3, Vec3),
        mut take: impl FnMut(usize, usize, &PairOut),
    ) -> u64 {
        let (pi, ri) = (self.pos[i], self.radius[i]);
        let (mut batch, mut scratch, mut touching) = (Touching::new(), Vec3::ZERO, 0);
        for from in (lo..hi).step_by(BATCH) {
            self.screen::<F>(from, (from + BATCH).min(hi), (pi, ri), xi, base, &mut batch);
            touching += batch.n as u64;
            for tp in batch.iter() {
                let p = tp.0;
                let j = self.nbr[p] as usize;
                let (vj, oj) = vel_j(j);
                let x = spring_at::<F>(xi, p - base, &mut scratch);
                let c = self.law::<F, R, E, BODY>(tp, (i, ri, vi, oi), (j, vj, oj), x, acc);
                keep_force(pf, p - base, c.force);
                take(p, j, &c);
            }
        }
        touching
    }

    /// [`Self::screen`] of row `i`'s listed pairs `lo..hi` into the lanes after those taken
    /// with their radii (room for all of them is the caller's to check).
    #[inline(always)]
    pub(super) fn screen_lanes<const F: bool>(
        &self,
        i: usize,
        lo: usize,
        hi: usize,
        xi: &mut [Vec3],
        base: usize,
        out: &mut Lanes,
    ) {
        let k = self.k;
        let (pi, ri) = (self.pos[i], self.radius[i]);
        let mut n = out.n;
        for p in lo..hi {
            let j = self.nbr[p] as usize;
            let d = separation(k, pi, self.pos[j]);
            let rj = self.radius[j];
            let rs = ri + rj;
            let r2 = d.length_squared();
            let touching = r2 < rs * rs;
            out.p[n] = p as u32;
            out.i[n] = i as u32;
            out.j[n] = j as u32;
            (out.dx[n], out.dy[n], out.dz[n], out.r2[n]) = (d.x, d.y, d.z, r2);
            (out.ri[n], out.rj[n]) = (ri, rj);
            n += touching as usize;
            if F {
                keep_if(&mut xi[p - base], touching);
            }
        }
        out.n = n;
    }

    /// The contact law for the touching pair `p` = (i, j) with separation `d` and |d|² = `r2`;
    /// `(vj, oj)` are j's velocity and spin; `BODY`: j is a body sphere (each loop holds one
    /// kind, so this costs no test per pair). The caller counts the contacts.
    #[inline(always)]
    fn law<const F: bool, const R: bool, const E: bool, const BODY: bool>(
        &self,
        (p, d, r2): (usize, Vec3, f64),
        (i, ri, vi, oi): (usize, f64, Vec3, Vec3),
        (j, vj, oj): (usize, Vec3, Vec3),
        xi: &mut Vec3,
        acc: &mut StepStats,
    ) -> PairOut {
        let k = self.k;
        let rj = self.radius[j];
        let r = r2.sqrt();
        let n = d * (1.0 / r);
        let delta = ri + rj - r;
        let h = 0.5 * delta;
        let spin = if R {
            oi * (ri - h) + oj * (rj - h)
        } else {
            Vec3::ZERO
        };
        let c = if BODY { k.body_consts(j) } else { &k.gg };
        let meff = k.meff::<BODY>(i, j);
        let geom = PairGeom {
            n,
            delta,
            vr: vi - vj,
            spin,
            meff,
            ri,
            rj,
        };
        let (o, sliding) = L::pair::<F, E>(c, &geom, xi, k.dt);
        acc.sliding += sliding as u64;
        // δ / min(d_i, d_j) as a product (1/(2R) per sphere, precomputed)
        acc.offer_overlap(delta * k.inv_diam[i].max(k.inv_diam[j]), p as u32);
        o
    }
}

/// The separation r_i − r_j of a sphere at `pj` from one at `pi`, minimum image along x and y
/// (the box of `k`, read once per screen by the caller).
#[inline(always)]
fn separation(k: &PairConsts, pi: Vec3, pj: Vec3) -> Vec3 {
    Vec3::new(
        min_image(pi.x - pj.x, k.lx),
        min_image(pi.y - pj.y, k.ly),
        pi.z - pj.z,
    )
}

/// Lane `k`'s pair output, its spring stored (`xi` from pair `base`) and counted in `acc`; a
/// sliding lane the lanes left uncapped is evaluated again by the scalar law (`(i, v_i, ω_i)`,
/// `(j, v_j, ω_j)`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn lane_out<L: Law, const F: bool, const R: bool, const E: bool, const BODY: bool>(
    sh: &Shared<L>,
    lanes: &Lanes,
    k: usize,
    (i, vi, oi): (usize, Vec3, Vec3),
    j: (usize, Vec3, Vec3),
    xi: &mut [Vec3],
    base: usize,
    acc: &mut StepStats,
) -> PairOut {
    let p = lanes.p[k] as usize;
    let sliding = lanes.sliding[k] > 0.5;
    if sliding && !lanes.capped {
        let tp = (
            p,
            Vec3::new(lanes.dx[k], lanes.dy[k], lanes.dz[k]),
            lanes.r2[k],
        );
        let mut scratch = Vec3::ZERO;
        let x = spring_at::<F>(xi, p - base, &mut scratch);
        return sh.law::<F, R, E, BODY>(tp, (i, sh.radius[i], vi, oi), j, x, acc);
    }
    if F {
        xi[p - base] = Vec3::new(lanes.sx[k], lanes.sy[k], lanes.sz[k]);
    }
    acc.sliding += sliding as u64;
    acc.offer_overlap(lanes.ov[k], p as u32);
    lanes.out(k)
}

/// The statistics of a block's evaluated lanes: its largest overlap (the first lane with it,
/// the smallest pair id), and the sliding lanes the lanes capped (those left to the scalar law
/// count themselves there, and offer their overlap again: the same value).
#[inline(always)]
pub(super) fn block_stats(l: &Lanes, acc: &mut StepStats) {
    // the largest overlap, four running maxima at a time (the same value as a scan in order:
    // a maximum does not depend on the order, and NaN never wins a `>`), then its first lane
    let ov = &l.ov[..l.n.min(CAP)];
    let mut m4 = [f64::NEG_INFINITY; 4];
    let quads = ov.chunks_exact(4);
    let rest = quads.remainder();
    for c in quads {
        for (m, &x) in m4.iter_mut().zip(c) {
            *m = if x > *m { x } else { *m };
        }
    }
    let best = m4
        .into_iter()
        .chain(rest.iter().copied())
        .fold(f64::NEG_INFINITY, |m, x| if x > m { x } else { m });
    if let Some(q) = ov
        .iter()
        .position(|&x| x == best)
        .filter(|_| best > f64::NEG_INFINITY)
    {
        acc.offer_overlap(best, l.p[q]);
    }
    if l.capped {
        acc.sliding += l.n_sliding() as u64;
    }
}

/// Whether the next block's lanes apply the Coulomb cap themselves: when more than one in
/// eight of the last block's lanes slid (below that, redoing them is cheaper).
#[inline(always)]
pub(super) fn cap_in_lanes(l: &Lanes) -> bool {
    8 * l.n_sliding() > l.n
}

/// The lanes' remaining inputs (the screens filled the radii): velocities v_i − v_j, spins,
/// springs (`xi` from pair `base`; none without friction), effective masses. The first
/// members' velocities and spins are in `(v, o)` from sphere `a`, the second members' in
/// `(v2, o2)` from sphere `a2` (the same arrays for grain–grain lanes, the body spheres' for
/// `BODY` lanes).
#[inline(always)]
#[allow(clippy::type_complexity)]
pub(super) fn gather<L: Law, const F: bool, const R: bool, const BODY: bool>(
    sh: &Shared<L>,
    l: &mut Lanes,
    (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]),
    (v2, o2, a2): (&[Vec3], &[Vec3], usize),
    a: usize,
    base: usize,
) {
    let k = sh.k;
    for q in 0..l.n {
        let (i, j, p) = (l.i[q] as usize, l.j[q] as usize, l.p[q] as usize);
        let vr = v[i - a] - v2[j - a2];
        (l.vx[q], l.vy[q], l.vz[q]) = (vr.x, vr.y, vr.z);
        if R {
            let (oi, oj) = (o[i - a], o2[j - a2]);
            (l.oix[q], l.oiy[q], l.oiz[q]) = (oi.x, oi.y, oi.z);
            (l.ojx[q], l.ojy[q], l.ojz[q]) = (oj.x, oj.y, oj.z);
        }
        if F {
            let x = xi[p - base];
            (l.sx[q], l.sy[q], l.sz[q]) = (x.x, x.y, x.z);
        }
        l.meff[q] = k.meff::<BODY>(i, j);
    }
}

/// Append to the lanes the touching pairs of the listed pairs `p0..p1` (whole rows `r0..r1`)
/// whose second member is below `limit`, and with `body` the touching grain–body pairs to
/// those lanes; clear the springs (`xi` from pair `base`) of the span's pairs that do not
/// touch. Each needs room for `p1 − p0` rounded up to 4 more.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn screen_span<L: Law, const F: bool>(
    sh: &Shared<L>,
    l: &mut Lanes,
    mut body: Option<&mut Lanes>,
    (r0, r1): (usize, usize),
    (p0, p1): (usize, usize),
    limit: usize,
    xi: &mut [Vec3],
    base: usize,
) {
    if sh.fill != Isa::Base {
        let k = sh.k;
        let span = SpanInput {
            nbr: sh.nbr,
            first: sh.first,
            pos: sh.pos,
            radius: sh.radius,
            uniform_radius: k.radius,
            lx: k.lx,
            ly: k.ly,
        };
        // `fill` is AVX2 only when the CPU has it and the indices fit; the room is the
        // caller's, and every index comes from the list
        simd::screen_span::<F>(
            &span,
            (p0, p1),
            limit as u32,
            body.as_deref_mut().map(|b| (sh.ng as u32, b)),
            xi,
            base,
            l,
        );
        return;
    }
    for i in r0..r1 {
        // the pairs of the span in row i, up to the first whose second member is not below `limit`
        let (lo, hi) = (
            (sh.start[i] as usize).max(p0),
            (sh.start[i + 1] as usize).min(p1),
        );
        let end = lo + sh.nbr[lo..hi].partition_point(|&j| (j as usize) < limit);
        sh.screen_lanes::<F>(i, lo, end, xi, base, l);
        if let Some(bl) = body.as_deref_mut() {
            sh.screen_lanes::<F>(i, sh.cuts[i].1 as usize, hi, xi, base, bl);
        }
    }
}

/// The lanes' remaining inputs (see [`gather`]), by the loops of [`Shared::fill`].
#[inline(always)]
pub(super) fn gather_lanes<L: Law, const F: bool, const R: bool>(
    sh: &Shared<L>,
    l: &mut Lanes,
    (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]),
    a: usize,
    base: usize,
) {
    if sh.fill != Isa::Base {
        // as in `screen_span`; the lanes' indices come from the list
        simd::gather::<F, R>(
            l,
            (v, o, xi),
            a,
            base,
            sh.k.uniform.map(|u| u.0),
            sh.k.inv_m,
        );
        return;
    }
    gather::<L, F, R, false>(sh, l, (v, o, xi), (v, o, a), a, base);
}

/// The law's lane form on the lanes with contact constants `c`, compiled for the instruction
/// set in use. A function of its own on purpose: inlined into the force pass, the loop is left
/// scalar by LLVM. `cap_here`: apply the Coulomb cap in the lanes (two more square roots and
/// divisions per lane: worth it where many contacts slide) instead of leaving sliding lanes to
/// the scalar law.
#[inline(never)]
pub(super) fn law_lanes_isa<L: Law, const F: bool, const R: bool, const E: bool>(
    isa: Isa,
    c: &ContactConsts,
    l: &mut Lanes,
    dt: f64,
    cap_here: bool,
) {
    l.capped = cap_here;
    if cap_here {
        simd::dispatch(
            isa,
            LawJob::<L, F, R, E, true> {
                c,
                l,
                dt,
                law: PhantomData,
            },
        )
    } else {
        simd::dispatch(
            isa,
            LawJob::<L, F, R, E, false> {
                c,
                l,
                dt,
                law: PhantomData,
            },
        )
    }
}

/// One evaluation of the lanes by the law's lane form, for [`simd::dispatch`].
struct LawJob<'a, L, const F: bool, const R: bool, const E: bool, const C: bool> {
    c: &'a ContactConsts,
    l: &'a mut Lanes,
    dt: f64,
    law: PhantomData<fn() -> L>,
}

impl<L: Law, const F: bool, const R: bool, const E: bool, const C: bool> Kernel
    for LawJob<'_, L, F, R, E, C>
{
    type Out = ();

    #[inline(always)]
    fn run(self) {
        L::lanes::<F, R, E, C>(self.c, self.l, self.dt, LANE_WIDTH)
    }
}
