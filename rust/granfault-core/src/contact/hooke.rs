//! The Hooke–Silbert contact law (Silbert et al. 2001), term by term as LAMMPS
//! `pair gran/hooke/history`:
//!
//! F_ij = k_n δ n_ij − m_eff γ_n v_n − (k_t ξ + m_eff γ_t v_t)
//!
//! with δ the overlap, n_ij = (r_i − r_j)/|r_i − r_j|, ξ the tangential spring (integral of the
//! relative tangential velocity at the contact point, projected onto the tangent plane every
//! step) and the Coulomb cap |F_t| ≤ μ |F_n| enforced by rescaling ξ. The normal dashpot is
//! m_eff γ_n = c(e)·sqrt(k_n m_eff) ([`dashpot`], from the restitution e).
//!
//! One deliberate difference from `gran/hooke/history`: the lever arm of the tangential force
//! (in the torque and in the contact-point velocity) is the distance to the contact point,
//! R − δ/2, as in LAMMPS's newer `pair granular`, instead of R. The two arms then add up to
//! |r_ij|, so angular momentum is conserved to round-off and the tangential force dissipates
//! exactly F_t·v_slip; the difference to R is of relative order δ/d ~ 1e-3.
//!
//! Two forms with the same bits: [`hooke_silbert`] on one pair, [`law_lanes`] on lanes (every
//! lane performs exactly the IEEE operations of the scalar form and of the pair geometry
//! before it, in the same order; the unit test below compares them).
//!
//! Both forms are the kernel of the Hertz–Mindlin law too (`HERTZ = true`, [`super::hertz`]):
//! LAMMPS's `gran/hertz/history` multiplies every term of this force by sqrt(δ R*) and keeps
//! γ_n per unit mass. With `HERTZ = false` that factor is exactly 1 and the dashpot is
//! c(e)·sqrt(k_n m_eff), so the Hooke–Silbert bits are those of the kernel before the Hertzian
//! law existed (x·1 = x in IEEE arithmetic).

use super::lanes::Lanes;
use super::{
    contact_time, gamma_n, ContactConsts, ContactParams, Law, LawScales, PairGeom, PairOut,
};
use crate::math::Vec3;

/// The Hooke–Silbert law as a [`Law`]; `ONSET`: with the onset scheme's normal force in the
/// first and last step of a contact ([`onset_normal`], [`crate::scheme::Scheme::Onset`]).
pub(crate) struct HookeSilbert<const ONSET: bool>;

impl<const ONSET: bool> Law for HookeSilbert<ONSET> {
    #[inline(always)]
    fn pair<const FRICTION: bool, const ENERGY: bool>(
        c: &ContactConsts,
        g: &PairGeom,
        xi: &mut Vec3,
        dt: f64,
    ) -> (PairOut, bool) {
        spring_dashpot::<FRICTION, ENERGY, false, ONSET>(c, g, xi, dt)
    }

    #[inline(always)]
    fn lanes<const F: bool, const R: bool, const E: bool, const CAP_HERE: bool>(
        c: &ContactConsts,
        l: &mut Lanes,
        dt: f64,
        width: usize,
    ) {
        law_lanes::<F, R, E, CAP_HERE, false, ONSET>(c, l, dt, width)
    }

    /// ½ k_n δ² + ½ k_t |ξ|².
    fn add_elastic_energy(
        mut acc: f64,
        c: &ContactConsts,
        delta: f64,
        _reff: f64,
        xi: Vec3,
        friction: bool,
    ) -> f64 {
        acc += 0.5 * c.kn * delta * delta;
        if friction {
            acc += 0.5 * c.kt * xi.length_squared();
        }
        acc
    }

    fn scales(p: &ContactParams, meff: f64, _reff: f64) -> LawScales {
        LawScales {
            t_c: contact_time(p.kn, meff, p.restitution),
            t_0: std::f64::consts::PI * (meff / p.kn).sqrt(),
            gamma_n: gamma_n(p.kn, meff, p.restitution),
        }
    }
}

