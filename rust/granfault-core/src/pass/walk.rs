//! Step 2 of the force pass: the row walk of one range — its spheres' foreign sums, then its
//! rows in blocks (screen, gather and the law's lane form; then the lanes' results added in
//! row order, Newton pairs to both spheres), each grain kicked and screened once its row is
//! done, or the range's kick and drift at its end (see [`super`]).

use super::pairs::{
    add_to, block_stats, cap_in_lanes, gather, gather_lanes, keep_force, lane_out, law_lanes_isa,
    screen_span, torque_on, Shared,
};
use super::stats::StepStats;
use super::Slot;
use crate::contact::lanes::{Lanes, CAP};
use crate::contact::{Law, PairOut};
use crate::kick_drift::{bad_kind, Bad, DriftJob, NO_BAD};
use crate::math::Vec3;
use crate::simd::{self, Kernel};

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
    /// The end of the range's spheres with foreign contributions (see
    /// [`super::plan::foreign_ends`]).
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
        self.job
            .run_body::<L, F, R, E>(self.sh, self.foreign, self.bodies)
    }
}

impl RangeJob<'_> {
    /// The range's walk, in stages: its spheres' foreign sums; per block of rows, the local and
    /// grain–body lanes evaluated ([`evaluate_block`]), the local lanes' shares of their second
    /// members ([`scatter_second_members`]), then the rows in order ([`walk_rows`], or
    /// [`long_row`] for a row too long for the lanes); the range's kick and drift at the end.
    // ~135 formatted lines, most of them the stages' arguments one per line; the stages are
    // functions of their own, all `#[inline(always)]` (one copy per instruction set).
    #[inline(always)]
    fn run_body<L: Law, const F: bool, const R: bool, const E: bool>(
        self,
        sh: &Shared<L>,
        foreign: &[Slot],
        bodies: (&[Vec3], &[Vec3]),
    ) -> RangeOutcome {
        let clock = std::time::Instant::now();
        let (a, b) = (self.a, self.b);
        let RangeJob {
            x_next,
            img,
            f,
            t,
            v,
            o,
            body: bo,
            pf,
            xi: xr,
            diss: dr,
            lanes,
            body_lanes: bl,
            blocks,
            foreign_to,
            ..
        } = self;
        let mut w = Walk {
            acc: StepStats::empty(),
            bad: NO_BAD,
            kick: sh.inp.kick.filter(|_| sh.inp.drift.is_none()),
        };
        let base = sh.start[a] as usize;
        bo.clear();
        foreign_sums::<L, F>(sh, foreign, (a, b), foreign_to, (&mut *f, &mut *t));
        let has_foreign = !foreign.is_empty();
        let prefetch = sh.ng >= PREFETCH_FROM;
        for (nb, &r0) in blocks.iter().enumerate() {
            let r0 = r0 as usize;
            let next = blocks.get(nb + 1).map_or(b, |&r| r as usize);
            let (p0, p1) = (sh.start[r0] as usize, sh.start[next] as usize);
            // a block of rows with at most CAP listed pairs in all; a row with more is a block of
            // its own, evaluated pair by pair
            let is_long = p1 - p0 > CAP;
            let (cap_here, cap_body) = (cap_in_lanes(lanes), cap_in_lanes(bl));
            (lanes.n, bl.n) = (0, 0);
            if !is_long {
                if prefetch {
                    simd::prefetch_partners((sh.nbr, sh.pos), (&*v, &*o, &*f, &*t), a, b, p1);
                }
                let lanes2 = (&mut *lanes, &mut *bl);
                evaluate_block::<L, F, R, E>(
                    sh,
                    lanes2,
                    ((r0, next), (p0, p1), (a, b), base),
                    (&*v, &*o, &mut *xr),
                    bodies,
                    (cap_here, cap_body),
                    &mut w.acc,
                );
            }
            // the local lanes' second members; a sliding lane left uncapped is evaluated again
            // and its results put in the lane (the first members' sums below read them)
            scatter_second_members::<L, F, R, E>(
                sh,
                lanes,
                (a, base),
                (&mut *f, &mut *t),
                (&*v, &*o),
                (&mut *xr, &mut *pf),
                &mut w.acc,
            );
            let range = RangeRows {
                a,
                f: &mut *f,
                t: &mut *t,
                v: &mut *v,
                o: &mut *o,
                diss: &mut *dr,
                xi: &mut *xr,
                pf: &mut *pf,
                body: &mut *bo,
            };
            // foreign pairs in the block's rows (a layer's worth of the range's last rows)
            let foreign_here = has_foreign && sh.foreign_at[r0] != sh.foreign_at[next];
            match (is_long, foreign_here) {
                (false, false) => walk_rows::<L, F, R, E, false>(
                    sh,
                    (r0, next),
                    range,
                    (lanes, bl),
                    foreign,
                    bodies,
                    &mut w,
                ),
                (false, true) => walk_rows::<L, F, R, E, true>(
                    sh,
                    (r0, next),
                    range,
                    (lanes, bl),
                    foreign,
                    bodies,
                    &mut w,
                ),
                (true, _) => long_row::<L, F, R, E>(
                    sh,
                    r0,
                    range,
                    foreign_here.then_some(foreign),
                    bodies,
                    &mut w,
                ),
            }
        }
        // the final kick, the guard's screen and the next step's kick and drift: every pair of
        // this step with the range's grains is done
        let disp2 = match &sh.inp.drift {
            Some(dk) => {
                let (d2, b) = simd::drift::<R>(
                    sh.inp.isa,
                    dk,
                    DriftJob {
                        base: a,
                        x: x_next,
                        from: Some(&sh.pos[a..b]),
                        f: &*f,
                        t: &*t,
                        v,
                        o,
                        img,
                    },
                );
                w.bad = b;
                d2
            }
            None => 0.0,
        };
        (w.acc, w.bad, clock.elapsed().as_secs_f64(), disp2)
    }
}

