//! The contact law on many touching grain–grain pairs at once, in structure-of-arrays lanes:
//! one straight loop without branches that the compiler turns into SIMD (4 or 8 pairs per
//! instruction with AVX2 or AVX-512).
//!
//! Every lane performs exactly the IEEE operations of [`hooke_silbert`](crate::contact::hooke_silbert)
//! (and of the pair geometry before it) in the same order, so both give the same bits (tested).
//! The Coulomb cap is applied by selects: every lane computes the rescaled spring and keeps it
//! where the contact slides.

use crate::contact::{ContactConsts, PairOut};
use crate::isa::isa_versions;
use crate::math::Vec3;

/// Lanes a block of foreign rows fills before it is evaluated.
pub(crate) const LANES: usize = 32;
/// Room of the arrays. A range's block takes whole rows while their listed pairs (all kinds)
/// add up to at most this, about 40 touching lanes on a dense packing (96 measured 6 % faster
/// than 64 on 1 thread, 10 % on 2; 128 no faster); a foreign block stops once [`LANES`] are
/// filled, taking a row only if its foreign pairs fit in what is left.
pub(crate) const CAP: usize = 96;
const _: () = assert!(CAP.is_multiple_of(8), "the law's loop runs over whole groups of 8 lanes");

/// Inputs and outputs of up to [`CAP`] touching pairs (pair order), and the rows they came from.
#[derive(Debug)]
pub(crate) struct Lanes {
    pub n: usize,
    /// Pair id, first and second sphere.
    pub p: [u32; CAP],
    pub i: [u32; CAP],
    pub j: [u32; CAP],
    // inputs: separation d = r_i − r_j (minimum image) and |d|²
    pub dx: [f64; CAP],
    pub dy: [f64; CAP],
    pub dz: [f64; CAP],
    pub r2: [f64; CAP],
    /// R_i, R_j.
    pub ri: [f64; CAP],
    pub rj: [f64; CAP],
    /// v_i − v_j.
    pub vx: [f64; CAP],
    pub vy: [f64; CAP],
    pub vz: [f64; CAP],
    /// ω_i, ω_j (not read without rotations).
    pub oix: [f64; CAP],
    pub oiy: [f64; CAP],
    pub oiz: [f64; CAP],
    pub ojx: [f64; CAP],
    pub ojy: [f64; CAP],
    pub ojz: [f64; CAP],
    /// m_eff and the normal dashpot m_eff γ_n.
    pub meff: [f64; CAP],
    pub dashpot: [f64; CAP],
    /// The tangential spring before the step; after it, in place.
    pub sx: [f64; CAP],
    pub sy: [f64; CAP],
    pub sz: [f64; CAP],
    // outputs: force on i, −n × F_t, δ/2, energy dissipated
    pub fx: [f64; CAP],
    pub fy: [f64; CAP],
    pub fz: [f64; CAP],
    pub ax: [f64; CAP],
    pub ay: [f64; CAP],
    pub az: [f64; CAP],
    pub half_delta: [f64; CAP],
    pub dissipated: [f64; CAP],
    /// The torques on i and on j, (R − δ/2) (−n × F_t) for each (with friction).
    pub tix: [f64; CAP],
    pub tiy: [f64; CAP],
    pub tiz: [f64; CAP],
    pub tjx: [f64; CAP],
    pub tjy: [f64; CAP],
    pub tjz: [f64; CAP],
    /// δ / min(d_i, d_j), the overlap statistic, as δ · 0.5 / min(R_i, R_j).
    pub ov: [f64; CAP],
    /// 1 where the Coulomb cap is active, else 0 (a float, so that the loop vectorises).
    pub sliding: [f64; CAP],
    /// The last evaluation applied the cap itself (else sliding lanes await the scalar law).
    pub capped: bool,
}

impl Lanes {
    /// How many of the lanes slide.
    pub(crate) fn n_sliding(&self) -> usize {
        self.sliding[..self.n.min(CAP)].iter().filter(|&&x| x > 0.5).count()
    }

