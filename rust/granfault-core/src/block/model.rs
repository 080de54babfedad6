//! Equations of motion of models A, B, C (review Eqs. 3.2–3.7), contact modes and event
//! functions.
//!
//! State (x', v' = ẋ', z', w' = ż', F). For model A the primes are the lab frame. For B and C the
//! review writes the equations "in a frame which moves along with the plate, with the horizontal
//! axis tangential to the plate", with α = arctan(∂Z_p/∂x) at fixed time. We resolve that as:
//!
//! * tangent t = (cos α, sin α), outward normal n = (−sin α, cos α); then the horizontal drive
//!   force −k_d(x' − V_d t) has tangent part −k_d(x' − V_d t) cos α and normal part
//!   +k_d(x' − V_d t) sin α, and gravity −mg has parts −mg sin α and −mg cos α — exactly the signs
//!   of Eqs. 3.4–3.5, which fixes α = arctan(A_x k_x cos(k_x x')) with the sign of the slope;
//! * the corrugation is absorbed by the frame (the surface is z' = 0 in it); the plate's vertical
//!   vibration has normal part Z_p' = A sin(2πft) cos α and Ż_p' = ∂_t Z_p' = 2πf A cos(2πft) cos α.
//!   Its tangential part and the frame's rotation (centripetal terms) are left out, as in the
//!   review; F integrates ẋ' (Eqs. 3.5, 3.7). The tangential part can be switched on as
//!   alternative readings (`plate_tangential`, below);
//! * x' is used both in the drive spring (x' − V_d t) and as the abscissa of α, as the review does
//!   (exact for the flat plate, first order in the slope A_x k_x otherwise).
//!
//! With A_x = 0 both B and C (with P_l = mg) reduce to A term by term; a test checks it.
//!
//! Eqs. (Θ = Θ(δ), δ = Z_p' − z', δ̇ = Ż_p' − ż'):
//!
//!   m z̈' = k_n δ Θ − γ_n (ż' − Ż_p') Θ + k_d (x' − V_d t) sin α − L_n
//!   m ẍ' = −k_d (x' − V_d t) cos α − γ_t ẋ' − k_t F Θ − L_t
//!
//! with L_n = mg, L_t = 0 (A, α = 0); L_n = mg cos α, L_t = mg sin α (B); L_n = P_l, L_t = 0 (C).
//!
//! Coulomb rule. N is the normal contact force N = k_n δ + γ_n δ̇ (choice: the instantaneous load
//! the contact carries, so vibration modulates the friction threshold even before detachment).
//! F = ∫ ẋ' dt from the start of the contact; F = 0 when |k_t F| ≥ μ_s N. While δ > 0 but N ≤ 0
//! (the dashpot pulls) the rule holds for every F ≠ 0, so F stays pinned at 0: we integrate that
//! limit exactly as the mode [`Mode::Unloaded`] instead of resetting at every step.
//!
//! # Alternative readings: the plate's tangential motion (`plate_tangential`, default `Off`)
//!
//! The plate is rigid and moves vertically, so every material point of its surface has the lab
//! velocity (0, Ż), Ż = 2πf A cos(2πft). Resolved on the local tangent t = (cos α, sin α) and
//! normal n = (−sin α, cos α) this is Ż cos α along n — the Ż_p' the printed equations carry —
//! and Ż sin α along t, which they drop. The printed normal equation measures z' in a frame that
//! does not follow the plate (the surface moves, Z_p' = Z cos α, and the dashpot sees the
//! relative velocity ż' − Ż_p'). Treating the tangent the same way, the surface slides under the
//! block at Ż sin α, and a contact element sees the relative velocity u = ẋ' − Ż sin α:
//!
//! * [`PlateTangential::Friction`]: Ḟ = u (Cundall's shear displacement is the relative slip);
//!   −γ_t ẋ' unchanged (as printed it has no Θ: a drag against the lab, active in flight too);
//! * [`PlateTangential::FrictionAndDrag`]: also −γ_t u, γ_t read as a contact element like γ_n
//!   (the review calls both "viscoelastic constants"); since it acts in flight too, the plate
//!   then drags even a flying block.
//!
//! The drive spring k_d (x' − V_d t) and φ keep ẋ', which are tied to the lab. `FrictionAndDrag`
//! is the same as reading x' in the frame translating with the plate (x'' = x' − Z sin α at fixed
//! α): there the block feels the pseudo-force −m Z̈ along the vertical, −m Z̈ sin α along t and
//! −m Z̈ cos α along n, and Ḟ = ẋ'', γ_t ẋ'' are the printed terms; only the drive's argument
//! (by k_d Z sin α) and the velocity φ is taken of differ. Both forms drop the frame's rotation
//! and Z d(sin α)/dt, of order A · A_x k_x² ẋ'. With sin α = 0 (model A, A_x = 0) or A = 0,
//! u = ẋ' and the printed equations are recovered bit for bit.
use super::params::{BlockParams, Model, PlateTangential};

