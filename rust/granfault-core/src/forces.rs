//! The force pass: every listed pair's contact force, summed onto its two spheres in one fixed
//! order, with the grains' final half kick and the guard's screen fused in.
//!
//! Order. A sphere's force is the sum of its touching pairs' contributions in ascending pair id
//! (the half list's rows in sphere order): first the pairs where it is the second member (rows
//! of lower spheres), then its own row, then gravity. One thread gets that order for free by
//! walking the rows and adding each pair to both spheres at once (Newton's third law, no
//! per-pair buffer). With T threads the grain rows are cut into T ranges of about equal pair
//! counts. A pair whose second member lies in a later range ("foreign") is evaluated first, in
//! a parallel section of its own, into a buffer; each range then starts its spheres' sums with
//! their foreign contributions (all of lower pair id than any of the range's own pairs) and
//! walks its rows like the single thread. The sums, and so the trajectory, are bitwise the
//! same for every T. A grain's sum is complete once its row is done (later rows only hold
//! higher spheres), so it is kicked right there, while in cache.
//!
//! Pairs with a body sphere go to a buffer as well: body-sphere forces are only needed for the
//! body totals, summed afterwards in a fixed order.

use crate::contact::{hooke_silbert_lanes_on, ContactConsts, Lanes, PairOut, Simd, LANES};
use crate::engine::StepStats;
use crate::math::{min_image, Vec3};
use crate::neighbor::NeighborList;
use crate::state::State;
use rayon::prelude::*;

/// One evaluated pair, kept for a later consumer (foreign and grain–body pairs).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Slot {
    pub o: PairOut,
    pub touching: bool,
}

/// Buffers of the pass (workspace, resized in place, never saved).
#[derive(Debug, Clone, Default)]
pub(crate) struct ForceBuffers {
    /// Grain row ranges [a, b), one per thread (set at each list build and thread change).
    pub ranges: Vec<(usize, usize)>,
    /// Per grain row: the first pair whose second member is foreign (in a later range), and the
    /// first with a body sphere (rows are sorted, so local | foreign | body).
    pub cuts: Vec<(u32, u32)>,
    /// Foreign pairs, by pair id (only those entries are written and read).
    pub foreign: Vec<Slot>,
    /// Grain–body pairs, by pair id.
    pub body: Vec<Slot>,
    /// Energy dissipated per grain row (energy books only), summed in row order.
    pub diss_row: Vec<f64>,
    /// Force on i of every touching pair at the last evaluation, by pair id (what
    /// `Engine::contacts` reports; entries of pairs not touching are stale).
    pub pair_force: Vec<Vec3>,
    /// Batch scratch, one per range.
    pub batches: Vec<Batch>,
}

/// Constants of the pair kernel.
pub(crate) struct PairConsts<'a> {
    pub lx: f64,
    pub ly: f64,
    pub dt: f64,
    pub n_grains: usize,
    pub gg: ContactConsts,
    pub gb: ContactConsts,
    /// (m_eff, dashpot) of grain–grain pairs and per body sphere, when all grains weigh the same.
    pub uniform: Option<&'a ((f64, f64), Vec<(f64, f64)>)>,
    /// 1/m entering m_eff (grains 1/m, movable bodies 1/M, immobile bodies 0).
    pub inv_m: &'a [f64],
    /// Instruction set of the batched kernel.
    pub simd: Simd,
}

/// What the pass needs besides the state and the list.
pub(crate) struct PassInput<'a> {
    pub k: PairConsts<'a>,
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    /// `Some(dt/2)`: also give the grains their final half kick and screen them.
    pub kick: Option<f64>,
    pub z_bounds: (f64, f64),
    pub gravity: Vec3,
}

/// Results of the pass.
pub(crate) struct PassOutcome {
    pub stats: StepStats,
    /// First grain found non-finite (kind 0) or out of bounds (kind 1); usize::MAX if none.
    pub bad: (usize, u8),
    /// Energy dissipated by the pairs this step (energy books only).
    pub dissipated: f64,
}

