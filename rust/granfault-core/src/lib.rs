//! granfault-core: the discrete-element engine of granfault, without any Python.
//!
//! Units: grain mass m = 1, grain diameter d = 1, time sqrt(m/k_d) = 1.
//!
//! - [`contact`]: the Hooke–Silbert law; [`body`]: rigid bodies and their motion laws;
//! - [`state`]: the state that fixes the future; [`engine`]: velocity Verlet over it;
//! - [`neighbor`]: cell + Verlet lists (workspace); [`snapshot`]: exact bytes of a state;
//! - [`builder`]: assembling a system; [`record`]: sampled observables;
//! - [`validate`]: input checks and time-step limits; [`block`]: the single-block models;
//! - `forces` (private): the force pass in a fixed summation order; `lanes` (private): the
//!   contact law over structure-of-arrays lanes; `wide` and `wide4` (private): AVX-512 and
//!   AVX2 loops that fill the lanes and drift the grains; `drift` (private): the grains' kick
//!   and drift;
//!   [`isa`](mod@isa): the instruction sets they are compiled for; `team` (private): the
//!   spinning threads of a step.

pub mod accuracy;
pub mod block;
pub mod body;
pub mod builder;
pub mod contact;
pub mod engine;
mod drift;
mod forces;
pub mod isa;
mod lanes;
mod place;
mod wide;
mod wide4;
mod team;
pub mod error;
pub mod math;
pub mod neighbor;
pub mod record;
pub mod snapshot;
pub mod state;
pub mod validate;

pub use engine::Engine;
pub use error::{Error, Result};
pub use isa::{isa, set_isa, Isa};
pub use math::Vec3;
pub use state::{Config, State};
