//! Shared by the bench binaries: the fault system and small helpers.
#![allow(dead_code)]

use granfault_core::body::Dof;
use granfault_core::{State, Vec3};

// ----- the system: tests/common/mod.rs `slab`, with variants -----------------------------------

// the integration tests' system builders, shared rather than copied
#[path = "../../rust/granfault-core/tests/common/mod.rs"]
mod fixtures;

#[derive(Clone, Copy, PartialEq, Debug)]
pub enum Variant {
    /// μ = 0.2, rotations on: the review's fault.
    Frictional,
    /// μ = 0.2, rotations off (monomorphised kernel without spins/torques).
    NoRotation,
    /// μ = 0 for both classes: no tangential history at all.
    Frictionless,
    /// The frictional fault with gravity (0, 0, −10⁻³) on grains and plate: the gravity code path
    /// with the same dynamics (the weight of the bed is 1 % of the plate pressure; g = 1 would
    /// compact the bed and change the contact network, the rebuild rate and thus the cost).
    Gravity,
    /// The frictional fault with finite z_min / z_max (the guard then scans grain heights).
    ZBounds,
}

impl Variant {
    pub fn name(self) -> &'static str {
        match self {
            Variant::Frictional => "frictional",
            Variant::NoRotation => "fric-norot",
            Variant::Frictionless => "frictionless",
            Variant::Gravity => "fric+gravity",
            Variant::ZBounds => "fric+zbounds",
        }
    }
}

/// The tests' slab (grains on a jittered lattice between closed rough plates, P = 1 and a
/// spring drive on the top plate) with the variant's physics switched.
pub fn slab(l: f64, layers: usize, seed: u64, v: Variant) -> State {
    let mut s = fixtures::slab(l, layers, seed);
    if v == Variant::Frictionless {
        s.config.grain_grain.mu = 0.0;
        s.config.grain_body.mu = 0.0;
    }
    s.config.rotation = v != Variant::NoRotation;
    if v == Variant::Gravity {
        s.config.gravity = Vec3::new(0.0, 0.0, -1.0);
    }
    s
}

// ----- helpers -------------------------------------------------------------------------------

pub fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

pub fn load1() -> f64 {
    load()
        .split_whitespace()
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::NAN)
}

impl Variant {
    pub fn parse(s: &str) -> Variant {
        match s {
            "frictional" => Variant::Frictional,
            "fric-norot" | "norot" => Variant::NoRotation,
            "frictionless" => Variant::Frictionless,
            "gravity" | "fric+gravity" => Variant::Gravity,
            "zbounds" | "fric+zbounds" => Variant::ZBounds,
            _ => panic!("variant: frictional, norot, frictionless, gravity or zbounds"),
        }
    }
}

/// Compress and settle: `quench_rounds` × (100 steps, then all grain velocities and spins set to
/// zero); during the first half of them the top plate is pushed with 20 × its pressure to close
/// the initial gaps quickly. Then `free` steps at P = 1 under the drive.
pub fn settle(e: &mut granfault_core::Engine, quench_rounds: u64, free: u64) {
    let zero = vec![Vec3::ZERO; e.state().n_grains];
    let set_p = |e: &mut granfault_core::Engine, factor: f64| {
        let l2 = e.state().config.lx * e.state().config.ly;
        if let Dof::Free(mut law) = e.state().bodies[1].dofs[2].clone() {
            law.constant = -factor * l2;
            e.set_body_law(1, 2, Dof::Free(law)).expect("pressure");
        }
    };
    set_p(e, 20.0);
    for k in 0..quench_rounds {
        if k == quench_rounds / 2 {
            set_p(e, 1.0);
        }
        e.steps(100).expect("settle");
        e.set_grain_velocities(&zero, Some(&zero));
        e.set_body_velocity(1, Vec3::ZERO).expect("quench");
    }
    set_p(e, 1.0);
    e.steps(free).expect("settle");
}

/// Grains below the bottom plate or above the top plate (should be 0).
pub fn escaped(s: &State) -> usize {
    let (zb, zt) = (s.bodies[0].pos.z, s.bodies[1].pos.z);
    s.pos[..s.n_grains]
        .iter()
        .filter(|p| p.z < zb - 0.5 || p.z > zt + 0.5)
        .count()
}

/// The same (settled) packing with the physics switches of `v`: μ = 0 (and no history),
/// rotations off (spins zeroed), gravity (0, 0, −10⁻³), or finite z bounds. Forces are re-evaluated by the engine.
pub fn variant_of(settled: &State, v: Variant) -> State {
    let mut s = settled.clone();
    match v {
        Variant::Frictional => {}
        Variant::NoRotation => {
            s.config.rotation = false;
            s.omega.iter_mut().for_each(|w| *w = Vec3::ZERO);
        }
        Variant::Frictionless => {
            s.config.grain_grain.mu = 0.0;
            s.config.grain_body.mu = 0.0;
            s.contacts.clear();
            s.omega.iter_mut().for_each(|w| *w = Vec3::ZERO);
        }
        Variant::Gravity => s.config.gravity = Vec3::new(0.0, 0.0, -1e-3),
        Variant::ZBounds => {
            s.config.z_min = s.bodies[0].pos.z - 3.0;
            s.config.z_max = s.bodies[1].pos.z + 3.0;
        }
    }
    if v != Variant::Frictional {
        s.forces_valid = false;
    }
    s
}

/// The benchmark system: the frictional fault of side `l` (10 l² grains), compressed and
/// settled (`quench_rounds` × 100 quenched steps at raised pressure, then `free` steps).
pub fn settled_fault(l: usize, quench_rounds: u64, free: u64, threads: usize) -> State {
    let mut e = granfault_core::Engine::new(slab(l as f64, 10, 7, Variant::Frictional), threads)
        .expect("engine");
    settle(&mut e, quench_rounds, free);
    e.export_state()
}

/// The machine's CPU ticks so far: (stolen by the hypervisor, all), summed over its CPUs
/// (`/proc/stat`; zeros where it cannot be read).
pub fn cpu_ticks() -> (f64, f64) {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let f: Vec<f64> = stat
        .lines()
        .next()
        .unwrap_or("")
        .split_whitespace()
        .skip(1)
        .filter_map(|x| x.parse().ok())
        .collect();
    // user nice system idle iowait irq softirq steal guest guest_nice (guest is in user)
    (f.get(7).copied().unwrap_or(0.0), f.iter().take(8).sum())
}

/// Percentage of the machine's CPU time stolen by the hypervisor between two [`cpu_ticks`]
/// readings: on a virtual machine, the time a vCPU wanted to run and its host ran another
/// tenant instead. A 2-thread run with 30 % stolen does not measure two cores.
pub fn steal_percent(from: (f64, f64), to: (f64, f64)) -> f64 {
    let all = to.1 - from.1;
    if all > 0.0 {
        100.0 * (to.0 - from.0) / all
    } else {
        f64::NAN
    }
}

/// User + system CPU seconds of this process (from /proc/self/stat, clock ticks of 1/100 s):
/// robust against other jobs on the machine, unlike wall time.
pub fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |k: usize| f.get(k).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    // fields after the command: state is index 0, utime index 11, stime index 12
    (ticks(11) + ticks(12)) / 100.0
}