/// Cut the grain rows into at most `parts` ranges of about equal pair counts.
pub(crate) fn partition_rows(start: &[u32], n_grains: usize, parts: usize) -> Vec<(usize, usize)> {
    if n_grains == 0 {
        return Vec::new();
    }
    let total = start[n_grains] as usize;
    let mut out = Vec::with_capacity(parts);
    let mut a = 0;
    for k in 1..=parts {
        let b = if k == parts {
            n_grains
        } else {
            let target = (total * k / parts) as u32;
            start[..=n_grains].partition_point(|&s| s < target).clamp(a, n_grains)
        };
        if b > a {
            out.push((a, b));
            a = b;
        }
    }
    out
}

/// Row cuts (first foreign pair, first body pair) for `ranges`; see [`ForceBuffers::cuts`].
pub(crate) fn row_cuts(start: &[u32], nbr: &[u32], n_grains: usize, ranges: &[(usize, usize)]) -> Vec<(u32, u32)> {
    let mut cuts = Vec::with_capacity(n_grains);
    for &(a, b) in ranges {
        for i in a..b {
            let (lo, hi) = (start[i] as usize, start[i + 1] as usize);
            cuts.push((row_cut(nbr, lo, hi, b) as u32, row_cut(nbr, lo, hi, n_grains) as u32));
        }
    }
    cuts
}

/// Torque contribution of a pair on a sphere of radius `r`: its lever arm is r − δ/2.
#[inline(always)]
fn torque_on(o: &PairOut, r: f64) -> Vec3 {
    o.torque_arm * (r - o.half_delta)
}

/// Event marker: the pair was evaluated in step 1 (its result is in the foreign buffer).
const FOREIGN: u32 = u32::MAX;

/// Scratch of one row range: the lanes of a batch of touching pairs, their pair ids, and the
/// batch's events (pair id, lane or [`FOREIGN`]) in ascending pair id.
#[derive(Debug, Clone)]
pub(crate) struct Batch {
    lanes: Box<Lanes>,
    pair: Vec<u32>,
    events: Vec<(u32, u32)>,
    /// lanes and events filled, candidate pairs seen
    m: usize,
    e: usize,
    seen: usize,
}

impl Default for Batch {
    fn default() -> Self {
        Batch { lanes: Box::default(), pair: vec![0; LANES], events: vec![(0, 0); LANES], m: 0, e: 0, seen: 0 }
    }
}

impl Batch {
    fn full(&self) -> bool {
        self.seen == LANES
    }

    /// Screen candidate pair `p` without a branch: its separation goes to lane `m`, and `m`
    /// (and the event count) advance only if the spheres touch. A spring left by a contact that
    /// has just opened is cleared. Returns whether they touch.
    #[inline(always)]
    fn screen<const F: bool>(&mut self, k: &PairConsts, p: usize, (pi, ri): (Vec3, f64), (pj, rj): (Vec3, f64), xi: &mut Vec3) -> bool {
        let d = Vec3::new(min_image(pi.x - pj.x, k.lx), min_image(pi.y - pj.y, k.ly), pi.z - pj.z);
        let rs = ri + rj;
        let r2 = d.length_squared();
        let touching = r2 < rs * rs;
        let (m, l) = (self.m, &mut *self.lanes);
        l.dx[m] = d.x;
        l.dy[m] = d.y;
        l.dz[m] = d.z;
        l.r2[m] = r2;
        if F {
            // a select, not a branch: whether a pair touches is unpredictable
            *xi = Vec3::select(glam::BVec3::splat(touching), *xi, Vec3::ZERO);
        }
        self.pair[m] = p as u32;
        self.events[self.e] = (p as u32, m as u32);
        self.m += touching as usize;
        self.e += touching as usize;
        self.seen += 1;
        touching
    }

    /// A pair evaluated in step 1, at its place in the order.
    fn foreign(&mut self, p: usize, touching: bool) {
        if touching {
            self.events[self.e] = (p as u32, FOREIGN);
            self.e += 1;
        }
        self.seen += 1;
    }

