//! The Hooke–Silbert contact law (Silbert et al. 2001), term by term as LAMMPS
//! `pair gran/hooke/history`:
//!
//! F_ij = k_n δ n_ij − m_eff γ_n v_n − (k_t ξ + m_eff γ_t v_t)
//!
//! with δ the overlap, n_ij = (r_i − r_j)/|r_i − r_j|, ξ the tangential spring (integral of the
//! relative tangential velocity at the contact point, projected onto the tangent plane every
//! step) and the Coulomb cap |F_t| ≤ μ |F_n| enforced by rescaling ξ. The normal damping is given
//! by the restitution coefficient e of a binary collision instead of γ_n (see [`damping_factor`]).
//!
//! One deliberate difference from `gran/hooke/history`: the lever arm of the tangential force
//! (in the torque and in the contact-point velocity) is the distance to the contact point,
//! R − δ/2, as in LAMMPS's newer `pair granular`, instead of R. The two arms then add up to
//! |r_ij|, so angular momentum is conserved to round-off and the tangential force dissipates
//! exactly F_t·v_slip; the difference to R is of relative order δ/d ~ 1e-3.

use crate::error::{invalid, Result};
use crate::math::Vec3;

/// Parameters of one contact class (grain–grain or grain–body). Units: m = d = 1, k_d = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness k_n. Default 2000 (review §2a).
    pub kn: f64,
    /// Tangential stiffness k_t. Default 2/7 k_n — a choice, LAMMPS's default ratio.
    pub kt: f64,
    /// Normal restitution coefficient e in (0, 1]. Default 0.8 (review §2a).
    pub restitution: f64,
    /// Tangential damping γ_t (per unit effective mass). Default 0 (review §2a).
    pub gamma_t: f64,
    /// Coulomb friction coefficient μ ≥ 0. Default 0.2 (review §2a).
    pub mu: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            kn: 2000.0,
            kt: 2000.0 * 2.0 / 7.0,
            restitution: 0.8,
            gamma_t: 0.0,
            mu: 0.2,
        }
    }
}

/// c(e) such that the normal dashpot m_eff γ_n equals c(e)·sqrt(k_n m_eff) for restitution e.
///
/// From e = exp(−γ_n t_c/2) and t_c = π / sqrt(k_n/m_eff − γ_n²/4):
/// γ_n = −2 ln e · ω₀ / sqrt(π² + ln² e), with ω₀ = sqrt(k_n/m_eff).
/// Choice: every contact keeps its e (γ_n follows the contact's m_eff), so a grain bouncing on
/// a plate has exactly the restitution the user asked for.
pub fn damping_factor(restitution: f64) -> f64 {
    let l = restitution.ln();
    -2.0 * l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

/// γ_n (per unit mass, LAMMPS's `gamma_n`) for stiffness `kn`, effective mass `meff`, restitution `e`.
pub fn gamma_n(kn: f64, meff: f64, e: f64) -> f64 {
    damping_factor(e) * (kn / meff).sqrt()
}

/// Contact duration t_c = π / sqrt(k_n/m_eff − γ_n²/4) of a binary collision.
pub fn contact_time(kn: f64, meff: f64, e: f64) -> f64 {
    let g = gamma_n(kn, meff, e);
    std::f64::consts::PI / (kn / meff - 0.25 * g * g).sqrt()
}

impl ContactParams {
    /// Check the values; `class` names the contact class in the message ("grain_grain" ...).
    pub fn validate(&self, class: &str) -> Result<()> {
        let name = |f: &str| format!("{class}.{f}");
        if !(self.kn.is_finite() && self.kn > 0.0) {
            return Err(invalid(
                &name("kn"),
                format!("must be a finite number > 0, got {}", self.kn),
            ));
        }
        if !(self.kt.is_finite() && self.kt >= 0.0) {
            return Err(invalid(
                &name("kt"),
                format!("must be a finite number >= 0, got {}", self.kt),
            ));
        }
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(invalid(
                &name("restitution"),
                format!(
                    "must lie in (0, 1], got {}; use 1 for elastic contacts",
                    self.restitution
                ),
            ));
        }
        if !(self.gamma_t.is_finite() && self.gamma_t >= 0.0) {
            return Err(invalid(
                &name("gamma_t"),
                format!("must be >= 0, got {}", self.gamma_t),
            ));
        }
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(invalid(
                &name("mu"),
                format!("must be a finite number >= 0, got {}", self.mu),
            ));
        }
        if self.mu > 0.0 && self.kt == 0.0 {
            return Err(invalid(
                &name("kt"),
                "is 0 while mu > 0: give kt > 0 (e.g. 2/7 kn) or set mu = 0",
            ));
        }
        Ok(())
    }

    /// Whether this class produces tangential forces at all.
    pub fn frictional(&self) -> bool {
        self.mu > 0.0
    }
}

