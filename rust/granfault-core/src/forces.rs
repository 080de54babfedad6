//! The force pass: every listed pair's contact force, summed onto its two spheres in one fixed
//! order, with the grains' final half kick and the guard's screen fused in.
//!
//! Order. A sphere's force is the sum of its touching pairs' contributions in ascending pair id
//! (the half list's rows in sphere order): first the pairs where it is the second member (rows
//! of lower spheres), then its own row, then gravity. One thread gets that order for free by
//! walking the rows and adding each pair to both spheres at once (Newton's third law, no
//! per-pair buffer). With T threads the grain rows are cut into T ranges of about equal cost
//! (pairs weighted by a learnt cost per row). A pair whose second member lies in a later range ("foreign") is evaluated first, in
//! a parallel section of its own, into a buffer; each range then starts its spheres' sums with
//! their foreign contributions (all of lower pair id than any of the range's own pairs) and
//! walks its rows like the single thread. The sums, and so the trajectory, are bitwise the
//! same for every T. A grain's sum is complete once its row is done (later rows only hold
//! higher spheres), so it can be kicked right there; when the pass drifts, the drift at the
//! end of the range kicks and screens its grains instead, four at a time (see Drift below).
//!
//! Pairs with a body sphere go to a list per range (the touching ones, in pair order):
//! body-sphere forces are only needed for the body totals, summed afterwards in that order.
//! Only touching pairs enter the sums, so the list's skin (which pairs are candidates) does
//! not change a bit either.
//!
//! Evaluation. A range takes its rows in blocks of at most [`CAP`] listed pairs: the listed
//! pairs of a block are screened without branches, the touching grain–grain and grain–body
//! ones gathered into two sets of structure-of-arrays lanes ([`crate::lanes`]; with AVX-512 or
//! AVX2 by the loops of [`crate::wide`] or [`crate::wide4`]) and each set evaluated by one
//! vectorised loop with its contact constants (the velocities it reads are those before any
//! kick: a row only pairs with higher grains); then the block's rows are walked in order to
//! add the results — local pairs, foreign pairs (from their buffer), grain–body pairs — and
//! the few sliding lanes are redone by the scalar law. A row too long for the lanes is a
//! block of its own, evaluated pair by pair. The evaluation order changes no sum.
//!
//! Drift. When nothing reads the state before the next step, each range ends by giving its
//! grains their final half kick, the guard's screen, and the next step's first half kick and
//! drift ([`crate::drift`]) into a second position buffer (the other ranges may still read the
//! current positions), swapped in after the pass: one parallel section per step fewer, the
//! same bits.

use crate::contact::{hooke_silbert, ContactConsts, PairGeom, PairOut};
pub(crate) use crate::drift::{Bad, NO_BAD};
use crate::drift::{bad_kind, DriftConsts, DriftJob};
use crate::engine::StepStats;
use crate::math::{min_image, Vec3};
use crate::neighbor::NeighborList;
use crate::state::State;
use crate::isa::{isa_versions, Isa};
use crate::lanes::{law_lanes_isa, Lanes, CAP, LANES};
use crate::team::Team;
use crate::{wide, wide4};

/// One evaluated pair, kept for a later consumer (foreign and grain–body pairs).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Slot {
    pub o: PairOut,
    pub touching: bool,
}

/// Mark slots not touching before a screen fills the touching ones (the rest of a slot is
/// read only where it touches).
#[inline(always)]
fn untouch(slots: &mut [Slot]) {
    for s in slots {
        s.touching = false;
    }
}

/// Buffers of the pass (workspace, resized in place, never saved).
#[derive(Debug, Default)]
pub(crate) struct ForceBuffers {
    /// Grain row ranges [a, b), one per thread (set at each list build and thread change).
    pub ranges: Vec<(usize, usize)>,
    /// Rows of the step-1 shares (foreign pairs spread evenly over the threads; from the first
    /// row with a foreign pair to the last).
    pub foreign_rows: Vec<(usize, usize)>,
    /// Per range, the rows where its blocks start (see [`blocks`]; set with the ranges).
    pub blocks: Vec<Vec<u32>>,
    /// Per range, the end of its first spheres that are second members of foreign pairs (see
    /// [`foreign_ends`]; set with the ranges).
    pub foreign_to: Vec<usize>,
    /// Per grain row: the first pair whose second member is foreign (in a later range), and the
    /// first with a body sphere (rows are sorted, so local | foreign | body).
    pub cuts: Vec<(u32, u32)>,
    /// Per grain row, where its foreign pairs start among all foreign pairs (length n + 1; set
    /// with the cuts): the foreign pair p of row i is slot `foreign_at[i] + p − cuts[i].0`.
    pub foreign_at: Vec<u32>,
    /// The foreign pairs' results, compactly (several ranges only).
    pub foreign: Vec<Slot>,
    /// Per range: its touching grain–body pairs in pair order, (body sphere, output); the
    /// body spheres' sums read them in that order, which is each body sphere's pair order.
    pub body: Vec<Vec<(u32, PairOut)>>,
    /// Energy dissipated per grain row (energy books only), summed in row order.
    pub diss_row: Vec<f64>,
    /// Force on i of every touching pair at the last evaluation, by pair id (what
    /// `Engine::contacts` reports; entries of pairs not touching are stale). Written only by a
    /// pass that does not drift: one that does is never the last before the state is read.
    pub pair_force: Vec<Vec3>,
    /// Lanes, one per job of the sections, and the grain–body lanes of each range (scratch).
    pub lanes: Vec<Box<Lanes>>,
    pub body_lanes: Vec<Box<Lanes>>,
    /// Wall seconds of each range in step 2, summed since the last plan.
    pub range_seconds: Vec<f64>,
    /// Relative cost of each grain row, learnt from those times (see `Engine::partition`).
    pub row_cost: Vec<f64>,
    /// The drifted positions when the pass drifts (swapped with the state's after it).
    pub next_pos: Vec<Vec3>,
}

