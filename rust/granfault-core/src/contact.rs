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