    /// Lane k's output as the scalar law gives it.
    #[inline(always)]
    pub(crate) fn out(&self, k: usize) -> PairOut {
        PairOut {
            force: Vec3::new(self.fx[k], self.fy[k], self.fz[k]),
            torque_arm: Vec3::new(self.ax[k], self.ay[k], self.az[k]),
            half_delta: self.half_delta[k],
            dissipated: self.dissipated[k],
        }
    }

    pub(crate) fn new() -> Box<Lanes> {
        let z = [0.0; CAP];
        let u = [0u32; CAP];
        Box::new(Lanes {
            n: 0,
            p: u,
            i: u,
            j: u,
            dx: z,
            dy: z,
            dz: z,
            r2: z,
            ri: z,
            rj: z,
            vx: z,
            vy: z,
            vz: z,
            oix: z,
            oiy: z,
            oiz: z,
            ojx: z,
            ojy: z,
            ojz: z,
            meff: z,
            dashpot: z,
            sx: z,
            sy: z,
            sz: z,
            fx: z,
            fy: z,
            fz: z,
            ax: z,
            ay: z,
            az: z,
            half_delta: z,
            dissipated: z,
            tix: z,
            tiy: z,
            tiz: z,
            tjx: z,
            tjy: z,
            tjz: z,
            ov: z,
            sliding: z,
            capped: false,
        })
    }
}

/// [`law_lanes`] compiled for the instruction set in use ([`isa`](crate::isa::isa)). A function of its own on
/// purpose: inlined into the force pass, the loop is left scalar by LLVM. `cap_here`: apply
/// the Coulomb cap in the lanes (two more square roots and divisions per lane: worth it where
/// many contacts slide) instead of leaving sliding lanes to the scalar law.
#[inline(never)]
pub(crate) fn law_lanes_isa<const F: bool, const R: bool, const E: bool>(c: &ContactConsts, l: &mut Lanes, dt: f64, cap_here: bool) {
    l.capped = cap_here;
    if cap_here {
        LawJob { c, l, dt }.run::<F, R, E, true>()
    } else {
        LawJob { c, l, dt }.run::<F, R, E, false>()
    }
}

/// One evaluation of the lanes, for [`isa_versions`].
struct LawJob<'a> {
    c: &'a ContactConsts,
    l: &'a mut Lanes,
    dt: f64,
}

impl LawJob<'_> {
    isa_versions!(<F, R, E, C> (););

    #[inline(always)]
    fn run_body<const F: bool, const R: bool, const E: bool, const C: bool>(self) {
        law_lanes::<F, R, E, C>(self.c, self.l, self.dt)
    }
}