/// The state of the block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Time t.
    pub t: f64,
    /// Tangential coordinate x' (lab x for model A).
    pub x: f64,
    /// Tangential velocity ẋ'.
    pub v: f64,
    /// Normal coordinate z' (lab z for model A).
    pub z: f64,
    /// Normal velocity ż'.
    pub w: f64,
    /// Shear displacement F accumulated since the contact began (or since the last reset).
    pub f_shear: f64,
}

/// Contact mode: which pieces of the right-hand side are switched on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// δ ≤ 0: no contact force, F = 0.
    Flight,
    /// δ > 0 and N > 0: contact force and friction k_t F, Ḟ = ẋ'.
    Loaded,
    /// δ > 0 and N ≤ 0 (the dashpot pulls) or μ_s = 0: contact force, F pinned at 0 by the
    /// reset rule.
    Unloaded,
}

impl Mode {
    /// Integer code used in recorded tables: 0 flight, 1 loaded, 2 unloaded.
    pub fn code(self) -> i8 {
        match self {
            Mode::Flight => 0,
            Mode::Loaded => 1,
            Mode::Unloaded => 2,
        }
    }
}

/// Plate geometry seen by the block at (x', t).
#[derive(Clone, Copy, Debug)]
pub struct Plate {
    /// cos α.
    pub cos_a: f64,
    /// sin α.
    pub sin_a: f64,
    /// Z_p' (normal position of the plate surface).
    pub zp: f64,
    /// Ż_p'.
    pub zp_dot: f64,
    /// Tangential velocity of the surface, Ż sin α (0 when `plate_tangential` is `Off`).
    pub zt_dot: f64,
}

/// Precomputed constants of a parameter set.
#[derive(Clone, Debug)]
pub struct Rhs {
    pub p: BlockParams,
    omega: f64,
    inv_m: f64,
}

/// Time derivative of (x, v, z, w, F).
pub type Deriv = [f64; 5];

impl Rhs {
    pub fn new(p: &BlockParams) -> Rhs {
        Rhs {
            p: p.clone(),
            omega: p.omega(),
            inv_m: 1.0 / p.mass,
        }
    }

    /// The plate at abscissa `x` and time `t`.
    #[inline]
    pub fn plate(&self, x: f64, t: f64) -> Plate {
        let p = &self.p;
        let (cos_a, sin_a) = if p.amp_x == 0.0 {
            (1.0, 0.0)
        } else {
            let slope = p.amp_x * p.k_x * (p.k_x * x).cos();
            let r = 1.0 / (1.0 + slope * slope).sqrt();
            (r, slope * r)
        };
        let (s, c) = (self.omega * t).sin_cos();
        let z_dot = p.amp * self.omega * c;
        Plate {
            cos_a,
            sin_a,
            zp: p.amp * s * cos_a,
            zp_dot: z_dot * cos_a,
            zt_dot: match p.plate_tangential {
                PlateTangential::Off => 0.0,
                _ => z_dot * sin_a,
            },
        }
    }

    /// Overlap δ = Z_p' − z'.
    #[inline]
    pub fn overlap(&self, s: &State) -> f64 {
        self.plate(s.x, s.t).zp - s.z
    }

    /// Normal contact force N = k_n δ + γ_n δ̇ (meaningful while δ > 0).
    #[inline]
    pub fn normal_force(&self, s: &State) -> f64 {
        let pl = self.plate(s.x, s.t);
        self.p.k_n * (pl.zp - s.z) + self.p.gamma_n * (pl.zp_dot - s.w)
    }

    /// Right-hand side with the contact switched on or off by `mode` (event-located scheme).
    #[inline]
    pub fn deriv(&self, s: &State, mode: Mode) -> Deriv {
        let contact = mode != Mode::Flight;
        let friction = mode == Mode::Loaded;
        self.deriv_switched(s, contact, friction)
    }

