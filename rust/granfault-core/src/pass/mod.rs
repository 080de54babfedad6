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
//! ones gathered into two sets of structure-of-arrays lanes ([`Lanes`]; with AVX2 by the
//! loops of [`crate::simd`]) and each set evaluated by the law's lane form
//! ([`Law::lanes`]) with its contact constants (the velocities it reads are those before any
//! kick: a row only pairs with higher grains); then the block's rows are walked in order to
//! add the results — local pairs, foreign pairs (from their buffer), grain–body pairs — and
//! the few sliding lanes are redone by the scalar law. A row too long for the lanes is a
//! block of its own, evaluated pair by pair. The evaluation order changes no sum.
//!
//! Drift. When nothing reads the state before the next step, each range ends by giving its
//! grains their final half kick, the guard's screen, and the next step's first half kick and
//! drift ([`crate::kick_drift`]) into a second position buffer (the other ranges may still read the
//! current positions), swapped in after the pass: one parallel section per step fewer, the
//! same bits.

//!
//! Files: [`plan`] (the ranges, cuts and blocks), [`pairs`] (what the jobs read, the screens,
//! gathers and the law per pair or per lane), [`foreign`] (step 1), [`walk`] (step 2, the row
//! walk), [`stats`] (the counts of a pass); this file holds the buffers and runs the steps.

mod foreign;
mod pairs;
pub(crate) mod plan;
pub(crate) mod stats;
mod walk;

use std::marker::PhantomData;

use crate::contact::lanes::Lanes;
use crate::contact::{ContactConsts, Law, PairOut};
use crate::kick_drift::{Bad, DriftConsts, NO_BAD};
use crate::math::Vec3;
use crate::neighbor::NeighborList;
use crate::parallel::{pieces_if, split_at_offsets, Exec};
use crate::simd::{self, Isa};
use crate::state::State;
use foreign::{ForeignJob, ForeignRun};
use pairs::{add_to, Shared};
pub use stats::StepStats;
use walk::{RangeJob, RangeRun};

/// One evaluated pair, kept for a later consumer (foreign and grain–body pairs).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Slot {
    pub o: PairOut,
    pub touching: bool,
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

/// m_eff of grain–grain pairs, and of a grain with each body sphere (index j − n_grains), when
/// all grains weigh the same.
pub(crate) type UniformMasses = (f64, Vec<f64>);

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
    /// Per body sphere (index j − n_grains) when some body has its own class (else `gb`).
    pub body_k: Option<&'a [ContactConsts]>,
    /// m_eff of grain–grain pairs and per body sphere, when all grains weigh the same.
    pub uniform: Option<&'a UniformMasses>,
    /// 1/m entering m_eff (grains 1/m, movable bodies 1/M, immobile bodies 0).
    pub inv_m: &'a [f64],
    /// 1/(2 R) per sphere (overlaps in diameters of the smaller sphere).
    pub inv_diam: &'a [f64],
    /// R when every sphere has it (the screens then need not read the radii).
    pub radius: Option<f64>,
}

impl PairConsts<'_> {
    /// The constants of the grain–body pairs with body sphere `j`.
    #[inline(always)]
    pub(crate) fn body_consts(&self, j: usize) -> &ContactConsts {
        match self.body_k {
            Some(k) => &k[j - self.n_grains],
            None => &self.gb,
        }
    }

    /// m_eff of the pair (i, j) (`BODY`: j is a body sphere): from the tables when all grains
    /// weigh the same, else 1/(1/m_i + 1/m_j) (the tables' expression: the same bits).
    #[inline(always)]
    pub(crate) fn meff<const BODY: bool>(&self, i: usize, j: usize) -> f64 {
        match self.uniform {
            Some((gg, gb)) => {
                if BODY {
                    gb[j - self.n_grains]
                } else {
                    *gg
                }
            }
            None => 1.0 / (self.inv_m[i] + self.inv_m[j]),
        }
    }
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
    /// The grains' viscous damping rate η (`Config::damping`).
    pub damping: f64,
    /// The instruction set the pass is compiled for (the engine's; the CPU has it).
    pub isa: Isa,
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