/// (m_eff, dashpot) of grain–grain pairs, and of a grain with each body sphere (index
/// j − n_grains), when all grains weigh the same.
pub(crate) type UniformMasses = ((f64, f64), Vec<(f64, f64)>);

/// Row ranges, row cuts and step-1 shares of the pass (see [`plan`]).
pub(crate) type Plan = (Vec<(usize, usize)>, Vec<(u32, u32)>, Vec<(usize, usize)>);

/// Constants of the pair kernel.
pub(crate) struct PairConsts<'a> {
    pub lx: f64,
    pub ly: f64,
    pub dt: f64,
    pub n_grains: usize,
    pub gg: ContactConsts,
    pub gb: ContactConsts,
    /// (m_eff, dashpot) of grain–grain pairs and per body sphere, when all grains weigh the same.
    pub uniform: Option<&'a UniformMasses>,
    /// 1/m entering m_eff (grains 1/m, movable bodies 1/M, immobile bodies 0).
    pub inv_m: &'a [f64],
    /// 1/(2 R) per sphere (overlaps in diameters of the smaller sphere).
    pub inv_diam: &'a [f64],
    /// R when every sphere has it (the screens then need not read the radii).
    pub radius: Option<f64>,
}

/// What the pass needs besides the state and the list.
pub(crate) struct PassInput<'a> {
    pub k: PairConsts<'a>,
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    /// `Some(dt/2)`: also give the grains their final half kick and screen them.
    pub kick: Option<f64>,
    /// With `kick`: then also the next step's first half kick and drift.
    pub drift: Option<DriftConsts<'a>>,
    pub z_bounds: (f64, f64),
    pub gravity: Vec3,
}

/// Results of the pass.
pub(crate) struct PassOutcome {
    pub stats: StepStats,
    /// First grain found non-finite (kind 0) or out of bounds (kind 1), and its height then
    /// (the state may already hold the next step's); usize::MAX if none.
    pub bad: Bad,
    /// Energy dissipated by the pairs this step (energy books only).
    pub dissipated: f64,
    /// With `drift`: the grains' largest squared displacement since the last list build.
    pub drift_disp2: f64,
}

/// Cut rows 0..n into at most `parts` contiguous ranges of about equal weight, given the
/// prefix sums of the row weights (`prefix[i]` = weight of rows before i, length n + 1).
fn split_rows(prefix: &[u64], parts: usize) -> Vec<(usize, usize)> {
    let n = prefix.len() - 1;
    let total = prefix[n];
    let mut out = Vec::with_capacity(parts);
    let mut a = 0;
    for k in 1..=parts {
        let b = if k == parts {
            n
        } else {
            let target = total * k as u64 / parts as u64;
            prefix.partition_point(|&s| s < target).clamp(a, n)
        };
        if b > a {
            out.push((a, b));
            a = b;
        }
    }
    out
}

/// Pairs of row `i` its range evaluates itself in step 2 (all but the foreign ones).
pub(crate) fn own_pairs(start: &[u32], cuts: &[(u32, u32)], i: usize) -> u64 {
    (start[i + 1] - start[i] - (cuts[i].1 - cuts[i].0)) as u64
}

/// The work split of the pass for `parts` threads: (row ranges, row cuts, rows of the step-1
/// shares). Ranges balance the pairs each range evaluates itself (all but its foreign ones,
/// which step 1 spreads evenly over the threads), each weighted by its row's relative cost
/// (`row_cost`, per grain; empty: all 1).
pub(crate) fn plan(
    start: &[u32],
    nbr: &[u32],
    n_grains: usize,
    parts: usize,
    row_cost: &[f64],
) -> Plan {
    if n_grains == 0 {
        return (Vec::new(), Vec::new(), Vec::new());
    }
    let prefix = |w: &dyn Fn(usize) -> u64| -> Vec<u64> {
        let mut p = Vec::with_capacity(n_grains + 1);
        p.push(0);
        for i in 0..n_grains {
            p.push(p[i] + w(i));
        }
        p
    };
    let pairs = |i: usize| (start[i + 1] - start[i]) as u64;
    let first = split_rows(&prefix(&pairs), parts);
    let cuts0 = row_cuts(start, nbr, n_grains, &first);
    let factor = |i: usize| row_cost.get(i).map_or(1024, |c| (1024.0 * c).round() as u64);
    let own = |i: usize| own_pairs(start, &cuts0, i) * factor(i);
    let ranges = split_rows(&prefix(&own), parts);
    let cuts = row_cuts(start, nbr, n_grains, &ranges);
    let foreign = |i: usize| (cuts[i].1 - cuts[i].0) as u64;
    if ranges.len() < 2 {
        return (ranges, cuts, Vec::new());
    }
    // the shares leave out the rows before the first foreign pair and after the last (only rows
    // near a cut have any: walking the others cost as much as the foreign pairs themselves)
    let lo = (0..n_grains).find(|&i| foreign(i) > 0).unwrap_or(n_grains);
    let hi = (lo..n_grains).rfind(|&i| foreign(i) > 0).map_or(lo, |i| i + 1);
    let shares = split_rows(&prefix(&foreign), parts).into_iter().map(|(a, b)| (a.max(lo), b.min(hi))).filter(|(a, b)| a < b).collect();
    (ranges, cuts, shares)
}