/// The running state of a range's walk: its statistics, its first bad grain, and the final
/// half kick dt/2 when the rows give it (the pass does not drift).
struct Walk {
    acc: StepStats,
    bad: Bad,
    kick: Option<f64>,
}

/// The range's own slices (grains `a..b`, pairs from the range's first): forces, torques,
/// velocities, spins, dissipation per row, springs, pair forces, and its grain–body list.
struct RangeRows<'r> {
    a: usize,
    f: &'r mut [Vec3],
    t: &'r mut [Vec3],
    v: &'r mut [Vec3],
    o: &'r mut [Vec3],
    diss: &'r mut [f64],
    xi: &'r mut [Vec3],
    pf: &'r mut [Vec3],
    body: &'r mut Vec<(u32, PairOut)>,
}

/// Foreign contributions first: they have the lowest pair ids. The range's spheres from `a`
/// up to `foreign_to` start their sums with them, the others with zero (the first range has
/// none, said outright: without it the walk ran 2 % more instructions on one thread).
#[inline(always)]
fn foreign_sums<L: Law, const F: bool>(
    sh: &Shared<L>,
    foreign: &[Slot],
    (a, b): (usize, usize),
    foreign_to: usize,
    (f, t): (&mut [Vec3], &mut [Vec3]),
) {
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
}