/// Per-class constants the kernel needs, derived once.
#[derive(Debug, Clone, Copy)]
pub struct ContactConsts {
    pub kn: f64,
    pub kt: f64,
    /// c(e) of [`damping_factor`].
    pub damp: f64,
    pub gamma_t: f64,
    pub mu: f64,
}

impl From<&ContactParams> for ContactConsts {
    fn from(p: &ContactParams) -> Self {
        ContactConsts {
            kn: p.kn,
            kt: p.kt,
            damp: damping_factor(p.restitution),
            gamma_t: p.gamma_t,
            mu: p.mu,
        }
    }
}

/// What one pair contributes.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairOut {
    /// Force on i (the force on j is its negative).
    pub force: Vec3,
    /// −n × F_t: the torque on i is (R_i − δ/2) times this, on j (R_j − δ/2) times this.
    pub torque_arm: Vec3,
    /// δ/2, the distance from each surface to the contact point.
    pub half_delta: f64,
    /// Energy dissipated by this contact during the step (only when energy is tracked):
    /// normal dashpot m_eff γ_n v_n² dt plus tangential −½(F_t,old + F_t)·v_t dt − Δ(½ k_t |ξ|²).
    pub dissipated: f64,
}

/// Kinematics of one touching pair, precomputed by the caller.
pub struct PairGeom {
    /// Unit normal from j to i.
    pub n: Vec3,
    /// Overlap δ > 0.
    pub delta: f64,
    /// v_i − v_j.
    pub vr: Vec3,
    /// a_i ω_i + a_j ω_j with the lever arms a = R − δ/2 to the contact point (zero when
    /// rotations are off).
    pub spin: Vec3,
    /// Effective mass 1/(1/m_i + 1/m_j) (for an immovable body 1/m_j = 0).
    pub meff: f64,
    /// The normal dashpot m_eff γ_n = c(e)·sqrt(k_n m_eff) of this pair.
    pub dashpot: f64,
}