impl Clone for ForceBuffers {
    /// The plan and the last pair forces (what `Engine::contacts` reports); the scratch of the
    /// pass and the timings start empty in the copy (the scratch is refilled before it is read,
    /// every step).
    fn clone(&self) -> Self {
        ForceBuffers {
            ranges: self.ranges.clone(),
            blocks: self.blocks.clone(),
            foreign_to: self.foreign_to.clone(),
            foreign_rows: self.foreign_rows.clone(),
            cuts: self.cuts.clone(),
            foreign_at: self.foreign_at.clone(),
            row_cost: self.row_cost.clone(),
            pair_force: self.pair_force.clone(),
            ..Default::default()
        }
    }
}

/// Row cuts (first foreign pair, first body pair) for `ranges`; see [`ForceBuffers::cuts`].
fn row_cuts(start: &[u32], nbr: &[u32], n_grains: usize, ranges: &[(usize, usize)]) -> Vec<(u32, u32)> {
    let cut = |a: usize, b: usize, limit: usize| a + nbr[a..b].partition_point(|&j| (j as usize) < limit);
    let mut cuts = Vec::with_capacity(n_grains);
    for &(a, b) in ranges {
        for i in a..b {
            let (lo, hi) = (start[i] as usize, start[i + 1] as usize);
            cuts.push((cut(lo, hi, b) as u32, cut(lo, hi, n_grains) as u32));
        }
    }
    cuts
}

/// [`ForceBuffers::foreign_at`] for row `cuts`: the prefix sums of the rows' foreign pairs.
pub(crate) fn foreign_offsets(cuts: &[(u32, u32)]) -> Vec<u32> {
    let mut at = Vec::with_capacity(cuts.len() + 1);
    at.push(0);
    for (k, &(q1, q2)) in cuts.iter().enumerate() {
        at.push(at[k] + (q2 - q1));
    }
    at
}

/// Per range of `ranges`, one past its last sphere that is the second member of a foreign pair
/// (whose first member lies in an earlier range; `a` if none): only the spheres before it start
/// their sums with foreign contributions. Pairs of row i from `cuts[i].0` to `cuts[i].1` are
/// the foreign ones.
pub(crate) fn foreign_ends(nbr: &[u32], cuts: &[(u32, u32)], ranges: &[(usize, usize)]) -> Vec<usize> {
    let mut end: Vec<usize> = ranges.iter().map(|r| r.0).collect();
    for &(q1, q2) in cuts {
        for &j in &nbr[q1 as usize..q2 as usize] {
            let k = ranges.partition_point(|r| r.1 <= j as usize);
            end[k] = end[k].max(j as usize + 1);
        }
    }
    end
}

/// The rows where the blocks of range `a..b` start: whole rows while their listed pairs (all
/// kinds) add up to at most [`CAP`]; a row with more is a block of its own (evaluated pair by
/// pair). Fixed between list builds, so planned with the ranges, not found every step.
pub(crate) fn blocks(start: &[u32], (a, b): (usize, usize)) -> Vec<u32> {
    let mut out = Vec::new();
    let mut r = a;
    while r < b {
        out.push(r as u32);
        let mut next = r;
        while next < b && (start[next + 1] - start[r]) as usize <= CAP {
            next += 1;
        }
        r = next.max(r + 1);
    }
    out
}

/// Where the parallel sections run: here, or one share per thread of a team.
#[derive(Clone, Copy)]
pub(crate) enum Exec<'a> {
    Serial,
    Team(&'a Team<'a>),
}

impl Exec<'_> {
    /// How many threads run the jobs.
    pub(crate) fn threads(&self) -> usize {
        match self {
            Exec::Team(t) => t.threads(),
            Exec::Serial => 1,
        }
    }

    /// `f` over the jobs, its results folded into `init` by `add` in job order (so the result
    /// does not depend on which thread ran what).
    pub(crate) fn fold<J: Send, R: Send, A>(
        self,
        jobs: impl ExactSizeIterator<Item = J>,
        f: impl Fn(J) -> R + Sync,
        init: A,
        add: impl FnMut(A, R) -> A,
    ) -> A {
        match self {
            Exec::Team(t) => t.fold(jobs, f, init, add),
            Exec::Serial => jobs.map(f).fold(init, add),
        }
    }
}

