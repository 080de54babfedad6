//! Body spheres placed from their bodies each step: position (wrapped into the box), velocity
//! and spin, with their largest displacement since the last list build. Compiled for AVX2 and
//! AVX-512 besides the baseline (as the passes, [`crate::isa`]): there `floor` is one
//! instruction instead of a libm call, which was most of the placement's cost. Same bits.

use crate::body::Body;
use crate::isa::isa_versions;
use crate::math::{min_image, rotate_z, wrap_far, Vec3};

/// Spheres `first..first + x.len()` of `body`, into their slices of the state.
pub(crate) struct PlaceJob<'s> {
    pub body: &'s Body,
    pub first: usize,
    pub x: &'s mut [Vec3],
    pub v: &'s mut [Vec3],
    pub o: &'s mut [Vec3],
}

impl PlaceJob<'_> {
    isa_versions!(<> f64; lx: f64, ly: f64, ref_pos: Option<&[Vec3]>);

    /// Place the spheres in a box `lx` × `ly`; returns their largest squared displacement
    /// from `ref_pos` (the positions at the last list build; ∞ without them).
    #[inline(always)]
    fn run_body(self, lx: f64, ly: f64, ref_pos: Option<&[Vec3]>) -> f64 {
        let PlaceJob { body: b, first, x, v, o } = self;
        let w = Vec3::new(0.0, 0.0, b.omega_z);
        // Not spinning: ω × arm is ±0 in every component, and adding ±0 leaves a velocity
        // component's bits as they are unless it is −0. Then the spheres move with the body,
        // and the product is skipped (the same bits).
        let still = b.omega_z == 0.0 && b.vel.to_array().iter().all(|c| c.to_bits() != (-0.0f64).to_bits());
        let offsets = &b.offsets[first - b.first..][..x.len()];
        let mut disp2: f64 = 0.0;
        for (k, (((x, v), o), off)) in x.iter_mut().zip(v).zip(o).zip(offsets).enumerate() {
            let arm = rotate_z(*off, b.angle);
            let p = b.pos + arm;
            *x = Vec3::new(wrap_far(p.x, lx), wrap_far(p.y, ly), p.z);
            *v = if still { b.vel } else { b.vel + w.cross(arm) };
            *o = w;
            disp2 = match ref_pos {
                Some(refp) => {
                    let r = refp[first + k];
                    let d = Vec3::new(min_image(x.x - r.x, lx), min_image(x.y - r.y, ly), x.z - r.z);
                    disp2.max(d.length_squared())
                }
                None => f64::INFINITY,
            };
        }
        disp2
    }
}
