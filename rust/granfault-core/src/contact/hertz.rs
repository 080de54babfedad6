//! The Hertz–Mindlin contact law, term by term as LAMMPS `pair gran/hertz/history`:
//!
//! F_ij = sqrt(δ R*) [k_n δ n_ij − m_eff γ_n v_n − (k_t ξ + m_eff γ_t v_t)],  R* = R_i R_j/(R_i + R_j)
//!
//! with the normal part clamped at zero (no pull at the end of a damped contact, as LAMMPS's
//! `if (ccel < 0.0) ccel = 0.0`; the Coulomb cap uses the clamped force),
//! with the tangential spring ξ, its projection, the Coulomb cap by rescaling and the lever arm
//! R − δ/2 of the Hooke–Silbert law ([`super::hooke`], whose kernel this is with `HERTZ = true`:
//! one code for both, so the two forms and the rules are shared). The normal force
//! k_n sqrt(R*) δ^(3/2) stores (2/5) k_n sqrt(R*) δ^(5/2).
//!
//! **Damping from the restitution** (a choice; LAMMPS takes γ_n as given). γ_n is one constant
//! per contact class, as LAMMPS's, derived so that a binary collision of the class's reference
//! pair (effective mass m, effective radius R*) at the impact speed `v_ref` has restitution e.
//! With t* = (m/(k_n sqrt(R* v)))^(2/5) and δ* = v t*, the collision
//! m δ̈ = −max(0, sqrt(R* δ)(k_n δ + m γ_n δ̇)) becomes x'' = −sqrt(x) max(0, x + ζ x'),
//! x(0) = 0, x'(0) = 1,
//! with ζ = γ_n t* sqrt(R* v t*) (the damping scaled as LAMMPS's, by sqrt(δ)). Its restitution
//! e(ζ) = −x'(end) is a universal function, computed here by RK4 ([`collision`]) and inverted
//! by bisection ([`zeta_for`]). Because ζ ∝ v^(1/5) at fixed γ_n, e falls slowly with the
//! impact speed and the contact time goes as t* s_c(ζ) ∝ v^(−1/5) (times the slow change of
//! s_c with ζ): both hold exactly at `v_ref` only. Without damping s_c = 2 (5/4)^(2/5) (2/5)
//! B(2/5, 1/2) = 3.2180 (tested).

use super::hooke::{law_lanes, spring_dashpot};
use super::lanes::Lanes;
use super::{ContactConsts, ContactParams, Law, LawScales, PairGeom, PairOut};
use crate::math::Vec3;

/// The Hertz–Mindlin law as a [`Law`].
pub(crate) struct HertzMindlin;

impl Law for HertzMindlin {
    #[inline(always)]
    fn pair<const FRICTION: bool, const ENERGY: bool>(
        c: &ContactConsts,
        g: &PairGeom,
        xi: &mut Vec3,
        dt: f64,
    ) -> (PairOut, bool) {
        hertz_mindlin::<FRICTION, ENERGY>(c, g, xi, dt)
    }

    #[inline(always)]
    fn lanes<const F: bool, const R: bool, const E: bool, const CAP_HERE: bool>(
        c: &ContactConsts,
        l: &mut Lanes,
        dt: f64,
        width: usize,
    ) {
        law_lanes::<F, R, E, CAP_HERE, true, false>(c, l, dt, width)
    }

    /// (2/5) k_n sqrt(R* δ) δ² + ½ k_t sqrt(R* δ) |ξ|².
    fn add_elastic_energy(
        mut acc: f64,
        c: &ContactConsts,
        delta: f64,
        reff: f64,
        xi: Vec3,
        friction: bool,
    ) -> f64 {
        let poly = (delta * reff).sqrt();
        acc += 0.4 * c.kn * poly * delta * delta;
        if friction {
            acc += 0.5 * c.kt * poly * xi.length_squared();
        }
        acc
    }

    fn scales(p: &ContactParams, meff: f64, reff: f64) -> LawScales {
        let zeta = zeta_for(p.restitution);
        let col = collision(zeta);
        let ts = t_star(p, meff, reff);
        let delta_max = col.x_max * p.v_ref * ts;
        // the spring linearised at the largest overlap: dF/dδ = (3/2) k_n sqrt(R* δ_max)
        let k_lin = 1.5 * p.kn * (reff * delta_max).sqrt();
        // the dashpot's rate at the largest overlap, γ_n sqrt(R* δ_max): what the explicit
        // damping's stability (γ dt < 2) sees
        let gamma = gamma_from_zeta(zeta, ts, reff, p.v_ref);
        LawScales {
            t_c: col.duration * ts,
            t_0: std::f64::consts::PI * (meff / k_lin).sqrt(),
            gamma_n: gamma * (reff * delta_max).sqrt(),
        }
    }
}

/// Evaluate the Hertz–Mindlin law for a touching pair (the contract of
/// [`super::hooke::hooke_silbert`]; `c.damp` is γ_n per unit mass).
#[inline(always)]
pub fn hertz_mindlin<const FRICTION: bool, const ENERGY: bool>(
    c: &ContactConsts,
    g: &PairGeom,
    xi: &mut Vec3,
    dt: f64,
) -> (PairOut, bool) {
    spring_dashpot::<FRICTION, ENERGY, true, false>(c, g, xi, dt)
}