/// Torque contribution of a pair on a sphere of radius `r`: its lever arm is r − δ/2.
#[inline(always)]
fn torque_on(o: &PairOut, r: f64) -> Vec3 {
    o.torque_arm * (r - o.half_delta)
}

/// Accumulated sum of one sphere (force, torque) from a pair contribution with sign ±1 on F.
#[inline(always)]
fn add_to<const F: bool>(f: &mut Vec3, t: &mut Vec3, o: &PairOut, r: f64, newton: bool) {
    if newton {
        *f -= o.force;
    } else {
        *f += o.force;
    }
    if F {
        *t += torque_on(o, r);
    }
}

/// The pieces [a, b) of `v` for ascending, non-overlapping `cuts`, as disjoint mutable slices.
pub(crate) fn split_at_offsets<T, I: Iterator<Item = (usize, usize)>>(v: &mut [T], cuts: I) -> Pieces<'_, T, I> {
    Pieces { rest: v, pos: 0, cuts, used: true }
}

/// The pieces of `v` for `cuts` when `used`, else as many empty pieces (the spring list of a
/// frictionless system, the drift buffer of a pass that does not drift, the pair forces of
/// one that does).
fn pieces_if<I: Iterator<Item = (usize, usize)>>(used: bool, v: &mut [Vec3], cuts: I) -> Pieces<'_, Vec3, I> {
    Pieces { rest: v, pos: 0, cuts, used }
}

/// The disjoint pieces `v[a..b]` for cuts (a, b) in increasing order, one at a time (no
/// list is allocated: the step allocates nothing between list builds).
pub(crate) struct Pieces<'a, T, I> {
    rest: &'a mut [T],
    /// Index in `v` of `rest[0]`.
    pos: usize,
    cuts: I,
    used: bool,
}

impl<'a, T, I: Iterator<Item = (usize, usize)>> Iterator for Pieces<'a, T, I> {
    type Item = &'a mut [T];

    fn next(&mut self) -> Option<&'a mut [T]> {
        let (a, b) = self.cuts.next()?;
        if !self.used {
            return Some(Default::default());
        }
        let rest = std::mem::take(&mut self.rest);
        let (_, rest) = rest.split_at_mut(a - self.pos);
        let (piece, rest) = rest.split_at_mut(b - a);
        self.rest = rest;
        self.pos = b;
        Some(piece)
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
fn keep_force(pf: &mut [Vec3], at: usize, force: Vec3) {
    if let Some(x) = pf.get_mut(at) {
        *x = force;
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

/// What every range reads.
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
    cuts: &'s [(u32, u32)],
    foreign_at: &'s [u32],
    /// The loops that fill the lanes: AVX-512 ([`crate::wide`]), AVX2 ([`crate::wide4`]), or
    /// `Base`, the scalar ones here.
    fill: Isa,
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
        Touching { n: 0, p: [0; BATCH], d: [Vec3::ZERO; BATCH], r2: [0.0; BATCH] }
    }

    /// (pair id, separation, r²) of the touching pairs found by the last screen.
    #[inline(always)]
    fn iter(&self) -> impl Iterator<Item = (usize, Vec3, f64)> + '_ {
        (0..self.n).map(|k| (self.p[k] as usize, self.d[k], self.r2[k]))
    }
}