/// Evaluate the contact law for a touching pair. `xi` is the tangential spring, updated in place
/// (it must be zero at the first step of a contact). `FRICTION` false: normal force only.
/// `ENERGY` true also books the energy dissipated. Returns the pair output and whether the
/// contact slides (Coulomb cap active).
#[inline(always)]
pub fn hooke_silbert<const FRICTION: bool, const ENERGY: bool>(
    c: &ContactConsts,
    g: &PairGeom,
    xi: &mut Vec3,
    dt: f64,
) -> (PairOut, bool) {
    let vn_s = g.vr.dot(g.n);
    let dashpot = g.dashpot;
    let fn_mag = c.kn * g.delta - dashpot * vn_s;
    let f_normal = g.n * fn_mag;
    let diss_n = if ENERGY {
        dashpot * vn_s * vn_s * dt
    } else {
        0.0
    };
    if !FRICTION {
        return (
            PairOut {
                force: f_normal,
                torque_arm: Vec3::ZERO,
                half_delta: 0.0,
                dissipated: diss_n,
            },
            false,
        );
    }
    // relative velocity of the surfaces at the contact point, tangential part
    let vt = g.vr - g.n * vn_s - g.spin.cross(g.n);
    // spring update, then projection onto the current tangent plane (as LAMMPS)
    let mut s = *xi + vt * dt;
    s -= g.n * s.dot(g.n);
    let damp_t = g.meff * c.gamma_t;
    let mut ft = -(s * c.kt + vt * damp_t);
    let cap = c.mu * fn_mag.abs();
    // |F_t| > μ|F_n|, compared squared (no square root for the sticking majority)
    let sliding = ft.length_squared() > cap * cap;
    if sliding {
        if s != Vec3::ZERO {
            // rescale so that |k_t ξ + m_eff γ_t v_t| = μ|F_n| (LAMMPS's formula)
            let ratio = cap / ft.length();
            let dv = if c.kt > 0.0 {
                vt * (damp_t / c.kt)
            } else {
                Vec3::ZERO
            };
            s = (s + dv) * ratio - dv;
            ft *= ratio;
        } else {
            ft = Vec3::ZERO;
        }
    }
    let dissipated = if ENERGY {
        // work of the tangential force on the slip over the step by the trapezoid rule (the
        // previous force is −k_t ξ_old), minus the change of the spring's energy: zero for a
        // sticking spring, the Coulomb loss when sliding, the dashpot's loss with γ_t
        let work = -0.5 * (ft - *xi * c.kt).dot(vt) * dt;
        diss_n + work - 0.5 * c.kt * (s.length_squared() - xi.length_squared())
    } else {
        0.0
    };
    *xi = s;
    (
        PairOut {
            force: f_normal + ft,
            torque_arm: -g.n.cross(ft),
            half_delta: 0.5 * g.delta,
            dissipated,
        },
        sliding,
    )
}

/// Lanes of the batched kernel: structure-of-arrays inputs and outputs of up to [`LANES`]
/// touching pairs, so that the law runs as one straight, branch-free loop the compiler turns
/// into SIMD. Every lane computes exactly the operations of [`hooke_silbert`] in the same
/// order, so both give the same bits (tested); the few sliding lanes are redone by
/// [`hooke_silbert`] itself after the loop.
#[derive(Debug, Clone)]
pub struct Lanes {
    pub len: usize,
    // inputs: separation d = r_i − r_j (minimum image), |d|², radii
    pub dx: [f64; LANES],
    pub dy: [f64; LANES],
    pub dz: [f64; LANES],
    pub r2: [f64; LANES],
    pub ri: [f64; LANES],
    pub rj: [f64; LANES],
    /// v_i − v_j
    pub vx: [f64; LANES],
    pub vy: [f64; LANES],
    pub vz: [f64; LANES],
    /// ω_i and ω_j (zero when rotations are off)
    pub oix: [f64; LANES],
    pub oiy: [f64; LANES],
    pub oiz: [f64; LANES],
    pub ojx: [f64; LANES],
    pub ojy: [f64; LANES],
    pub ojz: [f64; LANES],
    pub meff: [f64; LANES],
    pub dashpot: [f64; LANES],
    /// 1.0 for a grain–body pair (its class constants), 0.0 for grain–grain
    pub body: [f64; LANES],
    /// tangential spring ξ before the step
    pub sx: [f64; LANES],
    pub sy: [f64; LANES],
    pub sz: [f64; LANES],
    // outputs: the spring after the step
    pub nsx: [f64; LANES],
    pub nsy: [f64; LANES],
    pub nsz: [f64; LANES],
    // outputs
    pub fx: [f64; LANES],
    pub fy: [f64; LANES],
    pub fz: [f64; LANES],
    /// −n × F_t (see [`PairOut::torque_arm`])
    pub ax: [f64; LANES],
    pub ay: [f64; LANES],
    pub az: [f64; LANES],
    pub half_delta: [f64; LANES],
    pub dissipated: [f64; LANES],
    /// 1.0 where the Coulomb cap is active
    pub sliding: [f64; LANES],
    /// δ / (2 min(R_i, R_j)): overlap in diameters of the smaller sphere
    pub overlap: [f64; LANES],
}

