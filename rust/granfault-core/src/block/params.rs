//! Parameters of the single-block models and their validation.
//!
//! The review gives no values; every default below is a **choice** (units m = 1, k_d = 1, so
//! the drive period is 2π), picked so that without vibration all three models stick-slip at
//! the default drive and the features of the review's Fig. 3 fall inside a grid
//! f ∈ [0.05, 50], A ∈ [1e-5, 10]. The reasons are given field by field.
use super::error::{invalid, Result};

/// Which of the three variants of §3a.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Model {
    /// Flat plate (A_x = 0), vertical load mg (Eqs. 3.2–3.3).
    A,
    /// Sinusoidal plate, vertical load mg, written in the tangent frame (Eqs. 3.4–3.5).
    B,
    /// Sinusoidal plate, load P_l always normal to it, tangent frame (Eqs. 3.6–3.7).
    C,
}

impl Model {
    /// Parse "A", "B" or "C" (case-insensitive).
    pub fn parse(s: &str) -> Result<Model> {
        match s.trim().to_ascii_uppercase().as_str() {
            "A" => Ok(Model::A),
            "B" => Ok(Model::B),
            "C" => Ok(Model::C),
            _ => Err(invalid(
                "model",
                format!("{s:?}"),
                "use one of \"A\", \"B\", \"C\"",
            )),
        }
    }

    /// The model's letter.
    pub fn name(self) -> &'static str {
        match self {
            Model::A => "A",
            Model::B => "B",
            Model::C => "C",
        }
    }
}

/// Which terms see the velocity of the block relative to the surface, u = ẋ' − Ż sin α, where
/// Ż sin α is the tangential part of the plate's vertical velocity that the printed equations drop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PlateTangential {
    /// The printed equations: no term (default).
    Off,
    /// The friction history only: Ḟ = u (the contact's shear spring follows the surface). The
    /// dashpot −γ_t ẋ', which the printed equations apply in flight too, stays a drag against the lab.
    Friction,
    /// The friction history and the tangential dashpot: Ḟ = u and −γ_t u (γ_t read as a contact
    /// element like γ_n; as printed it acts in flight too, so the plate then drags a flying block).
    FrictionAndDrag,
}

impl PlateTangential {
    /// Parse "off", "friction" or "friction+drag".
    pub fn parse(s: &str) -> Result<PlateTangential> {
        match s.trim().to_ascii_lowercase().as_str() {
            "off" => Ok(PlateTangential::Off),
            "friction" => Ok(PlateTangential::Friction),
            "friction+drag" => Ok(PlateTangential::FrictionAndDrag),
            _ => Err(invalid(
                "plate_tangential",
                format!("{s:?}"),
                "use one of \"off\", \"friction\", \"friction+drag\"",
            )),
        }
    }

    /// The name [`PlateTangential::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            PlateTangential::Off => "off",
            PlateTangential::Friction => "friction",
            PlateTangential::FrictionAndDrag => "friction+drag",
        }
    }
}

