//! Body placement: the spheres of a rigid body placed from it each step — position (wrapped
//! into the box), velocity and spin — with their largest displacement since the last list
//! build. Compiled for AVX2 besides the baseline ([`crate::simd::dispatch`]):
//! there `floor` is one instruction instead of a libm call, which was most of the placement's
//! cost. Same bits.

use crate::body::Body;
use crate::math::{min_image, rotate_z, wrap_far, Vec3};

/// Spheres `first..first + x.len()` of `body`, into their slices of the state.
pub(crate) struct PlaceJob<'s> {
    pub body: &'s Body,
    pub first: usize,
    pub x: &'s mut [Vec3],
    pub v: &'s mut [Vec3],
    pub o: &'s mut [Vec3],
}

/// A [`PlaceJob`] in a box `lx` × `ly`, with the positions at the last list build `ref_pos`
/// (the displacements are ∞ without them).
pub(crate) struct Placement<'s> {
    pub job: PlaceJob<'s>,
    pub lx: f64,
    pub ly: f64,
    pub ref_pos: Option<&'s [Vec3]>,
}

impl crate::simd::Kernel for Placement<'_> {
    type Out = f64;

    /// Place the spheres; returns their largest squared displacement from `ref_pos`.
    #[inline(always)]
    fn run(self) -> f64 {
        let Placement {
            job:
                PlaceJob {
                    body: b,
                    first,
                    x,
                    v,
                    o,
                },
            lx,
            ly,
            ref_pos,
        } = self;
        let w = Vec3::new(0.0, 0.0, b.omega_z);
        // Not spinning: ω × arm is ±0 in every component, and adding ±0 leaves a velocity
        // component's bits as they are unless it is −0. Then the spheres move with the body,
        // and the product is skipped (the same bits).
        let still = b.omega_z == 0.0
            && b.vel
                .to_array()
                .iter()
                .all(|c| c.to_bits() != (-0.0f64).to_bits());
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
                    let d = Vec3::new(
                        min_image(x.x - r.x, lx),
                        min_image(x.y - r.y, ly),
                        x.z - r.z,
                    );
                    disp2.max(d.length_squared())
                }
                None => f64::INFINITY,
            };
        }
        disp2
    }
}