/// Lanes per batch: the arrays of one batch (~31 × 8 B × LANES) stay in the L1 cache.
pub const LANES: usize = 64;

impl Default for Lanes {
    fn default() -> Self {
        let z = [0.0; LANES];
        Lanes {
            len: 0,
            dx: z, dy: z, dz: z, r2: z, ri: z, rj: z,
            vx: z, vy: z, vz: z,
            oix: z, oiy: z, oiz: z, ojx: z, ojy: z, ojz: z,
            meff: z, dashpot: z, body: z,
            sx: z, sy: z, sz: z, nsx: z, nsy: z, nsz: z,
            fx: z, fy: z, fz: z, ax: z, ay: z, az: z,
            half_delta: z, dissipated: z, sliding: z, overlap: z,
        }
    }
}

impl Lanes {
    /// Lane k as the scalar kernel's output.
    #[inline(always)]
    pub fn out(&self, k: usize) -> PairOut {
        PairOut {
            force: Vec3::new(self.fx[k], self.fy[k], self.fz[k]),
            torque_arm: Vec3::new(self.ax[k], self.ay[k], self.az[k]),
            half_delta: self.half_delta[k],
            dissipated: self.dissipated[k],
        }
    }

    /// Lane k's tangential spring after the step.
    #[inline(always)]
    pub fn spring(&self, k: usize) -> Vec3 {
        Vec3::new(self.nsx[k], self.nsy[k], self.nsz[k])
    }

    /// Lane k's geometry as the scalar kernel takes it.
    #[inline(always)]
    pub fn geom<const ROTATION: bool>(&self, k: usize) -> PairGeom {
        let r = self.r2[k].sqrt();
        let inv_r = 1.0 / r;
        let delta = (self.ri[k] + self.rj[k]) - r;
        let h = 0.5 * delta;
        let spin = if ROTATION {
            Vec3::new(self.oix[k], self.oiy[k], self.oiz[k]) * (self.ri[k] - h)
                + Vec3::new(self.ojx[k], self.ojy[k], self.ojz[k]) * (self.rj[k] - h)
        } else {
            Vec3::ZERO
        };
        PairGeom {
            n: Vec3::new(self.dx[k] * inv_r, self.dy[k] * inv_r, self.dz[k] * inv_r),
            delta,
            vr: Vec3::new(self.vx[k], self.vy[k], self.vz[k]),
            spin,
            meff: self.meff[k],
            dashpot: self.dashpot[k],
        }
    }
}

