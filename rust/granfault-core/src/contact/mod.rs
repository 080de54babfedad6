//! Contact laws: their parameters, the constants derived from them, and each law's scalar and
//! lane forms side by side (the one seam between the physics of a contact and the force pass).
//!
//! - this module: [`ContactParams`] (per contact class: grain–grain, grain–body), the derived
//!   [`ContactConsts`], the restitution → damping relations, the [`Law`] trait every law
//!   implements and the [`LawKind`] that names one ([`with_law!`] maps it to its type);
//! - [`hooke`]: Hooke–Silbert (LAMMPS `pair gran/hooke/history`), scalar and lane forms;
//! - [`hertz`]: Hertz–Mindlin (LAMMPS `pair gran/hertz/history`), scalar and lane forms, and
//!   the closed forms of its binary collision;
//! - [`lanes`]: the structure-of-arrays lanes a lane form reads (geometry and m_eff, filled by
//!   the force pass's screens and gathers) and writes (forces, springs, statistics).
//!
//! The normal damping is given by the restitution coefficient e of a binary collision instead
//! of γ_n (see [`damping_factor`]); every contact keeps its e (γ_n follows its m_eff).

pub mod hertz;
pub mod hooke;
pub(crate) mod lanes;

pub use hooke::hooke_silbert;
use lanes::Lanes;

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
    /// The contact law (one per system: every class of a system has the same). Default
    /// Hooke–Silbert.
    pub law: LawKind,
    /// Hertz only: the impact speed at which a binary collision of the class has restitution
    /// e (the Hertzian e and contact time depend on the speed; [`hertz`]). Default 1; unused by
    /// Hooke–Silbert.
    pub v_ref: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            kn: 2000.0,
            kt: 2000.0 * 2.0 / 7.0,
            restitution: 0.8,
            gamma_t: 0.0,
            mu: 0.2,
            law: LawKind::HookeSilbert,
            v_ref: 1.0,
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
        if !(self.v_ref.is_finite() && self.v_ref > 0.0) {
            return Err(invalid(
                &name("v_ref"),
                format!(
                    "the impact speed scale must be a finite number > 0, got {}",
                    self.v_ref
                ),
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
    /// Hooke–Silbert: c(e) of [`damping_factor`] (the dashpot follows each pair's m_eff).
    /// Hertz–Mindlin: γ_n per unit mass, one per class as LAMMPS's `gamma_n`
    /// ([`hertz::gamma_n`] at the class's reference pair).
    pub damp: f64,
    pub gamma_t: f64,
    pub mu: f64,
}

impl ContactConsts {
    /// The constants of class `p` whose reference pair (what a Hertzian γ_n is derived for)
    /// has effective mass `meff` and effective radius `reff` = R_i R_j/(R_i + R_j).
    pub fn new(p: &ContactParams, meff: f64, reff: f64) -> ContactConsts {
        let damp = match p.law {
            LawKind::HookeSilbert => damping_factor(p.restitution),
            LawKind::HertzMindlin => hertz::gamma_n(p, meff, reff),
        };
        ContactConsts {
            kn: p.kn,
            kt: p.kt,
            damp,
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

/// Kinematics of one touching pair, precomputed by the caller (what the scalar form of a law
/// reads; the lane form reads the same in [`lanes::Lanes`]).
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
    /// The radii R_i, R_j (a Hertzian law scales with R_i R_j/(R_i + R_j)).
    pub ri: f64,
    pub rj: f64,
}

/// A contact law, in its two forms: the scalar form evaluates one touching pair, the lane form
/// the touching pairs of [`Lanes`] (structure of arrays, one straight loop the compiler turns
/// into SIMD). Both must perform the same IEEE operations in the same order, so that they give
/// the same bits (each law's unit test compares them lane by lane): the force pass takes either
/// for any pair. Everything a law depends on besides the geometry and m_eff is in
/// [`ContactConsts`], derived once per contact class.
///
/// The force pass, its gathers and the engine are generic over the law (monomorphised: the hot
/// loops pay nothing for the choice); [`with_law!`] is the one place that maps a [`LawKind`] to
/// its type.
pub(crate) trait Law {
    /// The law's scalar form: see [`hooke_silbert`] for the contract (`xi` is the tangential
    /// spring, updated in place; returns the pair's output and whether it slides).
    fn pair<const FRICTION: bool, const ENERGY: bool>(
        c: &ContactConsts,
        g: &PairGeom,
        xi: &mut Vec3,
        dt: f64,
    ) -> (PairOut, bool);

    /// The law's lane form on lanes `0..n` of `l`, `n` a whole number of vectors of `width`
    /// lanes (the outputs, the new springs and the `sliding` flags; the overlap statistic
    /// `ov`). `CAP_HERE`: apply the Coulomb cap in the lanes too, else sliding lanes are only
    /// flagged (the force pass redoes them with [`Law::pair`]).
    fn lanes<const F: bool, const R: bool, const E: bool, const CAP_HERE: bool>(
        c: &ContactConsts,
        l: &mut Lanes,
        dt: f64,
        width: usize,
    );

    /// `acc` plus the elastic energy stored in a touching pair with overlap `delta`, effective
    /// radius `reff` and tangential spring `xi` (`friction`: the spring exists), its terms
    /// added to `acc` one by one (the energy books sum them in pair order).
    fn add_elastic_energy(
        acc: f64,
        c: &ContactConsts,
        delta: f64,
        reff: f64,
        xi: Vec3,
        friction: bool,
    ) -> f64;

    /// Contact duration t_c of a binary collision with effective mass `meff` and effective
    /// radius `reff` (at the class's impact speed `v_ref` for a Hertzian law), the half-period
    /// of its spring linearised at the largest overlap (the stability scale of the time step)
    /// and its dashpot rate per unit mass (γ_n; a Hertzian γ_n sqrt(R* δ_max)), for the
    /// time-step checks.
    fn scales(p: &ContactParams, meff: f64, reff: f64) -> LawScales;
}

/// The time scales of a law at one effective mass (see [`Law::scales`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawScales {
    pub t_c: f64,
    pub t_0: f64,
    pub gamma_n: f64,
}

/// The contact laws there are (one per system).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawKind {
    /// Linear spring and dashpot with Coulomb friction ([`hooke::HookeSilbert`]).
    HookeSilbert,
    /// Hertzian spring and dashpot, Mindlin tangential spring ([`hertz::HertzMindlin`]).
    HertzMindlin,
}

impl LawKind {
    /// The law of a system with these contact classes (the grain–grain class's; the engine
    /// refuses classes with different laws).
    pub fn of(grain_grain: &ContactParams, _grain_body: &ContactParams) -> LawKind {
        grain_grain.law
    }

    /// The law's tag in snapshots (format 1 holds Hooke–Silbert systems only: the tag is
    /// implied; format 2 writes it).
    pub fn tag(self) -> u8 {
        match self {
            LawKind::HookeSilbert => 0,
            LawKind::HertzMindlin => 1,
        }
    }

    /// The law of a snapshot tag (None: a tag this granfault does not know).
    pub fn from_tag(tag: u8) -> Option<LawKind> {
        match tag {
            0 => Some(LawKind::HookeSilbert),
            1 => Some(LawKind::HertzMindlin),
            _ => None,
        }
    }

    /// Its name in the bindings and messages.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::HookeSilbert => "hooke",
            LawKind::HertzMindlin => "hertz",
        }
    }

    /// [`Law::scales`] of this law.
    pub fn scales(self, p: &ContactParams, meff: f64, reff: f64) -> LawScales {
        with_law!(self, L => L::scales(p, meff, reff))
    }

    /// [`Law::add_elastic_energy`] of this law.
    pub fn add_elastic_energy(
        self,
        acc: f64,
        c: &ContactConsts,
        delta: f64,
        reff: f64,
        xi: Vec3,
        friction: bool,
    ) -> f64 {
        with_law!(self, L => L::add_elastic_energy(acc, c, delta, reff, xi, friction))
    }
}