    /// Right-hand side with the Heaviside factors evaluated from the state itself, Θ(δ) (the
    /// naive fixed-step scheme: the switch is wherever the stage happens to fall).
    #[inline]
    pub fn deriv_heaviside(&self, s: &State) -> Deriv {
        let contact = self.overlap(s) > 0.0;
        self.deriv_switched(s, contact, contact)
    }

    #[inline]
    fn deriv_switched(&self, s: &State, contact: bool, friction: bool) -> Deriv {
        let p = &self.p;
        let pl = self.plate(s.x, s.t);
        let stretch = s.x - p.v_d * s.t;
        let (load_n, load_t) = match p.model {
            Model::A | Model::B => (p.mass * p.g * pl.cos_a, p.mass * p.g * pl.sin_a),
            Model::C => (p.p_l, 0.0),
        };
        let mut fz = p.k_d * stretch * pl.sin_a - load_n;
        if contact {
            fz += p.k_n * (pl.zp - s.z) - p.gamma_n * (s.w - pl.zp_dot);
        }
        // Tangential velocity relative to the surface (= ẋ' in the printed reading).
        let slip = s.v - pl.zt_dot;
        let v_drag = match p.plate_tangential {
            PlateTangential::FrictionAndDrag => slip,
            _ => s.v,
        };
        let mut fx = -p.k_d * stretch * pl.cos_a - p.gamma_t * v_drag - load_t;
        if friction {
            fx -= p.k_t * s.f_shear;
        }
        [
            s.v,
            fx * self.inv_m,
            s.w,
            fz * self.inv_m,
            if friction { slip } else { 0.0 },
        ]
    }

    /// Event functions of `mode`, each of the form "stay while g ≥ 0, event when g < 0":
    /// returns up to three values (unused slots are +∞).
    ///
    /// * Flight: g₀ = −δ (touch-down);
    /// * Loaded: g₀ = δ (lift-off), g₁ = N (unloading), g₂ = μ_s N − k_t |F| (Coulomb reset);
    /// * Unloaded: g₀ = δ (lift-off), g₁ = −N (loading).
    #[inline]
    pub fn events(&self, s: &State, mode: Mode) -> [f64; 3] {
        let delta = self.overlap(s);
        match mode {
            Mode::Flight => [-delta, f64::INFINITY, f64::INFINITY],
            Mode::Loaded => {
                let n = self.normal_force(s);
                [delta, n, self.p.mu_s * n - self.p.k_t * s.f_shear.abs()]
            }
            // With μ_s = 0 friction can never engage: the contact stays in the pinned mode.
            Mode::Unloaded if self.p.mu_s > 0.0 => [delta, -self.normal_force(s), f64::INFINITY],
            Mode::Unloaded => [delta, f64::INFINITY, f64::INFINITY],
        }
    }

    /// The mode a state is in when the contact has just (re)started: Loaded if N > 0 and
    /// μ_s > 0, else Unloaded (F pinned at 0).
    pub fn contact_mode(&self, s: &State) -> Mode {
        if self.p.mu_s > 0.0 && self.normal_force(s) > 0.0 {
            Mode::Loaded
        } else {
            Mode::Unloaded
        }
    }

    /// The mode of a state from its overlap and load (used at the start of a run).
    pub fn classify(&self, s: &State) -> Mode {
        if self.overlap(s) > 0.0 {
            self.contact_mode(s)
        } else {
            Mode::Flight
        }
    }

    /// Initial state: block at rest at x' = 0 (drive spring relaxed), pressed on the plate with the
    /// static overlap L_n/k_n and moving with the plate's normal velocity, F = 0.
    pub fn initial_state(&self) -> State {
        let p = &self.p;
        let pl = self.plate(0.0, 0.0);
        let load_n = match p.model {
            Model::A | Model::B => p.mass * p.g * pl.cos_a,
            Model::C => p.p_l,
        };
        State {
            t: 0.0,
            x: 0.0,
            v: 0.0,
            z: pl.zp - load_n / p.k_n,
            w: pl.zp_dot,
            f_shear: 0.0,
        }
    }
}

/// `s + h·k` componentwise, time advanced by h.
#[inline]
pub(crate) fn axpy(s: &State, h: f64, k: &Deriv) -> State {
    State {
        t: s.t + h,
        x: s.x + h * k[0],
        v: s.v + h * k[1],
        z: s.z + h * k[2],
        w: s.w + h * k[3],
        f_shear: s.f_shear + h * k[4],
    }
}