/// A binary Hertzian collision in the units of the module docstring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Restitution e = −x'(end).
    pub restitution: f64,
    /// Contact duration s_c (units of t*).
    pub duration: f64,
    /// Largest overlap x_max (units of δ* = v t*).
    pub x_max: f64,
}

/// Steps of the RK4 integration of [`collision`] per unit of dimensionless time (a choice: the
/// restitution and duration are then exact to ~1e-7, checked against the undamped closed form).
const STEPS_PER_UNIT: f64 = 4000.0;

/// The collision x'' = −sqrt(x) max(0, x + ζ x') from x = 0, x' = 1 until x returns to 0 (the
/// end located by linear interpolation within the last step). A collision that has not ended
/// by s = 100 (overdamped) is returned with e = 0.
pub fn collision(zeta: f64) -> Collision {
    let h = 1.0 / STEPS_PER_UNIT;
    let acc = |x: f64, v: f64| -x.max(0.0).sqrt() * (x + zeta * v).max(0.0);
    let (mut x, mut v, mut s, mut x_max) = (0.0f64, 1.0f64, 0.0f64, 0.0f64);
    while s < 100.0 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && s > 0.0 {
            let f = x / (x - xn);
            return Collision {
                restitution: -(v + f * (vn - v)),
                duration: s + f * h,
                x_max,
            };
        }
        (x, v, s) = (xn, vn, s + h);
        x_max = x_max.max(x);
    }
    Collision {
        restitution: 0.0,
        duration: s,
        x_max,
    }
}

/// The ζ whose collision has restitution `e` (bisection to 1e-12 in ζ; e = 1 gives 0). Each
/// e is solved once per process (~20 ms) and remembered: engines are built and validated often.
pub fn zeta_for(e: f64) -> f64 {
    use std::sync::{Mutex, OnceLock};
    static SOLVED: OnceLock<Mutex<Vec<(u64, f64)>>> = OnceLock::new();
    let solved = SOLVED.get_or_init(|| Mutex::new(Vec::new()));
    if let Some(&(_, z)) = solved
        .lock()
        .unwrap()
        .iter()
        .find(|(k, _)| *k == e.to_bits())
    {
        return z;
    }
    let z = solve_zeta(e);
    solved.lock().unwrap().push((e.to_bits(), z));
    z
}

fn solve_zeta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while collision(hi).restitution > e {
        hi *= 2.0;
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if collision(mid).restitution > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The time unit t* = (m/(k_n sqrt(R* v_ref)))^(2/5) of a pair of effective mass `meff` and
/// effective radius `reff` of class `p`.
pub fn t_star(p: &ContactParams, meff: f64, reff: f64) -> f64 {
    (meff / (p.kn * (reff * p.v_ref).sqrt())).powf(0.4)
}

fn gamma_from_zeta(zeta: f64, t_star: f64, reff: f64, v: f64) -> f64 {
    zeta / (t_star * (reff * v * t_star).sqrt())
}

/// γ_n (per unit mass) giving the pair (`meff`, `reff`) of class `p` the restitution
/// `p.restitution` at the impact speed `p.v_ref`.
pub fn gamma_n(p: &ContactParams, meff: f64, reff: f64) -> f64 {
    gamma_from_zeta(
        zeta_for(p.restitution),
        t_star(p, meff, reff),
        reff,
        p.v_ref,
    )
}

/// The contact time of that collision at speed `p.v_ref`.
pub fn contact_time(p: &ContactParams, meff: f64, reff: f64) -> f64 {
    collision(zeta_for(p.restitution)).duration * t_star(p, meff, reff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_collision_matches_the_closed_form() {
        // s_c = 2 x_max ∫₀¹ du/sqrt(1 − u^(5/2)) = 2 (5/4)^(2/5) (2/5) B(2/5, 1/2), with
        // B(2/5, 1/2) = Γ(2/5) Γ(1/2)/Γ(9/10)
        let (g04, g05, g09) = (
            2.218_159_543_757_688,
            1.772_453_850_905_516,
            1.068_628_702_119_319,
        );
        let x_max = 1.25f64.powf(0.4);
        let s_c = 2.0 * x_max * 0.4 * g04 * g05 / g09;
        let c = collision(0.0);
        assert!((c.duration - s_c).abs() < 1e-6, "{} vs {s_c}", c.duration);
        assert!((c.x_max - x_max).abs() < 1e-7, "{} vs {x_max}", c.x_max);
        assert!((c.restitution - 1.0).abs() < 1e-7, "{}", c.restitution);
    }

    #[test]
    fn damping_for_a_restitution_gives_it_back() {
        for e in [0.3, 0.5, 0.8, 0.95] {
            let z = zeta_for(e);
            assert!((collision(z).restitution - e).abs() < 1e-9, "e = {e}");
        }
        assert!(zeta_for(0.5) > zeta_for(0.8));
        assert_eq!(zeta_for(1.0), 0.0);
    }
}