/// All physical parameters of one block run.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockParams {
    /// Which model.
    pub model: Model,
    /// Block mass m (unit of mass). Default 1.
    pub mass: f64,
    /// Drive spring k_d (unit of stiffness: time unit sqrt(m/k_d)). Default 1.
    pub k_d: f64,
    /// Drive velocity V_d. Default 0.02 (choice): well below v* = μ_s m g / sqrt(m k_t) = 0.05,
    /// the speed under which the tangential spring catches the block, so the undriven
    /// spring-block stick-slips; a slip cycle then lasts ~ μ_s m g / (k_d V_d) ≈ 25.
    pub v_d: f64,
    /// Normal contact stiffness k_n. Default 1000 (choice): static overlap mg/k_n = 1e-3 and
    /// contact frequency sqrt(k_n/m) ≈ 31.6, stiff against the drive (k_n/k_d = 1000).
    pub k_n: f64,
    /// Normal dashpot γ_n. Default 10 (choice): restitution e ≈ 0.60; sets the inertia/dissipation
    /// balance m(2πf) = γ_n at f ≈ 1.6 that governs the high-frequency behaviour.
    pub gamma_n: f64,
    /// Tangential (Cundall) spring k_t. Default 100 (choice): stiff against the drive
    /// (k_t/k_d = 100) but 10× softer than k_n, as usual for k_t/k_n ~ 0.1–0.3.
    pub k_t: f64,
    /// Tangential viscous constant γ_t (acts on ẋ' at all times, as Eqs. 3.3/3.5/3.7 are written).
    /// Default 0.5 (choice): drive oscillator damping ratio γ_t/(2 sqrt(m k_d)) = 0.25.
    pub gamma_t: f64,
    /// Static friction coefficient μ_s in the reset rule |k_t F| ≥ μ_s N. Default 0.5 (choice).
    pub mu_s: f64,
    /// Gravity g (models A and B). Default 1 (choice: mg = k_d · 1).
    pub g: f64,
    /// Normal confining force P_l of model C. Default 1 = m g (choice: the same load as A, so the
    /// detachment line of C is A = (P_l/m)/(2πf)², the same as A's).
    pub p_l: f64,
    /// Vibration amplitude A (≥ 0). Default 0.
    pub amp: f64,
    /// Vibration frequency f (> 0, cycles per unit time). Default 1.
    pub freq: f64,
    /// Corrugation amplitude A_x (must be 0 for model A). Default 0.05 for B and C (choice):
    /// with k_x = 2π the Prandtl–Tomlinson parameter m g A_x k_x²/k_d ≈ 2 > 1, so in model B the
    /// tangential component of gravity alone makes the block stick-slip over the bumps; slope
    /// A_x k_x ≈ 0.31 (17°).
    pub amp_x: f64,
    /// Corrugation wave number k_x. Default 2π (choice: wavelength 1).
    pub k_x: f64,
    /// Alternative readings of Eqs. 3.4–3.7 that keep the plate's tangential motion Ż sin α
    /// (Ż = 2πf A cos(2πft)): [`PlateTangential`]. Default `Off`, the printed equations. See
    /// [`super::model`] for the derivation. No effect where sin α = 0 (model A, A_x = 0) or A = 0.
    pub plate_tangential: PlateTangential,
}

impl BlockParams {
    /// Default parameters of `model` (all choices, see the field docs).
    pub fn defaults(model: Model) -> BlockParams {
        BlockParams {
            model,
            mass: 1.0,
            k_d: 1.0,
            v_d: 0.02,
            k_n: 1000.0,
            gamma_n: 10.0,
            k_t: 100.0,
            gamma_t: 0.5,
            mu_s: 0.5,
            g: 1.0,
            p_l: 1.0,
            amp: 0.0,
            freq: 1.0,
            amp_x: if model == Model::A { 0.0 } else { 0.05 },
            k_x: 2.0 * std::f64::consts::PI,
            plate_tangential: PlateTangential::Off,
        }
    }

    /// The same parameters with vibration (f, A).
    pub fn with_vibration(&self, freq: f64, amp: f64) -> BlockParams {
        BlockParams {
            freq,
            amp,
            ..self.clone()
        }
    }

    /// Angular frequency ω = 2πf.
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.freq
    }

    /// The detachment amplitude A = g_eff/(2πf)² with g_eff = g (A, B) or P_l/m (C).
    pub fn detachment_amplitude(&self) -> f64 {
        self.g_eff() / (self.omega() * self.omega())
    }

    /// The acceleration that presses the block on the plate: g, or P_l/m for model C.
    pub fn g_eff(&self) -> f64 {
        match self.model {
            Model::C => self.p_l / self.mass,
            _ => self.g,
        }
    }

    /// Check every value; the error names the parameter and the fix.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &'static str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(name, v, "must be finite and > 0"))
            }
        };
        let nonneg = |name: &'static str, v: f64| -> Result<()> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(invalid(name, v, "must be finite and >= 0"))
            }
        };
        pos("mass", self.mass)?;
        pos("k_d", self.k_d)?;
        pos("v_d", self.v_d)?;
        pos("k_n", self.k_n)?;
        nonneg("gamma_n", self.gamma_n)?;
        pos("k_t", self.k_t)?;
        nonneg("gamma_t", self.gamma_t)?;
        nonneg("mu_s", self.mu_s)?;
        nonneg("g", self.g)?;
        nonneg("p_l", self.p_l)?;
        nonneg("amp", self.amp)?;
        pos("freq", self.freq)?;
        nonneg("amp_x", self.amp_x)?;
        pos("k_x", self.k_x)?;
        if self.model == Model::A && self.amp_x != 0.0 {
            return Err(invalid(
                "amp_x",
                self.amp_x,
                "model A is the flat plate: set amp_x = 0, or use model B/C for a corrugated one",
            ));
        }
        if self.g_eff() <= 0.0 {
            let (name, v) = if self.model == Model::C {
                ("p_l", self.p_l)
            } else {
                ("g", self.g)
            };
            return Err(invalid(
                name,
                v,
                "the block needs a load pressing it on the plate: use > 0",
            ));
        }
        Ok(())
    }
}
