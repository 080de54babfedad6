//! The grains' first half kick, drift and periodic wrap, with their largest displacement since
//! the last list build (which decides the next rebuild), in one pass over the grains: at the
//! start of a step, or at the end of each range of the force pass before (when nothing reads
//! the state in between; see [`crate::forces`]). The same operations either way.

use crate::isa::isa_versions;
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
}

impl<'a> DriftConsts<'a> {
    /// The constants for a system with box `cfg` (its dt), per-grain 1/m and 1/I, and the
    /// list's reference positions `ref_pos` (taken only if they are the current list's: one per
    /// sphere of the `n_spheres`).
    pub(crate) fn new(cfg: &crate::state::Config, inv_mass: &'a [f64], inv_inertia: &'a [f64], ref_pos: &'a [Vec3], n_spheres: usize) -> Self {
        DriftConsts {
            h: 0.5 * cfg.dt,
            dt: cfg.dt,
            lx: cfg.lx,
            ly: cfg.ly,
            inv_mass,
            inv_inertia,
            ref_pos: (ref_pos.len() == n_spheres).then_some(ref_pos),
        }
    }

    /// Grain `i` with force `f` and torque `t`: half kick, drift, wrap (image counts `img`);
    /// returns its squared displacement since the last list build (∞ without reference).
    #[inline(always)]
    pub(crate) fn grain<const R: bool>(&self, i: usize, (f, t): (Vec3, Vec3), x: &mut Vec3, v: &mut Vec3, o: &mut Vec3, img: &mut [i32; 2]) -> f64 {
        *v += f * (self.h * self.inv_mass[i]);
        if R {
            *o += t * (self.h * self.inv_inertia[i]);
        }
        *x += *v * self.dt;
        let (nx, sx) = wrap(x.x, self.lx);
        let (ny, sy) = wrap(x.y, self.ly);
        x.x = nx;
        x.y = ny;
        img[0] += sx;
        img[1] += sy;
        let Some(refp) = self.ref_pos else {
            return f64::INFINITY;
        };
        let r = refp[i];
        Vec3::new(min_image(x.x - r.x, self.lx), min_image(x.y - r.y, self.ly), x.z - r.z).length_squared()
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
    isa_versions!(<R> f64; k: &DriftConsts);

    /// The largest squared displacement of the share's grains since the last list build.
    #[inline(always)]
    fn run_body<const R: bool>(self, k: &DriftConsts) -> f64 {
        #[cfg(target_arch = "x86_64")]
        match crate::isa::isa() {
            // SAFETY: the CPU has the instructions (`isa` checked it); `k` holds every grain
            crate::isa::Isa::Avx512 => return unsafe { crate::wide::drift::<R>(k, self) },
            crate::isa::Isa::Avx2 => return unsafe { crate::wide4::drift::<R>(k, self) },
            crate::isa::Isa::Base => {}
        }
        let DriftJob { base, x, from, f, t, v, o, img } = self;
        let mut acc = 0.0f64;
        for (n, (((x, v), o), img)) in x.iter_mut().zip(v.iter_mut()).zip(o.iter_mut()).zip(img.iter_mut()).enumerate() {
            if let Some(src) = from {
                *x = src[n];
            }
            acc = acc.max(k.grain::<R>(base + n, (f[n], t[n]), x, v, o, img));
        }
        acc
    }
}
