//! Single-block models A, B, C under vertical vibration (review §3a, Eqs. 3.1–3.7; GLPC12 =
//! Giacco, Lippiello, Pica Ciamarra, PRE 2012).
//!
//! A block of mass m is pulled along x by a spring k_d whose far end moves at V_d, and rests on a
//! substrate Z_p(x, t) = A sin(2πft) + A_x sin(k_x x) through a normal spring-dashpot (k_n, γ_n)
//! switched by the Heaviside factor Θ(Z_p' − z'), with an elastic-with-reset friction k_t F,
//! F = ∫ ẋ' dt since the contact began, reset to zero whenever |k_t F| ≥ μ_s N.
//!
//! * [`params`]: the parameters, their defaults (all choices, documented) and validation;
//! * [`model`]: the right-hand sides of Eqs. 3.2–3.7, the contact modes and event functions;
//! * [`integrate`]: a naive fixed-step RK4 and an event-located RK4 (contact on/off, unloading,
//!   Coulomb reset located by root finding inside the step), plus the order parameter φ;
//! * [`reference`]: piecewise-analytic solutions (stick-slip without vibration; bouncing on the
//!   vibrating plate) used as accuracy references;
//! * [`phase`]: φ over an (f, A) grid in parallel (rayon), deterministic for any thread count.
//!
//! Units: m = 1, time sqrt(m/k_d) = 1 (k_d = 1); lengths in the unit the parameters are given in.

pub mod error;
pub mod integrate;
pub mod model;
pub mod params;
pub mod phase;
pub mod reference;

pub use error::{BlockError, Result};
pub use integrate::{run, RunConfig, RunOutput, Scheme, Summary, Trajectory};
pub use model::{Mode, State};
pub use params::{BlockParams, Model, PlateTangential};
pub use phase::{phase_diagram, validate_grid, PhaseConfig, PhasePoint};
pub use reference::{bouncing_reference, stick_slip_reference};