/// The local lanes' shares of their second members, in lane order (the order the rows would
/// add them: a half list pairs a row only with later spheres, whose own rows come after): the
/// force and torque on j (from sphere `a` in `f`, `t`), the new spring and the pair force (from
/// pair `base` in `xi`, `pf`; `pf` is empty when the pass does not keep them). A sliding lane
/// left uncapped is evaluated again by the scalar law and its results put in the lane (the
/// first members' sums read them).
///
/// The one `unsafe` outside `simd` and `parallel`, allowed here on purpose: the stores of the
/// most frequent path of the pass go unchecked (their bounds checks were a fifth of its
/// instructions; checked, a step of the profile bench took 1.7 % more instructions, and the
/// same loop behind a safe `simd` function with a per-block check of the indices 2.5 % more).
#[allow(unsafe_code)]
#[allow(clippy::type_complexity)] // the range's slices, grouped
#[inline(always)]
fn scatter_second_members<L: Law, const F: bool, const R: bool, const E: bool>(
    sh: &Shared<L>,
    lanes: &mut Lanes,
    (a, base): (usize, usize),
    (f, t): (&mut [Vec3], &mut [Vec3]),
    (v, o): (&[Vec3], &[Vec3]),
    (xr, pf): (&mut [Vec3], &mut [Vec3]),
    acc: &mut StepStats,
) {
    let keep = !pf.is_empty();
    for q in 0..lanes.n.min(CAP) {
        let (p, i, j) = (
            lanes.p[q] as usize,
            lanes.i[q] as usize,
            lanes.j[q] as usize,
        );
        if lanes.sliding[q] > 0.5 && !lanes.capped {
            let c = lane_out::<L, F, R, E, false>(
                sh,
                lanes,
                q,
                (i, v[i - a], o[i - a]),
                (j, v[j - a], o[j - a]),
                xr,
                base,
                acc,
            );
            keep_force(pf, p - base, c.force);
            add_to::<F>(&mut f[j - a], &mut t[j - a], &c, sh.radius[j], true);
            let ti = torque_on(&c, sh.radius[i]);
            (lanes.fx[q], lanes.fy[q], lanes.fz[q]) = c.force.into();
            (lanes.tix[q], lanes.tiy[q], lanes.tiz[q]) = ti.into();
            lanes.dissipated[q] = c.dissipated;
            continue;
        }
        let force = Vec3::new(lanes.fx[q], lanes.fy[q], lanes.fz[q]);
        debug_assert!(
            j > i
                && j - a < f.len()
                && j - a < t.len()
                && p >= base
                && (!F || p - base < xr.len())
                && (!keep || p - base < pf.len())
        );
        // SAFETY: a local lane's second member is in (i, a + f.len()) (a half list: j > i ≥ a;
        // the screen keeps j below the range's end) and its pair is the range's (springs and
        // pair forces hold the range's pairs from `base`)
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
}

/// A block's touching local pairs (rows `r0..next`, listed pairs `p0..p1`, second member in
/// the range `a..b`) and grain–body pairs screened into their lanes, gathered and evaluated by
/// the law's lane form, the local lanes' statistics counted (the velocities read are those
/// before any kick: a row only pairs with higher grains).
#[allow(clippy::type_complexity)] // the block's coordinates and the range's slices, grouped
#[inline(always)]
fn evaluate_block<L: Law, const F: bool, const R: bool, const E: bool>(
    sh: &Shared<L>,
    (lanes, bl): (&mut Lanes, &mut Lanes),
    ((r0, next), (p0, p1), (a, b), base): ((usize, usize), (usize, usize), (usize, usize), usize),
    (v, o, xr): (&[Vec3], &[Vec3], &mut [Vec3]),
    (vel_b, omega_b): (&[Vec3], &[Vec3]),
    (cap_here, cap_body): (bool, bool),
    acc: &mut StepStats,
) {
    screen_span::<L, F>(sh, lanes, Some(&mut *bl), (r0, next), (p0, p1), b, xr, base);
    gather_lanes::<L, F, R>(sh, lanes, (v, o, &*xr), a, base);
    acc.contacts_gg += lanes.n as u64;
    law_lanes_isa::<L, F, R, E>(sh.inp.isa, &sh.k.gg, lanes, sh.k.dt, cap_here);
    block_stats(lanes, acc);
    if bl.n > 0 {
        acc.contacts_gb += bl.n as u64;
        if sh.k.body_k.is_none() {
            gather::<L, F, R, true>(sh, bl, (v, o, &*xr), (vel_b, omega_b, sh.ng), a, base);
            law_lanes_isa::<L, F, R, E>(sh.inp.isa, &sh.k.gb, bl, sh.k.dt, cap_body);
        } else {
            // bodies of several classes: every grain–body lane goes to the scalar law (the
            // same bits as the lanes), which takes each body sphere's class and reads the
            // velocities and springs itself, so nothing is gathered
            bl.sliding[..bl.n].fill(1.0);
            bl.capped = false;
        }
    }
}

/// The rows `r0..next` of a block in order, each grain's sum from its local lanes, its foreign
/// pairs (`FOREIGN`: the block has some; evaluated in step 1) and its grain–body lanes (the
/// body sphere's share goes to the range's list), then [`finish_row`]. One copy per case, so
/// that the common one carries no registers for the rare paths. The row's entries are read
/// from slices of the block's rows (no bounds checks per row: they were a tenth of the walk's
/// instructions).
#[allow(clippy::type_complexity)] // the range's slices and lanes, grouped
#[inline(always)]
fn walk_rows<L: Law, const F: bool, const R: bool, const E: bool, const FOREIGN: bool>(
    sh: &Shared<L>,
    (r0, next): (usize, usize),
    rr: RangeRows,
    (lanes, bl): (&Lanes, &Lanes),
    foreign: &[Slot],
    (vel_b, omega_b): (&[Vec3], &[Vec3]),
    w: &mut Walk,
) {
    let RangeRows {
        a,
        f,
        t,
        v,
        o,
        diss,
        xi: xr,
        pf,
        body: bo,
    } = rr;
    let (ng, base) = (sh.ng, sh.start[a] as usize);
    let (nl, nb) = (lanes.n.min(CAP), bl.n.min(CAP));
    // the block's rows as slices of exactly `n` (so that indexing them by q < n needs no checks)
    let n = next - r0;
    let rows = RowSlices::new(sh, (r0, n));
    let (fw, tw) = (&mut f[r0 - a..][..n], &mut t[r0 - a..][..n]);
    let (vw, ow) = (&mut v[r0 - a..][..n], &mut o[r0 - a..][..n]);
    let dw = if E {
        &mut diss[r0 - a..][..n]
    } else {
        &mut [][..]
    };
    // the next local and grain–body lanes
    let (mut k, mut kb) = (0, 0);
    for q in 0..n {
        let i = r0 + q;
        let (mut fi, mut ti) = (fw[q], tw[q]);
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
        if FOREIGN {
            add_foreign::<L, F>(sh, i, rows.radius[q], foreign, (&mut fi, &mut ti, &mut di));
        }
        // grain–body pairs: the body sphere's share goes to the list
        while kb < nb && bl.i[kb] as usize == i {
            let (p, j) = (bl.p[kb] as usize, bl.j[kb] as usize);
            let me = (i, vw[q], ow[q]);
            let c = lane_out::<L, F, R, E, true>(
                sh,
                bl,
                kb,
                me,
                (j, vel_b[j - ng], omega_b[j - ng]),
                xr,
                base,
                &mut w.acc,
            );
            bo.push((j as u32, c));
            keep_force(pf, p - base, c.force);
            add_to::<F>(&mut fi, &mut ti, &c, rows.radius[q], false);
            di += c.dissipated;
            kb += 1;
        }
        let mut no_diss = 0.0;
        let cells = (
            &mut fw[q],
            &mut tw[q],
            if E { &mut dw[q] } else { &mut no_diss },
            &mut vw[q],
            &mut ow[q],
        );
        finish_row::<L, R, E>(sh, (i, q), &rows, (fi, ti, di), cells, w);
    }
}

/// A row too long for the lanes (a block of its own): its local pairs, foreign pairs (if given)
/// and grain–body pairs pair by pair, then [`finish_row`].
#[inline(always)]
fn long_row<L: Law, const F: bool, const R: bool, const E: bool>(
    sh: &Shared<L>,
    i: usize,
    rr: RangeRows,
    foreign: Option<&[Slot]>,
    (vel_b, omega_b): (&[Vec3], &[Vec3]),
    w: &mut Walk,
) {
    let RangeRows {
        a,
        f,
        t,
        v,
        o,
        diss,
        xi,
        pf,
        body,
    } = rr;
    let (ng, base) = (sh.ng, sh.start[a] as usize);
    let (mut fi, mut ti, mut di) = (f[i - a], t[i - a], 0.0);
    let (lo, q1, q2, hi, ri) = (
        sh.start[i] as usize,
        sh.cuts[i].0 as usize,
        sh.cuts[i].1 as usize,
        sh.start[i + 1] as usize,
        sh.radius[i],
    );
    let take = |_: usize, j: usize, c: &PairOut| {
        add_to::<F>(&mut fi, &mut ti, c, ri, false);
        add_to::<F>(&mut f[j - a], &mut t[j - a], c, sh.radius[j], true);
        di += c.dissipated;
    };
    let (vs, os) = (&*v, &*o);
    w.acc.contacts_gg += sh.row_by_pairs::<F, R, E, false>(
        i,
        (lo, q1),
        (vs[i - a], os[i - a]),
        (&mut *xi, &mut *pf, base),
        &mut w.acc,
        |j| (vs[j - a], os[j - a]),
        take,
    );
    if let Some(foreign) = foreign {
        add_foreign::<L, F>(sh, i, ri, foreign, (&mut fi, &mut ti, &mut di));
    }
    let take = |_: usize, j: usize, c: &PairOut| {
        body.push((j as u32, *c));
        add_to::<F>(&mut fi, &mut ti, c, ri, false);
        di += c.dissipated;
    };
    w.acc.contacts_gb += sh.row_by_pairs::<F, R, E, true>(
        i,
        (q2, hi),
        (v[i - a], o[i - a]),
        (&mut *xi, &mut *pf, base),
        &mut w.acc,
        |j| (vel_b[j - ng], omega_b[j - ng]),
        take,
    );
    let rows = RowSlices::new(sh, (i, 1));
    let mut no_diss = 0.0;
    let d = if E { &mut diss[i - a] } else { &mut no_diss };
    finish_row::<L, R, E>(
        sh,
        (i, 0),
        &rows,
        (fi, ti, di),
        (
            &mut f[i - a],
            &mut t[i - a],
            d,
            &mut v[i - a],
            &mut o[i - a],
        ),
        w,
    );
}

/// Row `i`'s foreign pairs (evaluated in step 1; none on one thread) added to its sums (`ri`
/// its radius).
#[inline(always)]
fn add_foreign<L: Law, const F: bool>(
    sh: &Shared<L>,
    i: usize,
    ri: f64,
    foreign: &[Slot],
    (fi, ti, di): (&mut Vec3, &mut Vec3, &mut f64),
) {
    for sl in &foreign[sh.foreign_at[i] as usize..sh.foreign_at[i + 1] as usize] {
        if sl.touching {
            add_to::<F>(fi, ti, &sl.o, ri, false);
            *di += sl.o.dissipated;
        }
    }
}

/// The per-grain arrays of a block's rows, as slices of exactly its rows (one bounds check per
/// block, none per row).
struct RowSlices<'s> {
    radius: &'s [f64],
    mass: &'s [f64],
    pos: &'s [Vec3],
    inv_mass: &'s [f64],
    inv_inertia: &'s [f64],
}