/// The normal dashpot m_eff γ_n = c(e)·sqrt(k_n m_eff) of a pair with effective mass `meff`
/// (both forms of the law compute it with this expression, so with the same rounding).
#[inline(always)]
pub fn dashpot(c: &ContactConsts, meff: f64) -> f64 {
    c.damp * (c.kn * meff).sqrt()
}

/// Evaluate the Hooke–Silbert law for a touching pair. `xi` is the tangential spring, updated
/// in place (it must be zero at the first step of a contact). `FRICTION` false: normal force
/// only. `ENERGY` true also books the energy dissipated. Returns the pair output and whether the
/// contact slides (Coulomb cap active).
#[inline(always)]
pub fn hooke_silbert<const FRICTION: bool, const ENERGY: bool>(
    c: &ContactConsts,
    g: &PairGeom,
    xi: &mut Vec3,
    dt: f64,
) -> (PairOut, bool) {
    spring_dashpot::<FRICTION, ENERGY, false, false>(c, g, xi, dt)
}

/// The Hertzian factor sqrt(δ R*) with R* = R_i R_j/(R_i + R_j) (1 for the linear law), and the
/// normal dashpot m_eff γ_n of the law (both forms compute them with these expressions).
#[inline(always)]
pub(crate) fn factor_and_dashpot<const HERTZ: bool>(
    c: &ContactConsts,
    delta: f64,
    (ri, rj): (f64, f64),
    meff: f64,
) -> (f64, f64) {
    if HERTZ {
        ((delta * (ri * rj / (ri + rj))).sqrt(), meff * c.damp)
    } else {
        (1.0, dashpot(c, meff))
    }
}

/// The normal force: the linear law's as it is (it may pull at the end of a damped contact, as
/// LAMMPS's `gran/hooke/history`); the Hertzian one clamped at zero, no pull (as
/// `gran/hertz/history`: `if (ccel < 0.0) ccel = 0.0`).
#[inline(always)]
pub(crate) fn normal_force<const HERTZ: bool>(f: f64) -> f64 {
    if HERTZ && f < 0.0 {
        0.0
    } else {
        f
    }
}

/// The onset scheme's normal force ([`crate::scheme::Scheme::Onset`]) of a linear contact with
/// overlap `delta` > 0, normal velocity `vn_s` = (v_i − v_j)·n (the half-step velocity: the
/// mean over the last step, negative while the grains approach), dashpot `dashpot` = m_eff γ_n,
/// effective mass `meff`, and Verlet's force `f` = k_n δ − m_eff γ_n v_n; returns the force and
/// the weight φ of its dashpot term (what the energy books multiply the dashpot's loss by).
///
/// The kick of step n stands for the force over [t_n − dt/2, t_n + dt/2]. With the overlap
/// linear in time, δ(t) = δ + v (t − t_n):
/// - first step of a contact (approaching, δ < w dt with w = −v_n: the pair did not touch at
///   the last step, exactly so along the normal): the contact began δ/w before t_n, and the kick
///   carries the impulse since then, k_n δ²/(2w) + m_eff γ_n δ, plus Verlet's for the half
///   step after t_n;
/// - last step (separating; w = v_n + dt f/m_eff, the pair's own next half-step speed, and the
///   pair does not touch at the next step, δ < w dt, also after this step's kick): the contact
///   ends δ/w after t_n; the kick carries Verlet's impulse for the half step before t_n plus the
///   impulse until the end, k_n δ²/(2w) − m_eff γ_n δ (the dashpot pulls at the end, as in
///   LAMMPS).
///
/// So F = k_n δ (½ + ½τ) − m_eff γ_n v_n (½ + τ), τ = δ/(w dt) < 1, and Verlet's f otherwise.
/// A last step whose next overlap the pair's own speed cannot tell (the other contacts of the
/// grains change it) is the one approximation: when it is misjudged, the impulse of half a
/// step of the end is missed or counted twice (as every step in Verlet).
#[inline(always)]
pub(crate) fn onset_normal(
    kn: f64,
    (dashpot, meff): (f64, f64),
    delta: f64,
    vn_s: f64,
    dt: f64,
    f: f64,
) -> (f64, f64) {
    let approach = vn_s < 0.0;
    let w = if approach {
        -vn_s
    } else {
        vn_s + dt * f / meff
    };
    let tau = delta / (w * dt);
    let phi = 0.5 + tau;
    let edge_f = kn * (delta * (0.5 + 0.5 * tau)) - dashpot * vn_s * phi;
    // a last step only if the pair still does not touch after the kick by this force
    let ends = delta < (vn_s + dt * edge_f / meff) * dt;
    let edge = w > 0.0 && tau < 1.0 && (approach || ends);
    if edge {
        (edge_f, phi)
    } else {
        (f, 1.0)
    }
}