impl Shared<'_> {
    /// The slot of foreign pair `p` of row `i` (see [`ForceBuffers::foreign_at`]).
    #[inline(always)]
    fn foreign_slot(&self, i: usize, p: usize) -> usize {
        self.foreign_at[i] as usize + p - self.cuts[i].0 as usize
    }

    /// Screen the listed pairs `lo..hi` (at most [`BATCH`]) of the sphere at `pi` with radius
    /// `ri`: the touching ones into `out`, the springs of the others cleared (`xi` holds the
    /// springs of pairs `base..`). Without branches: about half the listed pairs touch, in no
    /// predictable pattern, so a branch per pair would mispredict often.
    #[inline(always)]
    fn screen<const F: bool>(&self, lo: usize, hi: usize, (pi, ri): (Vec3, f64), xi: &mut [Vec3], base: usize, out: &mut Touching) {
        let k = self.k;
        let mut n = 0;
        for p in lo..hi {
            let j = self.nbr[p] as usize;
            let pj = self.pos[j];
            let d = Vec3::new(min_image(pi.x - pj.x, k.lx), min_image(pi.y - pj.y, k.ly), pi.z - pj.z);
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
    fn row_by_pairs<const F: bool, const R: bool, const E: bool, const BODY: bool>(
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
    fn screen_lanes<const F: bool>(&self, i: usize, lo: usize, hi: usize, xi: &mut [Vec3], base: usize, out: &mut Lanes) {
        let k = self.k;
        let (pi, ri) = (self.pos[i], self.radius[i]);
        let mut n = out.n;
        for p in lo..hi {
            let j = self.nbr[p] as usize;
            let pj = self.pos[j];
            let d = Vec3::new(min_image(pi.x - pj.x, k.lx), min_image(pi.y - pj.y, k.ly), pi.z - pj.z);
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
        let spin = if R { oi * (ri - h) + oj * (rj - h) } else { Vec3::ZERO };
        let c = if BODY { &k.gb } else { &k.gg };
        let (meff, dashpot) = match k.uniform {
            Some((gg, gb)) => {
                if BODY {
                    gb[j - k.n_grains]
                } else {
                    *gg
                }
            }
            None => {
                let meff = 1.0 / (k.inv_m[i] + k.inv_m[j]);
                (meff, c.damp * (c.kn * meff).sqrt())
            }
        };
        let geom = PairGeom { n, delta, vr: vi - vj, spin, meff, dashpot };
        let (o, sliding) = hooke_silbert::<F, E>(c, &geom, xi, k.dt);
        acc.sliding += sliding as u64;
        // δ / min(d_i, d_j) as a product (1/(2R) per sphere, precomputed)
        acc.offer_overlap(delta * k.inv_diam[i].max(k.inv_diam[j]), p as u32);
        o
    }
}

/// Lane `k`'s pair output, its spring stored (`xi` from pair `base`) and counted in `acc`; a
/// sliding lane the lanes left uncapped is evaluated again by the scalar law (`(i, v_i, ω_i)`,
/// `(j, v_j, ω_j)`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lane_out<const F: bool, const R: bool, const E: bool, const BODY: bool>(
    sh: &Shared,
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
        let tp = (p, Vec3::new(lanes.dx[k], lanes.dy[k], lanes.dz[k]), lanes.r2[k]);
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
fn block_stats(l: &Lanes, acc: &mut StepStats) {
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
    let best = m4.into_iter().chain(rest.iter().copied()).fold(f64::NEG_INFINITY, |m, x| if x > m { x } else { m });
    if let Some(q) = ov.iter().position(|&x| x == best).filter(|_| best > f64::NEG_INFINITY) {
        acc.offer_overlap(best, l.p[q]);
    }
    if l.capped {
        acc.sliding += l.n_sliding() as u64;
    }
}

/// Whether the next block's lanes apply the Coulomb cap themselves: when more than one in
/// eight of the last block's lanes slid (below that, redoing them is cheaper).
#[inline(always)]
fn cap_in_lanes(l: &Lanes) -> bool {
    8 * l.n_sliding() > l.n
}

/// The lanes' remaining inputs (the screens filled the radii): velocities v_i − v_j, spins,
/// springs (`xi` from pair `base`; none without friction), effective masses. The first
/// members' velocities and spins are in `(v, o)` from sphere `a`, the second members' in
/// `(v2, o2)` from sphere `a2` (the same arrays for grain–grain lanes, the body spheres' for
/// `BODY` lanes).
#[inline(always)]
#[allow(clippy::type_complexity)]
fn gather<const F: bool, const R: bool, const BODY: bool>(
    sh: &Shared,
    l: &mut Lanes,
    (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]),
    (v2, o2, a2): (&[Vec3], &[Vec3], usize),
    a: usize,
    base: usize,
) {
    let k = sh.k;
    let c = if BODY { &k.gb } else { &k.gg };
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
        // as `Shared::law`
        (l.meff[q], l.dashpot[q]) = match k.uniform {
            Some((gg, gb)) => {
                if BODY {
                    gb[j - k.n_grains]
                } else {
                    *gg
                }
            }
            None => {
                let meff = 1.0 / (k.inv_m[i] + k.inv_m[j]);
                (meff, c.damp * (c.kn * meff).sqrt())
            }
        };
    }
}

/// Append to the lanes the touching pairs of the listed pairs `p0..p1` (whole rows `r0..r1`)
/// whose second member is below `limit`, and with `body` the touching grain–body pairs to
/// those lanes; clear the springs (`xi` from pair `base`) of the span's pairs that do not
/// touch. Each needs room for `p1 − p0` rounded up to 4 more.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn screen_span<const F: bool>(
    sh: &Shared,
    l: &mut Lanes,
    mut body: Option<&mut Lanes>,
    (r0, r1): (usize, usize),
    (p0, p1): (usize, usize),
    limit: usize,
    xi: &mut [Vec3],
    base: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if sh.fill != Isa::Base {
        let k = sh.k;
        let span = wide::SpanInput { nbr: sh.nbr, first: sh.first, pos: sh.pos, radius: sh.radius, uniform_radius: k.radius, lx: k.lx, ly: k.ly };
        // SAFETY: `fill` names an instruction set only when the CPU has it and the indices
        // fit; the room is the caller's, and every index comes from the list
        unsafe {
            if sh.fill == Isa::Avx2 {
                let body = body.map(|b| (sh.ng as u32, b));
                match k.radius {
                    Some(_) => wide4::screen_span::<F, true>(&span, (p0, p1), limit as u32, body, xi, base, l),
                    None => wide4::screen_span::<F, false>(&span, (p0, p1), limit as u32, body, xi, base, l),
                }
                return;
            }
            // AVX-512: the grain–body lanes are filled by the scalar screen below
            wide::screen_span::<F>(&span, (p0, p1), limit as u32, xi, base, l);
        }
    }
    for i in r0..r1 {
        // the pairs of the span in row i, up to the first whose second member is not below `limit`
        let (lo, hi) = ((sh.start[i] as usize).max(p0), (sh.start[i + 1] as usize).min(p1));
        if sh.fill == Isa::Base {
            let end = lo + sh.nbr[lo..hi].partition_point(|&j| (j as usize) < limit);
            sh.screen_lanes::<F>(i, lo, end, xi, base, l);
        }
        if let Some(bl) = body.as_deref_mut() {
            sh.screen_lanes::<F>(i, sh.cuts[i].1 as usize, hi, xi, base, bl);
        }
    }
}