    /// Gather radii, velocities, springs and masses of the touching lanes and run the law on
    /// them. `vel(j)` gives (v_j, ω_j) for any sphere the batch holds, `spring(p)` pair p's ξ.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<const F: bool, const R: bool, const E: bool>(
        &mut self,
        k: &PairConsts,
        first: &[u32],
        nbr: &[u32],
        radius: &[f64],
        vel: impl Fn(usize) -> (Vec3, Vec3),
        spring: impl Fn(usize) -> Vec3,
    ) {
        let l = &mut *self.lanes;
        for q in 0..self.m {
            let p = self.pair[q] as usize;
            let (i, j) = (first[p] as usize, nbr[p] as usize);
            l.ri[q] = radius[i];
            l.rj[q] = radius[j];
            l.body[q] = if j >= k.n_grains { 1.0 } else { 0.0 };
            if F {
                let x = spring(p);
                (l.sx[q], l.sy[q], l.sz[q]) = (x.x, x.y, x.z);
            }
            let ((vi, oi), (vj, oj)) = (vel(i), vel(j));
            let vr = vi - vj;
            l.vx[q] = vr.x;
            l.vy[q] = vr.y;
            l.vz[q] = vr.z;
            if R {
                l.oix[q] = oi.x;
                l.oiy[q] = oi.y;
                l.oiz[q] = oi.z;
                l.ojx[q] = oj.x;
                l.ojy[q] = oj.y;
                l.ojz[q] = oj.z;
            }
            let body = j >= k.n_grains;
            let (meff, dashpot) = match k.uniform {
                Some((gg, gb)) => {
                    if body {
                        gb[j - k.n_grains]
                    } else {
                        *gg
                    }
                }
                None => {
                    let c = if body { &k.gb } else { &k.gg };
                    let meff = 1.0 / (k.inv_m[i] + k.inv_m[j]);
                    (meff, c.damp * (c.kn * meff).sqrt())
                }
            };
            l.meff[q] = meff;
            l.dashpot[q] = dashpot;
        }
        l.len = self.m;
        hooke_silbert_lanes_on::<F, R, E>(k.simd, &k.gg, &k.gb, l, k.dt);
    }

    /// Count lane `q` of pair `p` into the step's statistics.
    #[inline(always)]
    fn count(&self, q: usize, p: u32, acc: &mut StepStats) {
        let body = self.lanes.body[q] > 0.5;
        acc.contacts_gg += (!body) as u64;
        acc.contacts_gb += body as u64;
        acc.sliding += (self.lanes.sliding[q] > 0.5) as u64;
        acc.offer_overlap(self.lanes.overlap[q], p);
    }

    fn clear(&mut self) {
        self.m = 0;
        self.e = 0;
        self.seen = 0;
    }
}

/// The pieces [a, b) of `v` for ascending, non-overlapping `cuts`, as disjoint mutable slices.
fn split_at_offsets<'s, T>(mut v: &'s mut [T], cuts: impl Iterator<Item = (usize, usize)>) -> Vec<&'s mut [T]> {
    let mut pos = 0;
    let mut out = Vec::new();
    for (a, b) in cuts {
        let rest = std::mem::take(&mut v);
        let (_, rest) = rest.split_at_mut(a - pos);
        let (piece, rest) = rest.split_at_mut(b - a);
        out.push(piece);
        v = rest;
        pos = b;
    }
    out
}

/// The ranges' pieces of the spring list; empty pieces for a frictionless system (no history).
fn springs<'s, const F: bool>(xi: &'s mut [Vec3], cuts: impl Iterator<Item = (usize, usize)>) -> Vec<&'s mut [Vec3]> {
    if F {
        split_at_offsets(xi, cuts)
    } else {
        cuts.map(|_| <&mut [Vec3]>::default()).collect()
    }
}

/// The spring of pair `at` of a range, or a scratch value when there is no history.
#[inline(always)]
fn spring_at<'s, const F: bool>(xi: &'s mut [Vec3], at: usize, scratch: &'s mut Vec3) -> &'s mut Vec3 {
    if F {
        &mut xi[at]
    } else {
        scratch
    }
}

/// Index of the first pair of a row (pairs a..b) whose second member is ≥ `limit`.
#[inline(always)]
fn row_cut(nbr: &[u32], a: usize, b: usize, limit: usize) -> usize {
    a + nbr[a..b].partition_point(|&j| (j as usize) < limit)
}

/// The share of one row range in step 2: its spheres' sums and its pairs' springs and slots.
struct RangeJob<'s> {
    a: usize,
    b: usize,
    f: &'s mut [Vec3],
    t: &'s mut [Vec3],
    v: &'s mut [Vec3],
    o: &'s mut [Vec3],
    body: &'s mut [Slot],
    pf: &'s mut [Vec3],
    xi: &'s mut [Vec3],
    diss: &'s mut [f64],
    batch: &'s mut Batch,
}