/// The law on the first `l.len` lanes (`gg`/`gb`: grain–grain and grain–body constants).
/// The geometry is n = d · (1/r), δ = (R_i + R_j) − r, as [`Lanes::geom`].
#[inline(always)]
pub fn hooke_silbert_lanes<const FRICTION: bool, const ROTATION: bool, const ENERGY: bool>(
    gg: &ContactConsts,
    gb: &ContactConsts,
    l: &mut Lanes,
    dt: f64,
) {
    let n = l.len;
    {
        let (dx, dy, dz, r2, ri, rj) = (&l.dx[..n], &l.dy[..n], &l.dz[..n], &l.r2[..n], &l.ri[..n], &l.rj[..n]);
        let (vx, vy, vz) = (&l.vx[..n], &l.vy[..n], &l.vz[..n]);
        let (oix, oiy, oiz) = (&l.oix[..n], &l.oiy[..n], &l.oiz[..n]);
        let (ojx, ojy, ojz) = (&l.ojx[..n], &l.ojy[..n], &l.ojz[..n]);
        let (meff, dashpot, body) = (&l.meff[..n], &l.dashpot[..n], &l.body[..n]);
        let (sx, sy, sz) = (&l.sx[..n], &l.sy[..n], &l.sz[..n]);
        let (nsx, nsy, nsz) = (&mut l.nsx[..n], &mut l.nsy[..n], &mut l.nsz[..n]);
        let (fx, fy, fz) = (&mut l.fx[..n], &mut l.fy[..n], &mut l.fz[..n]);
        let (ax, ay, az) = (&mut l.ax[..n], &mut l.ay[..n], &mut l.az[..n]);
        let (hd, diss, slide) = (&mut l.half_delta[..n], &mut l.dissipated[..n], &mut l.sliding[..n]);
        let ovl = &mut l.overlap[..n];
        for k in 0..n {
            let b = body[k] > 0.5;
            let sel = |x: f64, y: f64| if b { y } else { x };
            let (kn, kt, gamma_t, mu) = (sel(gg.kn, gb.kn), sel(gg.kt, gb.kt), sel(gg.gamma_t, gb.gamma_t), sel(gg.mu, gb.mu));
            let r = r2[k].sqrt();
            let inv_r = 1.0 / r;
            let (nx, ny, nz) = (dx[k] * inv_r, dy[k] * inv_r, dz[k] * inv_r);
            let delta = (ri[k] + rj[k]) - r;
            let h = 0.5 * delta;
            ovl[k] = delta / (2.0 * ri[k].min(rj[k]));
            let (spx, spy, spz) = if ROTATION {
                let (ai, aj) = (ri[k] - h, rj[k] - h);
                (oix[k] * ai + ojx[k] * aj, oiy[k] * ai + ojy[k] * aj, oiz[k] * ai + ojz[k] * aj)
            } else {
                (0.0, 0.0, 0.0)
            };
            let (wx, wy, wz) = (vx[k], vy[k], vz[k]);
            let vn_s = wx * nx + wy * ny + wz * nz;
            let dp = dashpot[k];
            let fn_mag = kn * delta - dp * vn_s;
            let (fnx, fny, fnz) = (nx * fn_mag, ny * fn_mag, nz * fn_mag);
            let diss_n = if ENERGY { dp * vn_s * vn_s * dt } else { 0.0 };
            hd[k] = 0.5 * delta;
            if !FRICTION {
                fx[k] = fnx;
                fy[k] = fny;
                fz[k] = fnz;
                ax[k] = 0.0;
                ay[k] = 0.0;
                az[k] = 0.0;
                hd[k] = 0.0;
                diss[k] = diss_n;
                slide[k] = 0.0;
                continue;
            }
            // vt = vr − n vn − spin × n
            let (cx, cy, cz) = (spy * nz - ny * spz, spz * nx - nz * spx, spx * ny - nx * spy);
            let (vtx, vty, vtz) = ((wx - nx * vn_s) - cx, (wy - ny * vn_s) - cy, (wz - nz * vn_s) - cz);
            let (x0, y0, z0) = (sx[k], sy[k], sz[k]);
            let (mut qx, mut qy, mut qz) = (x0 + vtx * dt, y0 + vty * dt, z0 + vtz * dt);
            let sn = qx * nx + qy * ny + qz * nz;
            qx -= nx * sn;
            qy -= ny * sn;
            qz -= nz * sn;
            let damp_t = meff[k] * gamma_t;
            let (tx, ty, tz) = (-(qx * kt + vtx * damp_t), -(qy * kt + vty * damp_t), -(qz * kt + vtz * damp_t));
            let cap = mu * fn_mag.abs();
            // sliding lanes are redone below; here every lane sticks
            slide[k] = if tx * tx + ty * ty + tz * tz > cap * cap { 1.0 } else { 0.0 };
            diss[k] = if ENERGY {
                let (ux, uy, uz) = (tx - x0 * kt, ty - y0 * kt, tz - z0 * kt);
                let work = -0.5 * (ux * vtx + uy * vty + uz * vtz) * dt;
                diss_n + work - 0.5 * kt * ((qx * qx + qy * qy + qz * qz) - (x0 * x0 + y0 * y0 + z0 * z0))
            } else {
                0.0
            };
            nsx[k] = qx;
            nsy[k] = qy;
            nsz[k] = qz;
            fx[k] = fnx + tx;
            fy[k] = fny + ty;
            fz[k] = fnz + tz;
            ax[k] = -(ny * tz - ty * nz);
            ay[k] = -(nz * tx - tz * nx);
            az[k] = -(nx * ty - tx * ny);
        }
    }
    if FRICTION {
        for k in 0..n {
            if l.sliding[k] > 0.5 {
                let c = if l.body[k] > 0.5 { gb } else { gg };
                let mut xi = Vec3::new(l.sx[k], l.sy[k], l.sz[k]);
                let (o, _) = hooke_silbert::<true, ENERGY>(c, &l.geom::<ROTATION>(k), &mut xi, dt);
                (l.nsx[k], l.nsy[k], l.nsz[k]) = (xi.x, xi.y, xi.z);
                (l.fx[k], l.fy[k], l.fz[k]) = (o.force.x, o.force.y, o.force.z);
                (l.ax[k], l.ay[k], l.az[k]) = (o.torque_arm.x, o.torque_arm.y, o.torque_arm.z);
                l.dissipated[k] = o.dissipated;
            }
        }
    }
}