/// The lanes' remaining inputs (see [`gather`]), by the loops of [`Shared::fill`].
#[inline(always)]
fn gather_lanes<const F: bool, const R: bool>(sh: &Shared, l: &mut Lanes, (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]), a: usize, base: usize) {
    #[cfg(target_arch = "x86_64")]
    if sh.fill != Isa::Base {
        let k = sh.k;
        let (uniform, masses) = (k.uniform.map(|u| u.0), (k.inv_m, k.gg.damp, k.gg.kn));
        // SAFETY: as in `screen_span`; the lanes' indices come from the list
        unsafe {
            if sh.fill == Isa::Avx512 {
                wide::gather::<F, R>(l, (v, o, xi), a, base, uniform, masses);
            } else {
                wide4::gather::<F, R>(l, (v, o, xi), a, base, uniform, masses);
            }
        }
        return;
    }
    gather::<F, R, false>(sh, l, (v, o, xi), (v, o, a), a, base);
}

/// Step 1 share: the foreign pairs (second member in a later range) of rows a..b, into the
/// buffer.
struct ForeignJob<'s> {
    a: usize,
    b: usize,
    slots: &'s mut [Slot],
    pf: &'s mut [Vec3],
    xi: &'s mut [Vec3],
    lanes: &'s mut Lanes,
}

impl ForeignJob<'_> {
    isa_versions!(<F, R, E> StepStats; sh: &Shared, vel: &[Vec3], omega: &[Vec3]);

    #[inline(always)]
    fn run_body<const F: bool, const R: bool, const E: bool>(self, sh: &Shared, vel: &[Vec3], omega: &[Vec3]) -> StepStats {
        let mut acc = StepStats::empty();
        // `base`: the share's first pair (springs, pair forces); `fbase`: its first foreign slot
        let (base, fbase) = (sh.start[self.a] as usize, sh.foreign_at[self.a] as usize);
        let slot = |i: usize, p: usize| sh.foreign_slot(i, p) - fbase;
        let ForeignJob { a, b, slots, pf, xi, lanes } = self;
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
                let take = |p: usize, _: usize, c: &PairOut| slots[slot(i, p)] = Slot { o: *c, touching: true };
                acc.contacts_gg += sh.row_by_pairs::<F, R, E, false>(i, (q1, q2), (vel[i], omega[i]), (&mut *xi, &mut *pf, base), &mut acc, |j| (vel[j], omega[j]), take);
                continue;
            }
            acc.contacts_gg += lanes.n as u64;
            gather_lanes::<F, R>(sh, lanes, (vel, omega, &*xi), 0, base);
            law_lanes_isa::<F, R, E>(&sh.k.gg, lanes, sh.k.dt, cap_here);
            for k in 0..lanes.n {
                let (p, i, j) = (lanes.p[k] as usize, lanes.i[k] as usize, lanes.j[k] as usize);
                let c = lane_out::<F, R, E, false>(sh, lanes, k, (i, vel[i], omega[i]), (j, vel[j], omega[j]), xi, base, &mut acc);
                slots[slot(i, p)] = Slot { o: c, touching: true };
                keep_force(pf, p - base, c.force);
            }
        }
        acc
    }
}

/// Step 2 of one row range: its spheres' sums and its pairs' springs and slots.
struct RangeJob<'s> {
    a: usize,
    b: usize,
    /// Drifted positions and image counts of the range's grains (written when the pass drifts).
    x_next: &'s mut [Vec3],
    img: &'s mut [[i32; 2]],
    f: &'s mut [Vec3],
    t: &'s mut [Vec3],
    v: &'s mut [Vec3],
    o: &'s mut [Vec3],
    body: &'s mut Vec<(u32, PairOut)>,
    pf: &'s mut [Vec3],
    xi: &'s mut [Vec3],
    diss: &'s mut [f64],
    lanes: &'s mut Lanes,
    body_lanes: &'s mut Lanes,
    /// The rows where the range's blocks start.
    blocks: &'s [u32],
    /// The end of the range's spheres with foreign contributions (see [`foreign_ends`]).
    foreign_to: usize,
}

/// What a range returns: its statistics, its first bad grain (index, kind), its wall seconds,
/// its grains' largest squared displacement (when the pass drifts).
type RangeOutcome = (StepStats, Bad, f64, f64);