/// Energy the normal force dissipated this step: the linear law's dashpot m_eff γ_n v_n² dt;
/// for the Hertzian law (F_elastic − F_n) v_n dt with F_elastic = sqrt(δR*) k_n δ, which is its
/// dashpot's loss while the force pushes and the released elastic energy while it is clamped.
#[inline(always)]
pub(crate) fn normal_loss<const HERTZ: bool>(
    c: &ContactConsts,
    delta: f64,
    poly: f64,
    (dashpot, vn_s, fn_mag): (f64, f64, f64),
    dt: f64,
) -> f64 {
    if HERTZ {
        (c.kn * delta * poly - fn_mag) * vn_s * dt
    } else {
        dashpot * vn_s * vn_s * dt
    }
}

/// The kernel of both laws on one pair (see the module docstring): [`hooke_silbert`] with
/// `HERTZ = false`, [`super::hertz::hertz_mindlin`] with `HERTZ = true`; `ONSET` (linear law
/// only): the normal force of [`onset_normal`].
#[inline(always)]
pub(crate) fn spring_dashpot<
    const FRICTION: bool,
    const ENERGY: bool,
    const HERTZ: bool,
    const ONSET: bool,
>(
    c: &ContactConsts,
    g: &PairGeom,
    xi: &mut Vec3,
    dt: f64,
) -> (PairOut, bool) {
    let vn_s = g.vr.dot(g.n);
    let (poly, dashpot) = factor_and_dashpot::<HERTZ>(c, g.delta, (g.ri, g.rj), g.meff);
    let verlet = normal_force::<HERTZ>((c.kn * g.delta - dashpot * vn_s) * poly);
    let (fn_mag, phi) = if ONSET {
        onset_normal(c.kn, (dashpot, g.meff), g.delta, vn_s, dt, verlet)
    } else {
        (verlet, 1.0)
    };
    let f_normal = g.n * fn_mag;
    let diss_n = if ENERGY {
        let d = normal_loss::<HERTZ>(c, g.delta, poly, (dashpot, vn_s, fn_mag), dt);
        if ONSET {
            d * phi
        } else {
            d
        }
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
    let mut ft = -(s * c.kt + vt * damp_t) * poly;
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
        // sticking spring, the Coulomb loss when sliding, the dashpot's loss with γ_t (a
        // Hertzian spring k_t sqrt(δR*) is taken at this step's δ on both ends)
        let ktp = c.kt * poly;
        let work = -0.5 * (ft - *xi * ktp).dot(vt) * dt;
        diss_n + work - 0.5 * ktp * (s.length_squared() - xi.length_squared())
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

/// The kernel on the lanes (one contact class, constants `c`): the outputs, the new spring and
/// the `sliding` flag of every lane. Term by term as the pass's pair geometry and
/// [`spring_dashpot`] (the same expressions, so the same rounding); `HERTZ` as there.
// One function on purpose (~140 lines): the lane form is one branch-free loop that the
// compiler vectorises; split, its parts would store and reload every lane's intermediates.
#[inline(always)]
pub(crate) fn law_lanes<
    const F: bool,
    const R: bool,
    const E: bool,
    const CAP_HERE: bool,
    const HERTZ: bool,
    const ONSET: bool,
>(
    c: &ContactConsts,
    l: &mut Lanes,
    dt: f64,
    width: usize,
) {
    let n = super::lanes::whole_vectors(l.n, width);
    let (kn, kt, gamma_t, mu) = (c.kn, c.kt, c.gamma_t, c.mu);
    // every array cut to n first, so that the loop has no bounds checks and vectorises
    let (dx, dy, dz, r2) = (&l.dx[..n], &l.dy[..n], &l.dz[..n], &l.r2[..n]);
    let (rad_i, rad_j) = (&l.ri[..n], &l.rj[..n]);
    let (vx, vy, vz) = (&l.vx[..n], &l.vy[..n], &l.vz[..n]);
    let (oix, oiy, oiz) = (&l.oix[..n], &l.oiy[..n], &l.oiz[..n]);
    let (ojx, ojy, ojz) = (&l.ojx[..n], &l.ojy[..n], &l.ojz[..n]);
    let meff = &l.meff[..n];
    let (sx, sy, sz) = (&mut l.sx[..n], &mut l.sy[..n], &mut l.sz[..n]);
    let (fx, fy, fz) = (&mut l.fx[..n], &mut l.fy[..n], &mut l.fz[..n]);
    let (ax, ay, az) = (&mut l.ax[..n], &mut l.ay[..n], &mut l.az[..n]);
    let (hd, diss) = (&mut l.half_delta[..n], &mut l.dissipated[..n]);
    let (tix, tiy, tiz) = (&mut l.tix[..n], &mut l.tiy[..n], &mut l.tiz[..n]);
    let (tjx, tjy, tjz) = (&mut l.tjx[..n], &mut l.tjy[..n], &mut l.tjz[..n]);
    let ov = &mut l.ov[..n];
    let slide = &mut l.sliding[..n];
    for k in 0..n {
        // geometry (as the pass's scalar pair geometry)
        let r = r2[k].sqrt();
        let inv_r = 1.0 / r;
        let (nx, ny, nz) = (dx[k] * inv_r, dy[k] * inv_r, dz[k] * inv_r);
        let (ri, rj) = (rad_i[k], rad_j[k]);
        let delta = ri + rj - r;
        let h = 0.5 * delta;
        let (spx, spy, spz) = if R {
            let (ai, aj) = (ri - h, rj - h);
            (
                oix[k] * ai + ojx[k] * aj,
                oiy[k] * ai + ojy[k] * aj,
                oiz[k] * ai + ojz[k] * aj,
            )
        } else {
            (0.0, 0.0, 0.0)
        };
        // spring_dashpot
        let (wx, wy, wz) = (vx[k], vy[k], vz[k]);
        let vn_s = wx * nx + wy * ny + wz * nz;
        let (poly, dashpot) = factor_and_dashpot::<HERTZ>(c, delta, (ri, rj), meff[k]);
        let verlet = normal_force::<HERTZ>((kn * delta - dashpot * vn_s) * poly);
        let (fn_mag, phi) = if ONSET {
            onset_normal(kn, (dashpot, meff[k]), delta, vn_s, dt, verlet)
        } else {
            (verlet, 1.0)
        };
        let (fnx, fny, fnz) = (nx * fn_mag, ny * fn_mag, nz * fn_mag);
        let diss_n = if E {
            let d = normal_loss::<HERTZ>(c, delta, poly, (dashpot, vn_s, fn_mag), dt);
            if ONSET {
                d * phi
            } else {
                d
            }
        } else {
            0.0
        };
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
        let (cx, cy, cz) = (
            spy * nz - ny * spz,
            spz * nx - nz * spx,
            spx * ny - nx * spy,
        );
        let (vtx, vty, vtz) = (
            (wx - nx * vn_s) - cx,
            (wy - ny * vn_s) - cy,
            (wz - nz * vn_s) - cz,
        );
        let (x0, y0, z0) = (sx[k], sy[k], sz[k]);
        let (mut qx, mut qy, mut qz) = (x0 + vtx * dt, y0 + vty * dt, z0 + vtz * dt);
        let sn = qx * nx + qy * ny + qz * nz;
        qx -= nx * sn;
        qy -= ny * sn;
        qz -= nz * sn;
        let damp_t = meff[k] * gamma_t;
        let (mut tx, mut ty, mut tz) = (
            -(qx * kt + vtx * damp_t) * poly,
            -(qy * kt + vty * damp_t) * poly,
            -(qz * kt + vtz * damp_t) * poly,
        );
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
            (qx, qy, qz) = if rescale {
                (
                    (qx + dvx) * ratio - dvx,
                    (qy + dvy) * ratio - dvy,
                    (qz + dvz) * ratio - dvz,
                )
            } else {
                (qx, qy, qz)
            };
            (tx, ty, tz) = if rescale {
                (tx * ratio, ty * ratio, tz * ratio)
            } else {
                (tx, ty, tz)
            };
            (tx, ty, tz) = if sliding && !spring {
                (0.0, 0.0, 0.0)
            } else {
                (tx, ty, tz)
            };
        }
        diss[k] = if E {
            let ktp = kt * poly;
            let (ux, uy, uz) = (tx - x0 * ktp, ty - y0 * ktp, tz - z0 * ktp);
            let work = -0.5 * (ux * vtx + uy * vty + uz * vtz) * dt;
            diss_n + work
                - 0.5 * ktp * ((qx * qx + qy * qy + qz * qz) - (x0 * x0 + y0 * y0 + z0 * z0))
        } else {
            0.0
        };
        (sx[k], sy[k], sz[k]) = (qx, qy, qz);
        (fx[k], fy[k], fz[k]) = (fnx + tx, fny + ty, fnz + tz);
        // −n × F_t, and the torques with their lever arms R − δ/2 (as the pass's torque_on)
        let arm = (
            -(ny * tz - ty * nz),
            -(nz * tx - tz * nx),
            -(nx * ty - tx * ny),
        );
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
    use crate::contact::lanes::CAP;
    use crate::contact::{ContactParams, LawKind};

    /// A small deterministic generator (no dependency).
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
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
            l.meff[k] = u(0.3, 1.0);
            let s = if k % 3 == 0 { 1e-2 } else { 1e-4 };
            (l.sx[k], l.sy[k], l.sz[k]) = (u(-s, s), u(-s, s), u(-s, s));
        }
        l
    }

    /// Lanes against the scalar geometry + kernel, bit for bit, for one variant (`H`: the
    /// Hertzian law, `O`: the onset scheme's normal force) with time step `dt`; returns how
    /// many lanes slide.
    fn compare<
        const F: bool,
        const R: bool,
        const E: bool,
        const C: bool,
        const H: bool,
        const O: bool,
    >(
        seed: u64,
        dt: f64,
    ) -> usize {
        let law = if H {
            LawKind::HertzMindlin
        } else {
            LawKind::HookeSilbert
        };
        let p = ContactParams {
            gamma_t: 0.7,
            law,
            ..Default::default()
        };
        let c = ContactConsts::new(&p, 0.5, 0.25);
        let mut l = random_lanes(seed);
        let inputs: Vec<_> = (0..CAP)
            .map(|k| {
                // as the force pass builds the geometry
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
                    spin: if R {
                        oi * (l.ri[k] - h) + oj * (l.rj[k] - h)
                    } else {
                        Vec3::ZERO
                    },
                    meff: l.meff[k],
                    ri: l.ri[k],
                    rj: l.rj[k],
                };
                (g, Vec3::new(l.sx[k], l.sy[k], l.sz[k]))
            })
            .collect();
        law_lanes::<F, R, E, C, H, O>(&c, &mut l, dt, 4);
        let same =
            |a: Vec3, b: Vec3| a.to_array().map(f64::to_bits) == b.to_array().map(f64::to_bits);
        let mut sliding = 0;
        for (k, (g, xi0)) in inputs.into_iter().enumerate() {
            let mut xi = xi0;
            let (o, slides) = spring_dashpot::<F, E, H, O>(&c, &g, &mut xi, dt);
            assert_eq!(slides, l.sliding[k] > 0.5, "lane {k}");
            // the overlap statistic (what the force pass reports, of every lane: δ · max(0.5/R_i, 0.5/R_j))
            let (ri, rj) = (l.ri[k], l.rj[k]);
            assert_eq!(
                (g.delta * (0.5 / ri).max(0.5 / rj)).to_bits(),
                l.ov[k].to_bits(),
                "lane {k} overlap statistic"
            );
            sliding += slides as usize;
            if slides && !C {
                continue; // left to the scalar law
            }
            let lo = l.out(k);
            assert!(
                same(o.force, lo.force),
                "lane {k} force {:?} {:?}",
                o.force,
                lo.force
            );
            assert!(same(o.torque_arm, lo.torque_arm), "lane {k} torque arm");
            assert_eq!(o.half_delta.to_bits(), lo.half_delta.to_bits(), "lane {k}");
            assert_eq!(o.dissipated.to_bits(), lo.dissipated.to_bits(), "lane {k}");
            // the torques as the force pass computes them from the output, and the new spring
            if F {
                assert!(
                    same(
                        o.torque_arm * (ri - o.half_delta),
                        Vec3::new(l.tix[k], l.tiy[k], l.tiz[k])
                    ),
                    "lane {k} torque on i"
                );
                assert!(
                    same(
                        o.torque_arm * (rj - o.half_delta),
                        Vec3::new(l.tjx[k], l.tjy[k], l.tjz[k])
                    ),
                    "lane {k} torque on j"
                );
                assert!(
                    same(xi, Vec3::new(l.sx[k], l.sy[k], l.sz[k])),
                    "lane {k} spring"
                );
            }
        }
        sliding
    }

    /// `dt`: 1e-3 makes every lane a contact's middle; 0.05 makes many its first or last step
    /// (δ < |v_n| dt), where the onset scheme's force differs.
    fn compare_all<const H: bool, const O: bool>(dt: f64) {
        for seed in [5, 6, 7] {
            let sliding = compare::<true, true, true, true, H, O>(seed, dt);
            assert!(
                sliding > 0 && sliding < CAP,
                "both kinds of lanes should be tested ({sliding} slide)"
            );
            compare::<true, true, true, false, H, O>(seed, dt);
            compare::<true, true, false, true, H, O>(seed, dt);
            compare::<true, false, true, true, H, O>(seed, dt);
            compare::<true, false, false, false, H, O>(seed, dt);
            assert_eq!(
                compare::<false, false, true, true, H, O>(seed, dt),
                0,
                "no friction, no sliding"
            );
            compare::<false, false, false, false, H, O>(seed, dt);
        }
    }

    #[test]
    fn lanes_give_the_bits_of_the_scalar_law() {
        compare_all::<false, false>(1e-3);
    }

    #[test]
    fn hertzian_lanes_give_the_bits_of_the_scalar_law() {
        compare_all::<true, false>(1e-3);
    }

    #[test]
    fn onset_lanes_give_the_bits_of_the_scalar_law() {
        compare_all::<false, true>(1e-3);
        compare_all::<false, true>(0.05);
    }

    /// The onset force on a pair that began to touch a fraction s of a step before t_n (δ =
    /// w s dt): the impulse since the onset plus Verlet's half step, k δ²/(2w) + m_eff γ_n δ +
    /// ½ dt (k δ − m_eff γ_n v_n), over dt; in the middle of a contact Verlet's force.
    #[test]
    fn onset_force_is_the_impulse_since_the_onset() {
        let (kn, dashpot, meff, dt, w) = (2000.0, 4.48, 0.5, 0.005, 1.0);
        for s in [0.1, 0.5, 0.9] {
            let delta = w * s * dt;
            let f = kn * delta + dashpot * w;
            let (got, phi) = onset_normal(kn, (dashpot, meff), delta, -w, dt, f);
            let want = (kn * delta * delta / (2.0 * w) + dashpot * delta + 0.5 * dt * f) / dt;
            assert!(
                (got - want).abs() < 1e-12 * want,
                "s = {s}: {got} vs {want}"
            );
            assert!((phi - (0.5 + s)).abs() < 1e-12);
        }
        let delta = 2.0 * w * dt;
        let f = kn * delta + dashpot * w;
        assert_eq!(
            onset_normal(kn, (dashpot, meff), delta, -w, dt, f),
            (f, 1.0)
        );
    }
}
