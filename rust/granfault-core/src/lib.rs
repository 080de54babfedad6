//! granfault-core: the discrete-element engine of granfault, without any Python.
//!
//! Units: grain mass m = 1, grain diameter d = 1, time sqrt(m/k_d) = 1.
//!
//! Modules by pipeline stage (`docs/architecture.md` describes the step and its contracts):
//!
//! - [`state`]: the state that fixes the future; [`engine`]: velocity Verlet over it (the step
//!   pipeline, the bodies, the energy books, the guard and recovery); [`scheme`]: the
//!   integration schemes a system can choose;
//! - [`contact`]: the contact laws, each in a scalar and a lane form (the one seam of the
//!   contact physics); [`body`]: rigid bodies and their motion laws;
//! - `kick_drift` (private): the grains' kick and drift; `body_place` (private): body spheres
//!   placed from their bodies; `pass` (private): the force pass in a fixed summation order;
//! - `simd` (private): everything that depends on the instruction set ([`Isa`]; each engine holds
//!   its own, [`engine::IsaChoice`]) and
//!   the unchecked code of the hot loops; [`parallel`]: the spinning thread team (private)
//!   and its CPU-time profile for benchmarks ([`parallel::cpu_clock`]);
//! - [`neighbor`]: cell + Verlet lists (workspace); [`snapshot`]: exact bytes of a state;
//! - [`builder`]: assembling a system; [`record`]: sampled observables;
//! - [`validate`]: input checks and time-step limits; [`block`]: the single-block models.
//!
//! `unsafe` code is denied here and allowed only in `simd`, `parallel` and one function of the
//! force pass (its unchecked stores, `pass::walk::scatter_second_members`, with the reason).

#![deny(unsafe_code)]

pub mod accuracy;
pub mod block;
pub mod body;
mod body_place;
pub mod builder;
pub mod contact;
pub mod engine;
pub mod error;
mod kick_drift;
pub mod math;
pub mod neighbor;
#[allow(unsafe_code)]
pub mod parallel;
mod pass;
pub mod record;
pub mod scheme;
#[allow(unsafe_code)]
mod simd;
pub mod snapshot;
pub mod state;
pub mod validate;

pub use engine::Engine;
pub use error::{Error, Result};
pub use math::Vec3;
pub use simd::{available_isas, best_isa, Isa};
pub use state::{Config, State};