/// What every range reads in step 2.
struct Shared<'s> {
    k: &'s PairConsts<'s>,
    inp: &'s PassInput<'s>,
    ng: usize,
    start: &'s [u32],
    nbr: &'s [u32],
    first: &'s [u32],
    rev_start: &'s [u32],
    rev_pair: &'s [u32],
    pos: &'s [Vec3],
    radius: &'s [f64],
    mass: &'s [f64],
    vel_b: &'s [Vec3],
    omega_b: &'s [Vec3],
    foreign: &'s [Slot],
    cuts: &'s [(u32, u32)],
}

impl<'s> RangeJob<'s> {
    /// Step 2 for this range; returns its statistics and first bad grain.
    fn run<const F: bool, const R: bool, const E: bool>(mut self, sh: &Shared) -> (StepStats, (usize, u8)) {
        let (a, b) = (self.a, self.b);
        let mut acc = StepStats::empty();
        let mut bad = (usize::MAX, 0u8);
        let base = sh.start[a] as usize;
        // foreign contributions first: they have the lowest pair ids
        for jj in a..b {
            let (mut fj, mut tj) = (Vec3::ZERO, Vec3::ZERO);
            for &p in &sh.rev_pair[sh.rev_start[jj] as usize..sh.rev_start[jj + 1] as usize] {
                if sh.first[p as usize] as usize >= a {
                    break;
                }
                let sl = &sh.foreign[p as usize];
                if sl.touching {
                    fj -= sl.o.force;
                    if F {
                        tj += torque_on(&sl.o, sh.radius[jj]);
                    }
                }
            }
            self.f[jj - a] = fj;
            self.t[jj - a] = tj;
            self.diss[jj - a] = 0.0;
        }
        let mut kicked = a;
        for i in a..b {
            let (lo, hi) = (sh.start[i] as usize, sh.start[i + 1] as usize);
            let (q1, q2) = (sh.cuts[i].0 as usize, sh.cuts[i].1 as usize);
            let me = (sh.pos[i], sh.radius[i]);
            for p in lo..q1 {
                let j = sh.nbr[p] as usize;
                let mut scratch = Vec3::ZERO;
                let x = spring_at::<F>(self.xi, p - base, &mut scratch);
                self.batch.screen::<F>(sh.k, p, me, (sh.pos[j], sh.radius[j]), x);
                if self.batch.full() {
                    kicked = self.flush::<F, R, E>(sh, kicked, i, &mut acc, &mut bad);
                }
            }
            for p in q1..q2 {
                self.batch.foreign(p, sh.foreign[p].touching);
                if self.batch.full() {
                    kicked = self.flush::<F, R, E>(sh, kicked, i, &mut acc, &mut bad);
                }
            }
            for p in q2..hi {
                let j = sh.nbr[p] as usize;
                let mut scratch = Vec3::ZERO;
                let x = spring_at::<F>(self.xi, p - base, &mut scratch);
                let touching = self.batch.screen::<F>(sh.k, p, me, (sh.pos[j], sh.radius[j]), x);
                self.body[p - base].touching = touching;
                if self.batch.full() {
                    kicked = self.flush::<F, R, E>(sh, kicked, i, &mut acc, &mut bad);
                }
            }
        }
        self.flush::<F, R, E>(sh, kicked, b, &mut acc, &mut bad);
        (acc, bad)
    }