impl RangeJob<'_> {
    isa_versions!(<F, R, E> RangeOutcome; sh: &Shared, foreign: &[Slot], bodies: (&[Vec3], &[Vec3]));

    #[inline(always)]
    fn run_body<const F: bool, const R: bool, const E: bool>(
        self,
        sh: &Shared,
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
                    prefetch_partners(sh, (&*v, &*o, &*f, &*t), a, b, sh.start[next] as usize);
                }
                screen_span::<F>(sh, lanes, Some(&mut *bl), (r0, next), (p0, sh.start[next] as usize), b, xr, base);
                gather_lanes::<F, R>(sh, lanes, (&*v, &*o, &*xr), a, base);
                acc.contacts_gg += lanes.n as u64;
                law_lanes_isa::<F, R, E>(&sh.k.gg, lanes, sh.k.dt, cap_here);
                block_stats(lanes, &mut acc);
                if bl.n > 0 {
                    gather::<F, R, true>(sh, bl, (&*v, &*o, &*xr), (vel_b, omega_b, ng), a, base);
                    acc.contacts_gb += bl.n as u64;
                    law_lanes_isa::<F, R, E>(&sh.k.gb, bl, sh.k.dt, cap_body);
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
                    let c = lane_out::<F, R, E, false>(sh, lanes, q, (i, v[i - a], o[i - a]), (j, v[j - a], o[j - a]), xr, base, &mut acc);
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
                        let c = lane_out::<F, R, E, true>(sh, bl, kb, me, (j, vel_b[j - ng], omega_b[j - ng]), xr, base, &mut acc);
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
                let (d2, b) = DriftJob { base: a, x: x_next, from: Some(&sh.pos[a..b]), f: &*f, t: &*t, v, o, img }.run::<R>(dk);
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

/// Ask the caches for the second members of the `CAP` listed pairs from `from` (the next
/// block): their positions, and for the range's grains (`a..b`) velocities, spins, forces and
/// torques. In layer order a row's partners in the next layer lie about a layer's worth of
/// spheres ahead, beyond L2 for large systems; the screen and the gather would wait for them.
/// Into L2, not L1: a block's lanes (~60 KB) would evict them from L1 before the next block
/// (measured at 3.6·10⁴ grains: best 135 and 154 ns per particle-step against 143 and 183).
#[inline(always)]
fn prefetch_partners(sh: &Shared, (v, o, f, t): (&[Vec3], &[Vec3], &[Vec3], &[Vec3]), a: usize, b: usize, from: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        let to = (from + CAP).min(sh.nbr.len());
        for &j in &sh.nbr[from.min(to)..to] {
            let j = j as usize;
            // SAFETY: prefetches never fault; the pointers are in bounds
            unsafe {
                _mm_prefetch::<_MM_HINT_T1>(sh.pos.as_ptr().add(j) as *const i8);
                if j < b {
                    for x in [v, o, f, t] {
                        _mm_prefetch::<_MM_HINT_T1>(x.as_ptr().add(j - a) as *const i8);
                    }
                }
            }
        }
    }
}

/// `s[k]` without the bounds check: the caller states why `k` is in range (debug builds check).
#[inline(always)]
unsafe fn at<T: Copy>(s: &[T], k: usize) -> T {
    debug_assert!(k < s.len());
    *s.get_unchecked(k)
}

/// `&mut s[k]` without the bounds check, as [`at`].
#[inline(always)]
unsafe fn at_mut<T>(s: &mut [T], k: usize) -> &mut T {
    debug_assert!(k < s.len());
    s.get_unchecked_mut(k)
}

/// Whether two runs of vectors hold the same bits (not values: −0 and +0 compare equal).
fn same_bits(a: &[Vec3], b: &[Vec3]) -> bool {
    // SAFETY: a Vec3 is three f64 without padding, so a run of n is 3n u64
    let bits = |v: &[Vec3]| unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u64, 3 * v.len()) };
    bits(a) == bits(b)
}