impl<'s> RowSlices<'s> {
    /// The `n` rows from `r0`.
    #[inline(always)]
    fn new<L>(sh: &Shared<'s, L>, (r0, n): (usize, usize)) -> Self {
        RowSlices {
            radius: &sh.radius[r0..][..n],
            mass: &sh.mass[r0..][..n],
            pos: &sh.pos[r0..][..n],
            inv_mass: &sh.inp.inv_mass[r0..][..n],
            inv_inertia: &sh.inp.inv_inertia[r0..][..n],
        }
    }
}

/// The end of row `i` (index `q` among `rows`): gravity added, its force, torque and
/// dissipation stored (`cells`: force, torque, dissipation, velocity, spin), and, when the rows
/// kick, the final half kick and the guard's screen (unless the drift at the range's end does
/// them).
#[inline(always)]
fn finish_row<L, const R: bool, const E: bool>(
    sh: &Shared<L>,
    (i, q): (usize, usize),
    rows: &RowSlices,
    (mut fi, ti, di): (Vec3, Vec3, f64),
    (f, t, d, v, o): (&mut Vec3, &mut Vec3, &mut f64, &mut Vec3, &mut Vec3),
    w: &mut Walk,
) {
    fi += sh.inp.gravity * rows.mass[q];
    let mut di = di;
    if sh.inp.damping != 0.0 {
        // the bath −m η v on the half-step velocity (the one the dashpots read), and its loss
        let drag = rows.mass[q] * sh.inp.damping;
        fi -= *v * drag;
        if E {
            di += drag * v.length_squared() * sh.k.dt;
        }
    }
    *f = fi;
    *t = ti;
    if E {
        *d = di;
    }
    let Some(h) = w.kick else { return };
    let pi = rows.pos[q];
    *v += fi * (h * rows.inv_mass[q]);
    if R {
        *o += ti * (h * rows.inv_inertia[q]);
    }
    if let (Some(kind), usize::MAX) = (bad_kind(pi, *v, fi, sh.inp.z_bounds), w.bad.0) {
        w.bad = (i, kind, pi.z);
    }
}

/// Systems of at least this many grains prefetch their blocks' partners, for any number of
/// ranges: what lies between a row and its partners a layer up is what must stay in cache, and
/// a layer does not shrink with the range. Below, that stays in L2 and the prefetches only cost
/// instructions (measured on the AMD EPYC, 1 thread: +14 % per step at 10³ grains, +3 % at
/// 9·10³, −14 % at 2·10⁴, −19 % at 3.6·10⁴).
const PREFETCH_FROM: usize = 12_000;