    /// Evaluate the batch, add its events in pair order, then finish the rows [kicked, done)
    /// (gravity, kick, screen): no later pair touches them. Returns `done`.
    fn flush<const F: bool, const R: bool, const E: bool>(&mut self, sh: &Shared, kicked: usize, done: usize, acc: &mut StepStats, bad: &mut (usize, u8)) -> usize {
        let (a, ng) = (self.a, sh.ng);
        let base = sh.start[a] as usize;
        let bt = &mut *self.batch;
        {
            let (v, o, xr) = (&*self.v, &*self.o, &*self.xi);
            bt.evaluate::<F, R, E>(
                sh.k,
                sh.first,
                sh.nbr,
                sh.radius,
                |j| if j >= ng { (sh.vel_b[j - ng], sh.omega_b[j - ng]) } else { (v[j - a], o[j - a]) },
                |p| xr[p - base],
            );
        }
        for &(p, q) in &bt.events[..bt.e] {
            let (i, j) = (sh.first[p as usize] as usize, sh.nbr[p as usize] as usize);
            let at = p as usize - base;
            let c = if q == FOREIGN { sh.foreign[p as usize].o } else { bt.lanes.out(q as usize) };
            self.f[i - a] += c.force;
            if F {
                self.t[i - a] += torque_on(&c, sh.radius[i]);
            }
            if E {
                self.diss[i - a] += c.dissipated;
            }
            if q == FOREIGN {
                continue;
            }
            if j < ng {
                self.f[j - a] -= c.force;
                if F {
                    self.t[j - a] += torque_on(&c, sh.radius[j]);
                }
            } else {
                self.body[at].o = c;
            }
            self.pf[at] = c.force;
            if F {
                self.xi[at] = bt.lanes.spring(q as usize);
            }
            bt.count(q as usize, p, acc);
        }
        bt.clear();
        let (zlo, zhi) = sh.inp.z_bounds;
        for i in kicked..done {
            let fi = self.f[i - a] + sh.inp.gravity * sh.mass[i];
            self.f[i - a] = fi;
            let Some(h) = sh.inp.kick else { continue };
            let vi = &mut self.v[i - a];
            *vi += fi * (h * sh.inp.inv_mass[i]);
            if R {
                self.o[i - a] += self.t[i - a] * (h * sh.inp.inv_inertia[i]);
            }
            // x·0 is 0 for finite x and NaN otherwise: one test for all nine components
            let pi = sh.pos[i];
            let probe = (pi.element_sum() + vi.element_sum() + fi.element_sum()) * 0.0;
            if bad.0 == usize::MAX {
                if probe != 0.0 {
                    *bad = (i, 0);
                } else if pi.z < zlo || pi.z > zhi {
                    *bad = (i, 1);
                }
            }
        }
        done
    }
}