/// The law on lanes 0..n (one contact class, constants `c`): the outputs, the new spring and
/// the `sliding` flag of every lane. Term by term as `Shared::law` and `hooke_silbert` (the
/// same expressions, so the same rounding).
#[inline(always)]
pub(crate) fn law_lanes<const F: bool, const R: bool, const E: bool, const CAP_HERE: bool>(c: &ContactConsts, l: &mut Lanes, dt: f64) {
    // Up to a whole number of vectors (8 lanes with AVX-512, else 4): the loop then needs no
    // scalar remainder, which cost as much per lane as the vector body per four lanes (15 % of
    // the law). The lanes past `n` hold what an earlier block left there (or zeros): they give
    // junk that nothing reads.
    let width = if crate::isa::isa() == crate::isa::Isa::Avx512 { 8 } else { 4 };
    let n = l.n.min(CAP).next_multiple_of(width).min(CAP);
    // SAFETY: CAP is a multiple of 8 (checked at compile time)
    unsafe { std::hint::assert_unchecked(n % 4 == 0) };
    let (kn, kt, gamma_t, mu) = (c.kn, c.kt, c.gamma_t, c.mu);
    // every array cut to n first, so that the loop has no bounds checks and vectorises
    let (dx, dy, dz, r2) = (&l.dx[..n], &l.dy[..n], &l.dz[..n], &l.r2[..n]);
    let (rad_i, rad_j) = (&l.ri[..n], &l.rj[..n]);
    let (vx, vy, vz) = (&l.vx[..n], &l.vy[..n], &l.vz[..n]);
    let (oix, oiy, oiz) = (&l.oix[..n], &l.oiy[..n], &l.oiz[..n]);
    let (ojx, ojy, ojz) = (&l.ojx[..n], &l.ojy[..n], &l.ojz[..n]);
    let (meff, dash) = (&l.meff[..n], &l.dashpot[..n]);
    let (sx, sy, sz) = (&mut l.sx[..n], &mut l.sy[..n], &mut l.sz[..n]);
    let (fx, fy, fz) = (&mut l.fx[..n], &mut l.fy[..n], &mut l.fz[..n]);
    let (ax, ay, az) = (&mut l.ax[..n], &mut l.ay[..n], &mut l.az[..n]);
    let (hd, diss) = (&mut l.half_delta[..n], &mut l.dissipated[..n]);
    let (tix, tiy, tiz) = (&mut l.tix[..n], &mut l.tiy[..n], &mut l.tiz[..n]);
    let (tjx, tjy, tjz) = (&mut l.tjx[..n], &mut l.tjy[..n], &mut l.tjz[..n]);
    let ov = &mut l.ov[..n];
    let slide = &mut l.sliding[..n];
    for k in 0..n {
        // geometry (Shared::law)
        let r = r2[k].sqrt();
        let inv_r = 1.0 / r;
        let (nx, ny, nz) = (dx[k] * inv_r, dy[k] * inv_r, dz[k] * inv_r);
        let (ri, rj) = (rad_i[k], rad_j[k]);
        let delta = ri + rj - r;
        let h = 0.5 * delta;
        let (spx, spy, spz) = if R {
            let (ai, aj) = (ri - h, rj - h);
            (oix[k] * ai + ojx[k] * aj, oiy[k] * ai + ojy[k] * aj, oiz[k] * ai + ojz[k] * aj)
        } else {
            (0.0, 0.0, 0.0)
        };
        // hooke_silbert
        let (wx, wy, wz) = (vx[k], vy[k], vz[k]);
        let vn_s = wx * nx + wy * ny + wz * nz;
        let dashpot = dash[k];
        let fn_mag = kn * delta - dashpot * vn_s;
        let (fnx, fny, fnz) = (nx * fn_mag, ny * fn_mag, nz * fn_mag);
        let diss_n = if E { dashpot * vn_s * vn_s * dt } else { 0.0 };
        // 0.5/min(R_i, R_j) is max(0.5/R_i, 0.5/R_j) (rounding is monotonic): the scalar statistic
        ov[k] = delta * (0.5 / ri.min(rj));
        if !F {
            (fx[k], fy[k], fz[k]) = (fnx, fny, fnz);
            (ax[k], ay[k], az[k]) = (0.0, 0.0, 0.0);
            hd[k] = 0.0;
            diss[k] = diss_n;
            slide[k] = 0.0;
            continue;
        }
        // vt = (vr − n vn) − spin × n
        let (cx, cy, cz) = (spy * nz - ny * spz, spz * nx - nz * spx, spx * ny - nx * spy);
        let (vtx, vty, vtz) = ((wx - nx * vn_s) - cx, (wy - ny * vn_s) - cy, (wz - nz * vn_s) - cz);
        let (x0, y0, z0) = (sx[k], sy[k], sz[k]);
        let (mut qx, mut qy, mut qz) = (x0 + vtx * dt, y0 + vty * dt, z0 + vtz * dt);
        let sn = qx * nx + qy * ny + qz * nz;
        qx -= nx * sn;
        qy -= ny * sn;
        qz -= nz * sn;
        let damp_t = meff[k] * gamma_t;
        let (mut tx, mut ty, mut tz) = (-(qx * kt + vtx * damp_t), -(qy * kt + vty * damp_t), -(qz * kt + vtz * damp_t));
        let cap = mu * fn_mag.abs();
        let ft2 = tx * tx + ty * ty + tz * tz;
        let sliding = ft2 > cap * cap;
        slide[k] = if sliding { 1.0 } else { 0.0 };
        // CAP_HERE: the Coulomb cap by selects (a lane computes both cases): a sliding spring is
        // rescaled so that |k_t ξ + m_eff γ_t v_t| = μ|F_n|; a sliding lane without spring has
        // no F_t. k_t > 0 whenever μ > 0 (validated); the ratio is only kept where |F_t| > 0.
        // Otherwise sliding lanes are only flagged, for the scalar law to redo.
        if CAP_HERE {
            let spring = qx != 0.0 || qy != 0.0 || qz != 0.0;
            let ratio = cap / ft2.sqrt();
            let dvk = damp_t / kt;
            let (dvx, dvy, dvz) = (vtx * dvk, vty * dvk, vtz * dvk);
            let rescale = sliding && spring;
            (qx, qy, qz) = if rescale { ((qx + dvx) * ratio - dvx, (qy + dvy) * ratio - dvy, (qz + dvz) * ratio - dvz) } else { (qx, qy, qz) };
            (tx, ty, tz) = if rescale { (tx * ratio, ty * ratio, tz * ratio) } else { (tx, ty, tz) };
            (tx, ty, tz) = if sliding && !spring { (0.0, 0.0, 0.0) } else { (tx, ty, tz) };
        }
        diss[k] = if E {
            let (ux, uy, uz) = (tx - x0 * kt, ty - y0 * kt, tz - z0 * kt);
            let work = -0.5 * (ux * vtx + uy * vty + uz * vtz) * dt;
            diss_n + work - 0.5 * kt * ((qx * qx + qy * qy + qz * qz) - (x0 * x0 + y0 * y0 + z0 * z0))
        } else {
            0.0
        };
        (sx[k], sy[k], sz[k]) = (qx, qy, qz);
        (fx[k], fy[k], fz[k]) = (fnx + tx, fny + ty, fnz + tz);
        // −n × F_t, and the torques with their lever arms R − δ/2 (as the pass's torque_on)
        let arm = (-(ny * tz - ty * nz), -(nz * tx - tz * nx), -(nx * ty - tx * ny));
        (ax[k], ay[k], az[k]) = arm;
        hd[k] = 0.5 * delta;
        let (li, lj) = (ri - hd[k], rj - hd[k]);
        (tix[k], tiy[k], tiz[k]) = (arm.0 * li, arm.1 * li, arm.2 * li);
        (tjx[k], tjy[k], tjz[k]) = (arm.0 * lj, arm.1 * lj, arm.2 * lj);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{hooke_silbert, ContactParams, PairGeom};

    /// A small deterministic generator (no dependency).
    fn uniform(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Fill the lanes with random touching pairs (a third with springs large enough to slide).
    fn random_lanes(seed: u64) -> Box<Lanes> {
        let mut rng = seed;
        let mut u = |a: f64, b: f64| a + (b - a) * uniform(&mut rng);
        let mut l = Lanes::new();
        l.n = CAP;
        for k in 0..CAP {
            let d = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            let d = d * (u(0.95, 0.999) / d.length());
            (l.dx[k], l.dy[k], l.dz[k], l.r2[k]) = (d.x, d.y, d.z, d.length_squared());
            (l.ri[k], l.rj[k]) = (u(0.49, 0.51), u(0.49, 0.51));
            (l.vx[k], l.vy[k], l.vz[k]) = (u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            (l.oix[k], l.oiy[k], l.oiz[k]) = (u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            (l.ojx[k], l.ojy[k], l.ojz[k]) = (u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
            (l.meff[k], l.dashpot[k]) = (0.5, u(0.0, 20.0));
            let s = if k % 3 == 0 { 1e-2 } else { 1e-4 };
            (l.sx[k], l.sy[k], l.sz[k]) = (u(-s, s), u(-s, s), u(-s, s));
        }
        l
    }

    /// Lanes against the scalar geometry + law, bit for bit, for one variant; returns how many
    /// lanes slide.
    fn compare<const F: bool, const R: bool, const E: bool, const C: bool>(seed: u64) -> usize {
        let c = ContactConsts::from(&ContactParams { gamma_t: 0.7, ..Default::default() });
        let dt = 1e-3;
        let mut l = random_lanes(seed);
        let inputs: Vec<_> = (0..CAP)
            .map(|k| {
                // as Shared::law builds the geometry
                let r = l.r2[k].sqrt();
                let d = Vec3::new(l.dx[k], l.dy[k], l.dz[k]);
                let delta = l.ri[k] + l.rj[k] - r;
                let h = 0.5 * delta;
                let oi = Vec3::new(l.oix[k], l.oiy[k], l.oiz[k]);
                let oj = Vec3::new(l.ojx[k], l.ojy[k], l.ojz[k]);
                let g = PairGeom {
                    n: d * (1.0 / r),
                    delta,
                    vr: Vec3::new(l.vx[k], l.vy[k], l.vz[k]),
                    spin: if R { oi * (l.ri[k] - h) + oj * (l.rj[k] - h) } else { Vec3::ZERO },
                    meff: l.meff[k],
                    dashpot: l.dashpot[k],
                };
                (g, Vec3::new(l.sx[k], l.sy[k], l.sz[k]))
            })
            .collect();
        law_lanes::<F, R, E, C>(&c, &mut l, dt);
        let same = |a: Vec3, b: Vec3| a.to_array().map(f64::to_bits) == b.to_array().map(f64::to_bits);
        let mut sliding = 0;
        for (k, (g, xi0)) in inputs.into_iter().enumerate() {
            let mut xi = xi0;
            let (o, slides) = hooke_silbert::<F, E>(&c, &g, &mut xi, dt);
            assert_eq!(slides, l.sliding[k] > 0.5, "lane {k}");
            // the overlap statistic (what the force pass reports, of every lane: δ · max(0.5/R_i, 0.5/R_j))
            let (ri, rj) = (l.ri[k], l.rj[k]);
            assert_eq!((g.delta * (0.5 / ri).max(0.5 / rj)).to_bits(), l.ov[k].to_bits(), "lane {k} overlap statistic");
            sliding += slides as usize;
            if slides && !C {
                continue; // left to the scalar law
            }
            let lo = l.out(k);
            assert!(same(o.force, lo.force), "lane {k} force {:?} {:?}", o.force, lo.force);
            assert!(same(o.torque_arm, lo.torque_arm), "lane {k} torque arm");
            assert_eq!(o.half_delta.to_bits(), lo.half_delta.to_bits(), "lane {k}");
            assert_eq!(o.dissipated.to_bits(), lo.dissipated.to_bits(), "lane {k}");
            // the torques as the force pass computes them from the output, and the new spring
            if F {
                assert!(same(o.torque_arm * (ri - o.half_delta), Vec3::new(l.tix[k], l.tiy[k], l.tiz[k])), "lane {k} torque on i");
                assert!(same(o.torque_arm * (rj - o.half_delta), Vec3::new(l.tjx[k], l.tjy[k], l.tjz[k])), "lane {k} torque on j");
                assert!(same(xi, Vec3::new(l.sx[k], l.sy[k], l.sz[k])), "lane {k} spring");
            }
        }
        sliding
    }

    #[test]
    fn lanes_give_the_bits_of_the_scalar_law() {
        for seed in [5, 6, 7] {
            let sliding = compare::<true, true, true, true>(seed);
            assert!(sliding > 0 && sliding < CAP, "both kinds of lanes should be tested ({sliding} slide)");
            compare::<true, true, true, false>(seed);
            compare::<true, true, false, true>(seed);
            compare::<true, false, true, true>(seed);
            compare::<true, false, false, false>(seed);
            assert_eq!(compare::<false, false, true, true>(seed), 0, "no friction, no sliding");
            compare::<false, false, false, false>(seed);
        }
    }
}
