//! The kick–drift stage of the grains (scalar form): their first half kick, drift and periodic
//! wrap, with their largest displacement since the last list build (which decides the next
//! rebuild), in one pass over the grains: at the start of a step, or at the end of each range
//! of the force pass before (when nothing reads the state in between; see [`crate::pass`]).
//! The same operations either way. At the end of a range the pass also gives the grains the
//! final half kick of the step their forces are from, and screens them for the guard
//! ([`DriftConsts::finish`]): the same operations the force pass's rows do when it does not
//! drift. [`crate::simd::drift`] runs it four grains at a time with AVX2 (the same bits).

use crate::math::{min_image, wrap, Vec3};

/// What every share reads.
pub(crate) struct DriftConsts<'a> {
    /// dt/2 and dt.
    pub h: f64,
    pub dt: f64,
    pub lx: f64,
    pub ly: f64,
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    /// Positions at the last list build; `None` when the list is stale anyway (then the
    /// displacement is reported infinite).
    pub ref_pos: Option<&'a [Vec3]>,
    /// `Some(z bounds)`: first the final half kick of the step whose forces these are, and the
    /// guard's screen of each grain ([`bad_kind`]) after it; `None` at the start of a step.
    pub finish: Option<(f64, f64)>,
}

/// A grain the guard's screen found bad: (index, kind, height z before the drift).
pub(crate) type Bad = (usize, u8, f64);

/// No bad grain.
pub(crate) const NO_BAD: Bad = (usize::MAX, 0, 0.0);

/// The guard's screen of a grain at position `p` with velocity `v` (after its final kick) and
/// force `f`: `Some(0)` when a component is not finite (x·0 is 0 for finite x and NaN for ±∞
/// and NaN: one test per component for the three vectors), `Some(1)` when it lies outside the
/// `z` bounds (lo, hi), else `None`.
#[inline(always)]
pub(crate) fn bad_kind(p: Vec3, v: Vec3, f: Vec3, (zlo, zhi): (f64, f64)) -> Option<u8> {
    if ((p + v + f) * 0.0).cmpne(Vec3::ZERO).any() {
        Some(0)
    } else if p.z < zlo || p.z > zhi {
        Some(1)
    } else {
        None
    }
}

impl<'a> DriftConsts<'a> {
    /// The constants for a system with box `cfg` (its dt), per-grain 1/m and 1/I, and the
    /// list's reference positions `ref_pos` (taken only if they are the current list's: one per
    /// sphere of the `n_spheres`), and `finish` (see the field).
    pub(crate) fn new(
        cfg: &crate::state::Config,
        inv_mass: &'a [f64],
        inv_inertia: &'a [f64],
        ref_pos: &'a [Vec3],
        n_spheres: usize,
        finish: Option<(f64, f64)>,
    ) -> Self {
        DriftConsts {
            h: 0.5 * cfg.dt,
            dt: cfg.dt,
            lx: cfg.lx,
            ly: cfg.ly,
            inv_mass,
            inv_inertia,
            ref_pos: (ref_pos.len() == n_spheres).then_some(ref_pos),
            finish,
        }
    }

    /// Grain `i` with force `f` and torque `t`: with `finish` the final half kick and the
    /// guard's screen (its bad kind), then the half kick, drift, wrap (image counts `img`);
    /// returns its squared displacement since the last list build (∞ without reference) and
    /// the bad kind.
    #[inline(always)]
    pub(crate) fn grain<const R: bool>(
        &self,
        i: usize,
        (f, t): (Vec3, Vec3),
        x: &mut Vec3,
        v: &mut Vec3,
        o: &mut Vec3,
        img: &mut [i32; 2],
    ) -> (f64, Option<u8>) {
        let hm = self.h * self.inv_mass[i];
        let hi = if R { self.h * self.inv_inertia[i] } else { 0.0 };
        let mut bad = None;
        if let Some(bounds) = self.finish {
            *v += f * hm;
            if R {
                *o += t * hi;
            }
            bad = bad_kind(*x, *v, f, bounds);
        }
        *v += f * hm;
        if R {
            *o += t * hi;
        }
        *x += *v * self.dt;
        let (nx, sx) = wrap(x.x, self.lx);
        let (ny, sy) = wrap(x.y, self.ly);
        x.x = nx;
        x.y = ny;
        img[0] += sx;
        img[1] += sy;
        let Some(refp) = self.ref_pos else {
            return (f64::INFINITY, bad);
        };
        let r = refp[i];
        (
            Vec3::new(
                min_image(x.x - r.x, self.lx),
                min_image(x.y - r.y, self.ly),
                x.z - r.z,
            )
            .length_squared(),
            bad,
        )
    }
}

/// One share: grains `base..base + x.len()`, their forces and torques `f`, `t`.
pub(crate) struct DriftJob<'s> {
    pub base: usize,
    /// The new positions; drifted from `from` if given, else in place.
    pub x: &'s mut [Vec3],
    pub from: Option<&'s [Vec3]>,
    pub f: &'s [Vec3],
    pub t: &'s [Vec3],
    pub v: &'s mut [Vec3],
    pub o: &'s mut [Vec3],
    pub img: &'s mut [[i32; 2]],
}

impl DriftJob<'_> {
    /// The share's grains from `from_grain` on, one by one.
    #[inline(always)]
    pub(crate) fn each<const R: bool>(self, k: &DriftConsts, from_grain: usize) -> (f64, Bad) {
        let DriftJob {
            base,
            x,
            from,
            f,
            t,
            v,
            o,
            img,
        } = self;
        let (mut acc, mut bad) = (0.0f64, NO_BAD);
        for n in from_grain..x.len() {
            if let Some(src) = from {
                x[n] = src[n];
            }
            let z = x[n].z;
            let (d2, kind) = k.grain::<R>(
                base + n,
                (f[n], t[n]),
                &mut x[n],
                &mut v[n],
                &mut o[n],
                &mut img[n],
            );
            acc = acc.max(d2);
            if let (Some(kind), usize::MAX) = (kind, bad.0) {
                bad = (base + n, kind, z);
            }
        }
        (acc, bad)
    }
}