/// `with_law!(kind, L => expr)`: `expr` with the type `L` standing for the [`Law`] of `kind`
/// (a `match`: each arm monomorphises `expr` for its law), for what does not depend on the
/// scheme. Adding a law adds an arm here and in [`with_kernel!`].
macro_rules! with_law {
    ($kind:expr, $law:ident => $body:expr) => {
        match $kind {
            $crate::contact::LawKind::HookeSilbert => {
                type $law = $crate::contact::hooke::HookeSilbert<false>;
                $body
            }
            $crate::contact::LawKind::HertzMindlin => {
                type $law = $crate::contact::hertz::HertzMindlin;
                $body
            }
        }
    };
}
pub(crate) use with_law;

/// `with_kernel!(kind, scheme, L => expr)`: as [`with_law!`], `L` the law of `kind` as the
/// `scheme` integrates it (the force pass's kernel). The onset scheme exists for the linear law
/// only ([`crate::validate`] refuses it with the Hertzian one, whose force and dashpot vanish
/// at the onset anyway).
macro_rules! with_kernel {
    ($kind:expr, $scheme:expr, $law:ident => $body:expr) => {
        match ($kind, $scheme) {
            ($crate::contact::LawKind::HookeSilbert, $crate::scheme::Scheme::Verlet) => {
                type $law = $crate::contact::hooke::HookeSilbert<false>;
                $body
            }
            ($crate::contact::LawKind::HookeSilbert, $crate::scheme::Scheme::Onset) => {
                type $law = $crate::contact::hooke::HookeSilbert<true>;
                $body
            }
            ($crate::contact::LawKind::HertzMindlin, _) => {
                type $law = $crate::contact::hertz::HertzMindlin;
                $body
            }
        }
    };
}
pub(crate) use with_kernel;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_matches_model_md_values() {
        // docs/model.md §1: e = 0.8, k_n = 2000, grain-grain (m_eff = 1/2): γ_n ≈ 8.96, t_c ≈ 0.0498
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
