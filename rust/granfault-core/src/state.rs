//! The state: everything that fixes the future of a system, and nothing else.
//!
//! Positions, velocities, angular velocities, forces and torques of the last evaluation (velocity
//! Verlet needs them), the bodies with their laws, the tangential contact history, time, step and
//! the configuration. Neighbour lists and scratch buffers are workspace (see `engine`), rebuilt
//! and never saved: a clone is `State::clone()` plus a fresh workspace.

use crate::body::Body;
use crate::contact::ContactParams;
use crate::math::Vec3;
use crate::scheme::Scheme;

/// One tangential spring of a contact that has history: spheres i < j and ξ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    pub i: u32,
    pub j: u32,
    pub xi: Vec3,
}

/// Settings fixed when a system is built (they are part of the state and of every snapshot).
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Periodic box lengths along x and y (units of d). The box spans [0, lx) × [0, ly).
    pub lx: f64,
    pub ly: f64,
    /// Gravity acceleration vector; zero for the fault (review §2), (0, 0, −g) for a shaken bed.
    pub gravity: Vec3,
    /// Contact law between two grains.
    pub grain_grain: ContactParams,
    /// Contact law between a grain and a sphere of a rigid body.
    pub grain_body: ContactParams,
    /// Time step.
    pub dt: f64,
    /// Verlet-list skin (units of d). Default 0.15 — a choice: on the quick fault 8 % faster than
    /// 0.25 (fewer candidate pairs; a rebuild costs ~4 steps and comes every ~10³ steps while the
    /// fault sticks). It changes no result: only touching pairs enter the sums (tested).
    pub skin: f64,
    /// Integrate grain rotations (only meaningful with friction).
    pub rotation: bool,
    /// Grains must stay within z_min ≤ z ≤ z_max (±∞ when unbounded); the guard stops a run otherwise.
    pub z_min: f64,
    pub z_max: f64,
    /// When set to bodies (a, b), the bounds move with them: grains must stay within
    /// [z_a + z_min, z_b + z_max], z_a and z_b the bodies' reference heights (for a fault: the
    /// plates, so "left the gap" means through or past a plate).
    pub z_relative_to: Option<(usize, usize)>,
    /// The guard stops a run when an overlap exceeds this fraction of the smaller diameter.
    pub max_overlap: f64,
    /// Book the energy balance (work in, dissipation) every step. Default false — the
    /// scenes that report the error indicator switch it on.
    pub track_energy: bool,
    /// Fewest time steps per contact accepted (default 5); lower it only deliberately.
    pub min_contact_steps: f64,
    /// Viscous damping rate η of the grains (1/time, default 0): each grain feels −m η v, v its
    /// velocity in the lab frame (the half-step velocity, as the dashpots), a background bath as
    /// in Capozza et al. (review §3b, Eq. 3.9). Bodies are not damped.
    pub damping: f64,
    /// Seed of the system (used by scene builders; the engine itself draws no random numbers).
    pub seed: u64,
    /// The integration scheme (default velocity Verlet; see [`crate::scheme`]).
    pub scheme: Scheme,
}

/// The full state of a system. Spheres are stored grains first (`0 .. n_grains`), then the
/// spheres of each body contiguously.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub config: Config,
    pub n_grains: usize,
    pub pos: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub omega: Vec<Vec3>,
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Periodic image counters of the grains along x and y (unwrapped x = x + ix·lx).
    pub image: Vec<[i32; 2]>,
    pub bodies: Vec<Body>,
    /// Tangential history, sorted by (i, j). Filled when the state is exported from an engine.
    pub contacts: Vec<ContactRecord>,
    pub time: f64,
    pub step: u64,
    /// Energy balance books (when `config.track_energy`): work done on the system by applied
    /// forces and prescribed motions, and energy dissipated by contacts, since the start.
    pub work_in: f64,
    pub dissipated: f64,
    /// Mechanical energy when the books were opened (NaN until then).
    pub energy_start: f64,
    /// Whether `force`/`torque` hold the forces of the current positions (false before the
    /// first evaluation).
    pub forces_valid: bool,
}

impl State {
    pub fn n_spheres(&self) -> usize {
        self.pos.len()
    }

    /// Unwrapped position of grain i.
    pub fn unwrapped(&self, i: usize) -> Vec3 {
        let [ix, iy] = self.image[i];
        self.pos[i] + Vec3::new(ix as f64 * self.config.lx, iy as f64 * self.config.ly, 0.0)
    }

    /// The z range grains must stay within now (it follows the bodies of `z_relative_to`).
    pub fn z_bounds(&self) -> (f64, f64) {
        let c = &self.config;
        match c.z_relative_to {
            Some((a, b)) => (
                self.bodies[a].pos.z + c.z_min,
                self.bodies[b].pos.z + c.z_max,
            ),
            None => (c.z_min, c.z_max),
        }
    }

    /// Moment of inertia of grain i: solid sphere, I = (2/5) m R² (= m d²/10).
    pub fn inertia(&self, i: usize) -> f64 {
        0.4 * self.mass[i] * self.radius[i] * self.radius[i]
    }

    /// Bytes of state per sphere (for the benchmarks' memory figure).
    pub fn bytes_per_sphere() -> usize {
        5 * std::mem::size_of::<Vec3>()
            + 2 * std::mem::size_of::<f64>()
            + std::mem::size_of::<[i32; 2]>()
    }
}