/// Run the pass: forces and torques of all spheres (grains kicked and screened with
/// `kick`), tangential springs advanced by one step.
// ~155 formatted lines: step 2 hands each range its disjoint pieces of the state (one line per
// piece); steps 1 and 3 and the buffers' upkeep are functions of their own.
pub(crate) fn force_pass<L: Law, const F: bool, const R: bool, const E: bool>(
    inp: &PassInput,
    s: &mut State,
    nl: &mut NeighborList,
    buf: &mut ForceBuffers,
    exec: Exec,
) -> PassOutcome {
    let ng = s.n_grains;
    let npairs = nl.nbr.len();
    let NeighborList {
        start,
        nbr,
        first,
        rev_start,
        rev_pair,
        xi,
        ..
    } = nl;
    let State {
        pos,
        image,
        radius,
        mass,
        vel,
        omega,
        force,
        torque,
        bodies: body_list,
        ..
    } = s;
    let drifts = inp.drift.is_some();
    if drifts {
        buf.next_pos.resize(pos.len(), Vec3::ZERO);
    }
    // the pass reads and writes every buffer at these sizes (they change at list builds only)
    buf.size_for(ng, npairs);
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
        fill: if simd::fits(pos.len(), npairs) {
            inp.isa
        } else {
            Isa::Base
        },
        law: PhantomData::<fn() -> L>,
    };
    let ranges = &buf.ranges;
    let span = |&(a, b): &(usize, usize)| (sh.start[a] as usize, sh.start[b] as usize);

    // 1. foreign pairs (several ranges only), into their buffer
    let stats = if ranges.len() > 1 {
        let pieces = (
            &mut buf.foreign[..],
            &mut buf.pair_force[..],
            &mut xi[..],
            &mut buf.lanes[..],
        );
        foreign_section::<L, F, R, E>(&sh, &buf.foreign_rows, pieces, (&vel[..], &omega[..]), exec)
    } else {
        StepStats::empty()
    };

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
        |job| {
            simd::dispatch(
                sh.inp.isa,
                RangeRun::<L, F, R, E> {
                    job,
                    sh: &sh,
                    foreign,
                    bodies,
                },
            )
        },
        (stats, NO_BAD, 0, 0.0f64),
        |(stats, bad, k, d2), (st, b, secs, d2_range)| {
            seconds[k] += secs;
            (
                StepStats::merge(stats, st),
                if bad.0 == usize::MAX { b } else { bad },
                k + 1,
                d2.max(d2_range),
            )
        },
    );
    if drifts {
        swap_in_drifted(body_list, pos, &mut buf.next_pos);
    }

    // 3. body spheres: their touching grain pairs in pair order (the ranges' lists in turn)
    force[ng..].fill(Vec3::ZERO);
    torque[ng..].fill(Vec3::ZERO);
    for (jj, o) in buf.body.iter().flatten() {
        let jj = *jj as usize;
        add_to::<F>(&mut force[jj], &mut torque[jj], o, radius[jj], true);
    }
    let dissipated = if E { buf.diss_row.iter().sum() } else { 0.0 };
    PassOutcome {
        stats,
        bad,
        dissipated,
        drift_disp2,
    }
}

/// Step 1 of the pass: the foreign pairs of each share of `shares` (rows), into their slots,
/// each share with its piece of the slots, pair forces (`pf` empty: not kept), springs and its
/// lanes; returns the shares' statistics.
#[allow(clippy::type_complexity)] // the buffers' pieces, grouped
fn foreign_section<L: Law, const F: bool, const R: bool, const E: bool>(
    sh: &Shared<L>,
    shares: &[(usize, usize)],
    (slots, pf, xi, lanes): (&mut [Slot], &mut [Vec3], &mut [Vec3], &mut [Box<Lanes>]),
    (vel, omega): (&[Vec3], &[Vec3]),
    exec: Exec,
) -> StepStats {
    let at = sh.foreign_at;
    let span = |&(a, b): &(usize, usize)| (sh.start[a] as usize, sh.start[b] as usize);
    let mut slots = split_at_offsets(
        slots,
        shares
            .iter()
            .map(|&(a, b)| (at[a] as usize, at[b] as usize)),
    );
    let keep = sh.inp.drift.is_none();
    let mut pfs = pieces_if(keep, pf, shares.iter().map(span));
    let mut xs = pieces_if(F, xi, shares.iter().map(span));
    let mut ls = lanes.iter_mut().map(|l| &mut **l);
    let jobs = shares.iter().map(|&(a, b)| ForeignJob {
        a,
        b,
        slots: slots.next().expect("range"),
        pf: pfs.next().expect("range"),
        xi: xs.next().expect("range"),
        lanes: ls.next().expect("range"),
    });
    let run = |job| {
        simd::dispatch(
            sh.inp.isa,
            ForeignRun::<L, F, R, E> {
                job,
                sh,
                vel,
                omega,
            },
        )
    };
    exec.fold(jobs, run, StepStats::empty(), StepStats::merge)
}

/// The drifted positions `next` become the positions `pos`. Immobile bodies' spheres must be
/// there too (stored only where they differ: after the first steps they never do, and their
/// lines stay clean in every core's cache); moving bodies' spheres need not, since the next
/// step places them before anything reads them (a drifting pass is never the last before the
/// state is read).
fn swap_in_drifted(bodies: &[crate::body::Body], pos: &mut Vec<Vec3>, next: &mut Vec<Vec3>) {
    for b in bodies.iter().filter(|b| b.immobile()) {
        let r = b.first..b.first + b.count();
        if !simd::same_bits(&next[r.clone()], &pos[r.clone()]) {
            next[r.clone()].copy_from_slice(&pos[r]);
        }
    }
    std::mem::swap(pos, next);
}

impl ForceBuffers {
    /// The buffers at the sizes of a pass over `ng` grains and `npairs` listed pairs with the
    /// current plan: slots for the foreign pairs, a grain–body list per range, pair forces,
    /// dissipation per row, lanes for the jobs of either section (the foreign shares, then the
    /// ranges) and grain–body lanes per range.
    fn size_for(&mut self, ng: usize, npairs: usize) {
        self.foreign.resize(
            self.foreign_at.last().map_or(0, |&n| n as usize),
            Slot::default(),
        );
        self.body.resize_with(self.ranges.len(), Vec::new);
        self.pair_force.resize(npairs, Vec3::ZERO);
        self.diss_row.resize(ng, 0.0);
        let jobs_max = self.ranges.len().max(self.foreign_rows.len());
        if self.lanes.len() < jobs_max {
            self.lanes.resize_with(jobs_max, Lanes::new);
        }
        if self.body_lanes.len() < self.ranges.len() {
            self.body_lanes.resize_with(self.ranges.len(), Lanes::new);
        }
    }
}