/// Run the pass: forces and torques of all spheres (grains kicked and screened with
/// `kick`), tangential springs advanced by one step.
pub(crate) fn force_pass<const F: bool, const R: bool, const E: bool>(
    inp: &PassInput,
    s: &mut State,
    nl: &mut NeighborList,
    buf: &mut ForceBuffers,
) -> PassOutcome {
    let ng = s.n_grains;
    let npairs = nl.nbr.len();
    let NeighborList { start, nbr, first, rev_start, rev_pair, xi, .. } = nl;
    let (start, nbr, first, rev_start, rev_pair) = (&start[..], &nbr[..], &first[..], &rev_start[..], &rev_pair[..]);
    let State { pos, radius, mass, vel, omega, force, torque, .. } = s;
    let (pos, radius, mass) = (&pos[..], &radius[..], &mass[..]);
    buf.foreign.resize(npairs, Slot::default());
    buf.body.resize(npairs, Slot::default());
    buf.pair_force.resize(npairs, Vec3::ZERO);
    buf.diss_row.resize(ng, 0.0);
    buf.batches.resize_with(buf.ranges.len(), Batch::default);
    let k = &inp.k;
    let ranges = &buf.ranges;
    let cuts = &buf.cuts[..];
    let pair_span = |&(a, b): &(usize, usize)| (start[a] as usize, start[b] as usize);

    // 1. foreign pairs (several ranges only), into their buffer
    let mut stats = StepStats::empty();
    if ranges.len() > 1 {
        let mut fo = split_at_offsets(&mut buf.foreign[..], ranges.iter().map(pair_span)).into_iter();
        let mut pfs = split_at_offsets(&mut buf.pair_force[..], ranges.iter().map(pair_span)).into_iter();
        let mut xs = springs::<F>(xi, ranges.iter().map(pair_span)).into_iter();
        let jobs: Vec<_> = ranges
            .iter()
            .zip(buf.batches.iter_mut())
            .map(|(r, bt)| (*r, fo.next().expect("range"), pfs.next().expect("range"), xs.next().expect("range"), bt))
            .collect();
        let (vel_all, omega_all) = (&vel[..], &omega[..]);
        stats = jobs
            .into_par_iter()
            .map(|((a, b), fo, pf, xr, bt)| {
                let mut acc = StepStats::empty();
                let base = start[a] as usize;
                let flush = |bt: &mut Batch, fo: &mut [Slot], pf: &mut [Vec3], xr: &mut [Vec3], acc: &mut StepStats| {
                    {
                        let xr = &*xr;
                        bt.evaluate::<F, R, E>(k, first, nbr, radius, |j| (vel_all[j], omega_all[j]), |p| xr[p - base]);
                    }
                    for q in 0..bt.m {
                        let p = bt.pair[q];
                        let o = bt.lanes.out(q);
                        let at = p as usize - base;
                        fo[at].o = o;
                        pf[at] = o.force;
                        if F {
                            xr[at] = bt.lanes.spring(q);
                        }
                        bt.count(q, p, acc);
                    }
                    bt.clear();
                };
                for i in a..b {
                    let (q1, q2) = (cuts[i].0 as usize, cuts[i].1 as usize);
                    for p in q1..q2 {
                        let j = nbr[p] as usize;
                        let mut scratch = Vec3::ZERO;
                        let x = spring_at::<F>(xr, p - base, &mut scratch);
                        let t = bt.screen::<F>(k, p, (pos[i], radius[i]), (pos[j], radius[j]), x);
                        fo[p - base].touching = t;
                        if bt.full() {
                            flush(bt, fo, pf, xr, &mut acc);
                        }
                    }
                }
                flush(bt, fo, pf, xr, &mut acc);
                acc
            })
            .reduce(StepStats::empty, StepStats::merge);
    }

    // 2. each range: foreign sums, then its rows in order (Newton pairs), kick and screen
    let (vel_g, vel_b) = vel.split_at_mut(ng);
    let (omega_g, omega_b) = omega.split_at_mut(ng);
    let (vel_b, omega_b) = (&*vel_b, &*omega_b);
    let gr = ranges.iter().copied();
    let mut fs = split_at_offsets(&mut force[..ng], gr.clone()).into_iter();
    let mut ts = split_at_offsets(&mut torque[..ng], gr.clone()).into_iter();
    let mut vs = split_at_offsets(vel_g, gr.clone()).into_iter();
    let mut os = split_at_offsets(omega_g, gr.clone()).into_iter();
    let mut ds = split_at_offsets(&mut buf.diss_row[..], gr.clone()).into_iter();
    let mut bs = split_at_offsets(&mut buf.body[..], ranges.iter().map(pair_span)).into_iter();
    let mut pfs = split_at_offsets(&mut buf.pair_force[..], ranges.iter().map(pair_span)).into_iter();
    let mut xs = springs::<F>(xi, ranges.iter().map(pair_span)).into_iter();
    let foreign = &buf.foreign[..];
    let jobs: Vec<RangeJob> = ranges
        .iter()
        .zip(buf.batches.iter_mut())
        .map(|(&(a, b), batch)| RangeJob {
            a,
            b,
            f: fs.next().expect("range"),
            t: ts.next().expect("range"),
            v: vs.next().expect("range"),
            o: os.next().expect("range"),
            body: bs.next().expect("range"),
            pf: pfs.next().expect("range"),
            xi: xs.next().expect("range"),
            diss: ds.next().expect("range"),
            batch,
        })
        .collect();
    let shared = Shared { k, inp, ng, start, nbr, first, rev_start, rev_pair, pos, radius, mass, vel_b, omega_b, foreign, cuts };
    let one_range = |job: RangeJob| job.run::<F, R, E>(&shared);
    let results: Vec<(StepStats, (usize, u8))> = if jobs.len() == 1 {
        jobs.into_iter().map(one_range).collect()
    } else {
        jobs.into_par_iter().map(one_range).collect()
    };
    let mut bad = (usize::MAX, 0u8);
    for (st, b) in results {
        stats = StepStats::merge(stats, st);
        if bad.0 == usize::MAX {
            bad = b;
        }
    }

    // 3. body spheres: their grain pairs in pair order
    for jj in ng..pos.len() {
        let (mut fj, mut tj) = (Vec3::ZERO, Vec3::ZERO);
        for &p in &rev_pair[rev_start[jj] as usize..rev_start[jj + 1] as usize] {
            let sl = &buf.body[p as usize];
            if sl.touching {
                fj -= sl.o.force;
                if F {
                    tj += torque_on(&sl.o, radius[jj]);
                }
            }
        }
        force[jj] = fj;
        torque[jj] = tj;
    }
    let dissipated = if E { buf.diss_row.iter().sum() } else { 0.0 };
    PassOutcome { stats, bad, dissipated }
}