/// Instruction sets the batched kernel is compiled for; the widest one the CPU has is used.
/// All give the same bits: the same IEEE operations in the same order, only more lanes at a
/// time (Rust never fuses a multiply and an add on its own).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Simd {
    Portable,
    Avx2,
    Avx512,
}

impl Simd {
    /// The widest level this CPU supports.
    pub fn detect() -> Simd {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Simd::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Simd::Avx2;
            }
        }
        Simd::Portable
    }

    /// Whether this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            Simd::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// [`hooke_silbert_lanes`] compiled for `simd` (which must be [`Simd::available`]).
pub fn hooke_silbert_lanes_on<const FRICTION: bool, const ROTATION: bool, const ENERGY: bool>(
    simd: Simd,
    gg: &ContactConsts,
    gb: &ContactConsts,
    l: &mut Lanes,
    dt: f64,
) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2<const F: bool, const R: bool, const E: bool>(gg: &ContactConsts, gb: &ContactConsts, l: &mut Lanes, dt: f64) {
            hooke_silbert_lanes::<F, R, E>(gg, gb, l, dt)
        }
        #[target_feature(enable = "avx512f")]
        unsafe fn avx512<const F: bool, const R: bool, const E: bool>(gg: &ContactConsts, gb: &ContactConsts, l: &mut Lanes, dt: f64) {
            hooke_silbert_lanes::<F, R, E>(gg, gb, l, dt)
        }
        assert!(simd.available(), "{simd:?} is not supported by this CPU");
        match simd {
            // SAFETY: the CPU supports the instruction set (checked above)
            Simd::Avx512 => return unsafe { avx512::<FRICTION, ROTATION, ENERGY>(gg, gb, l, dt) },
            Simd::Avx2 => return unsafe { avx2::<FRICTION, ROTATION, ENERGY>(gg, gb, l, dt) },
            Simd::Portable => {}
        }
    }
    hooke_silbert_lanes::<FRICTION, ROTATION, ENERGY>(gg, gb, l, dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_matches_model_md_values() {
        // MODEL.md §1: e = 0.8, k_n = 2000, grain-grain (m_eff = 1/2): γ_n ≈ 8.96, t_c ≈ 0.0498
        let g = gamma_n(2000.0, 0.5, 0.8);
        assert!((g - 8.96).abs() < 0.01, "gamma_n = {g}");
        let tc = contact_time(2000.0, 0.5, 0.8);
        assert!((tc - 0.0498).abs() < 1e-4, "t_c = {tc}");
        assert_eq!(damping_factor(1.0), 0.0);
    }

    #[test]
    fn validation_names_parameter() {
        let p = ContactParams {
            restitution: 1.5,
            ..Default::default()
        };
        let e = p.validate("grain_grain").unwrap_err().to_string();
        assert!(e.contains("grain_grain.restitution"), "{e}");
    }
}