/// Run the pass: forces and torques of all spheres (grains kicked and screened with
/// `kick`), tangential springs advanced by one step.
pub(crate) fn force_pass<const F: bool, const R: bool, const E: bool>(
    inp: &PassInput,
    s: &mut State,
    nl: &mut NeighborList,
    buf: &mut ForceBuffers,
    exec: Exec,
) -> PassOutcome {
    let ng = s.n_grains;
    let npairs = nl.nbr.len();
    let NeighborList { start, nbr, first, rev_start, rev_pair, xi, .. } = nl;
    let State { pos, image, radius, mass, vel, omega, force, torque, bodies: body_list, .. } = s;
    let drifts = inp.drift.is_some();
    if drifts {
        buf.next_pos.resize(pos.len(), Vec3::ZERO);
    }
    let sh = Shared {
        k: &inp.k,
        inp,
        ng,
        start,
        nbr,
        first,
        rev_start,
        rev_pair,
        pos,
        radius,
        mass,
        cuts: &buf.cuts,
        foreign_at: &buf.foreign_at,
        fill: if wide::fits(pos.len(), npairs) { crate::isa::isa() } else { Isa::Base },
    };
    buf.foreign.resize(buf.foreign_at.last().map_or(0, |&n| n as usize), Slot::default());
    buf.body.resize_with(buf.ranges.len(), Vec::new);
    buf.pair_force.resize(npairs, Vec3::ZERO);
    buf.diss_row.resize(ng, 0.0);
    let ranges = &buf.ranges;
    let span = |&(a, b): &(usize, usize)| (sh.start[a] as usize, sh.start[b] as usize);
    // lanes for the jobs of either section (the foreign shares, then the ranges)
    let jobs_max = ranges.len().max(buf.foreign_rows.len());
    if buf.lanes.len() < jobs_max {
        buf.lanes.resize_with(jobs_max, Lanes::new);
    }
    if buf.body_lanes.len() < ranges.len() {
        buf.body_lanes.resize_with(ranges.len(), Lanes::new);
    }

    // 1. foreign pairs (several ranges only), into their buffer
    let mut stats = StepStats::empty();
    if ranges.len() > 1 {
        let shares = &buf.foreign_rows;
        let at = &buf.foreign_at;
        let mut slots = split_at_offsets(&mut buf.foreign[..], shares.iter().map(|&(a, b)| (at[a] as usize, at[b] as usize)));
        let mut pfs = pieces_if(!drifts, &mut buf.pair_force, shares.iter().map(span));
        let mut xs = pieces_if(F, xi, shares.iter().map(span));
        let mut ls = buf.lanes.iter_mut().map(|l| &mut **l);
        let jobs = shares.iter().map(|&(a, b)| ForeignJob {
            a,
            b,
            slots: slots.next().expect("range"),
            pf: pfs.next().expect("range"),
            xi: xs.next().expect("range"),
            lanes: ls.next().expect("range"),
        });
        let (vel, omega) = (&vel[..], &omega[..]);
        stats = exec.fold(jobs, |job| job.run::<F, R, E>(&sh, vel, omega), stats, StepStats::merge);
    }

    // 2. each range: foreign sums, then its rows in order (Newton pairs), kick and screen
    let (vel_g, vel_b) = vel.split_at_mut(ng);
    let (omega_g, omega_b) = omega.split_at_mut(ng);
    let bodies = (&*vel_b, &*omega_b);
    let gr = ranges.iter().copied();
    let mut nexts = pieces_if(drifts, &mut buf.next_pos, gr.clone());
    let mut imgs = split_at_offsets(&mut image[..ng], gr.clone());
    let mut fs = split_at_offsets(&mut force[..ng], gr.clone());
    let mut ts = split_at_offsets(&mut torque[..ng], gr.clone());
    let mut vs = split_at_offsets(vel_g, gr.clone());
    let mut os = split_at_offsets(omega_g, gr.clone());
    let mut ds = split_at_offsets(&mut buf.diss_row[..], gr.clone());
    let mut bs = buf.body.iter_mut();
    let mut pfs = pieces_if(!drifts, &mut buf.pair_force, ranges.iter().map(span));
    let mut xs = pieces_if(F, xi, ranges.iter().map(span));
    let mut ls = buf.lanes.iter_mut().map(|l| &mut **l);
    let mut bls = buf.body_lanes.iter_mut().map(|l| &mut **l);
    let mut blks = buf.blocks.iter().map(|b| &b[..]);
    let jobs = ranges.iter().enumerate().map(|(k, &(a, b))| RangeJob {
            a,
            b,
            x_next: nexts.next().expect("range"),
            img: imgs.next().expect("range"),
            f: fs.next().expect("range"),
            t: ts.next().expect("range"),
            v: vs.next().expect("range"),
            o: os.next().expect("range"),
            body: bs.next().expect("range"),
            pf: pfs.next().expect("range"),
            xi: xs.next().expect("range"),
            diss: ds.next().expect("range"),
            lanes: ls.next().expect("range"),
            body_lanes: bls.next().expect("range"),
            blocks: blks.next().expect("range"),
            foreign_to: buf.foreign_to.get(k).copied().unwrap_or(b),
    });
    let foreign = &buf.foreign[..];
    // the ranges' wall seconds, summed until the next plan (their split changes no result)
    let seconds = &mut buf.range_seconds;
    if seconds.len() != ranges.len() {
        seconds.clear();
        seconds.resize(ranges.len(), 0.0);
    }
    let (stats, bad, _, drift_disp2) = exec.fold(
        jobs,
        |job| job.run::<F, R, E>(&sh, foreign, bodies),
        (stats, NO_BAD, 0, 0.0f64),
        |(stats, bad, k, d2), (st, b, secs, d2_range)| {
            seconds[k] += secs;
            (StepStats::merge(stats, st), if bad.0 == usize::MAX { b } else { bad }, k + 1, d2.max(d2_range))
        },
    );
    if drifts {
        // The drifted buffer becomes the positions. Immobile bodies' spheres must be there too
        // (stored only where they differ: after the first steps they never do, and their lines
        // stay clean in every core's cache); moving bodies' spheres need not, since the next
        // step places them before anything reads them (a drifting pass is never the last
        // before the state is read).
        for b in body_list.iter().filter(|b| b.immobile()) {
            let r = b.first..b.first + b.count();
            if !same_bits(&buf.next_pos[r.clone()], &pos[r.clone()]) {
                buf.next_pos[r.clone()].copy_from_slice(&pos[r]);
            }
        }
        std::mem::swap(pos, &mut buf.next_pos);
    }

    // 3. body spheres: their touching grain pairs in pair order (the ranges' lists in turn)
    force[ng..].fill(Vec3::ZERO);
    torque[ng..].fill(Vec3::ZERO);
    for (jj, o) in buf.body.iter().flatten() {
        let jj = *jj as usize;
        add_to::<F>(&mut force[jj], &mut torque[jj], o, radius[jj], true);
    }
    let dissipated = if E { buf.diss_row.iter().sum() } else { 0.0 };
    PassOutcome { stats, bad, dissipated, drift_disp2 }
}
