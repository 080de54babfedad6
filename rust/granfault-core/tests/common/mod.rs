//! Systems shared by the integration tests.
#![allow(dead_code)]

use granfault_core::body::{Dof, ForceLaw, Spring};
use granfault_core::builder::{BodySpec, Builder};
use granfault_core::contact::ContactParams;
use granfault_core::math::Vec3;
use granfault_core::{Config, Engine, State};

/// Small deterministic generator (splitmix64) so the tests need no crate.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A periodic gas of `n` grains on a loose lattice with random velocities (no bodies).
pub fn gas(n_side: usize, params: ContactParams, seed: u64) -> State {
    let l = n_side as f64 * 1.25;
    let mut cfg = Config::new(l, l);
    cfg.grain_grain = params;
    cfg.grain_body = params;
    cfg.dt = 1e-3;
    let mut b = Builder::new(cfg);
    let mut r = Rng(seed);
    for i in 0..n_side {
        for j in 0..n_side {
            for k in 0..n_side {
                let p = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * 1.25;
                let v = Vec3::new(r.next() - 0.5, r.next() - 0.5, r.next() - 0.5) * 2.0;
                b.grain(p, v, 0.5, 1.0);
            }
        }
    }
    let mut s = b.build().unwrap();
    s.config.z_min = f64::NEG_INFINITY;
    s
}

/// Grains between a fixed rough bottom plate and a top plate under pressure and a spring drive:
/// a miniature fault (lx = ly = `l`, `layers` of grains).
pub fn slab(l: f64, layers: usize, seed: u64) -> State {
    let mut cfg = Config::new(l, l);
    cfg.grain_grain = ContactParams::default();
    cfg.grain_body = ContactParams::default();
    cfg.dt = 5e-3;
    let mut r = Rng(seed);
    let mut b = Builder::new(cfg);
    let n = l as usize;
    for k in 0..layers {
        for i in 0..n {
            for j in 0..n {
                let jitter = Vec3::new(r.next() - 0.5, r.next() - 0.5, r.next() - 0.5) * 0.02;
                let p = Vec3::new(i as f64 + 0.5, j as f64 + 0.5, 1.5 + k as f64 * 1.02) + jitter;
                let v = Vec3::new(r.next() - 0.5, r.next() - 0.5, r.next() - 0.5) * 0.5;
                b.grain(p, v, 0.5, 1.0);
            }
        }
    }
    // rough layer (random x, y, δz toward the gouge) closed by a lattice of touching spheres
    // d/2 behind it, as the fault scene builds its plates (a random layer alone leaks grains)
    let plate = |z0: f64, sign: f64, r: &mut Rng| -> Vec<Vec3> {
        let mut p: Vec<Vec3> = (0..(l * l) as usize)
            .map(|_| Vec3::new(r.next() * l, r.next() * l, z0 + sign * 0.5 * r.next()))
            .collect();
        for i in 0..n {
            for j in 0..n {
                p.push(Vec3::new(i as f64 + 0.5, j as f64 + 0.5, z0 - sign * 0.5));
            }
        }
        p
    };
    let bottom = plate(-0.2, 1.0, &mut r);
    let ztop = 1.5 + (layers - 1) as f64 * 1.02 + 1.5;
    let top = plate(ztop, -1.0, &mut r);
    let nb = bottom.len();
    b.body(BodySpec {
        positions: bottom,
        radii: vec![0.5; nb],
        mass: None,
        inertia_z: None,
        reference: None,
        dofs: [Dof::Fixed, Dof::Fixed, Dof::Fixed],
        rot: Dof::Fixed,
        contact: None,
    });
    let nt = top.len();
    b.body(BodySpec {
        positions: top,
        radii: vec![0.5; nt],
        mass: None,
        inertia_z: None,
        reference: None,
        dofs: [
            Dof::Free(ForceLaw {
                constant: 0.0,
                spring: Some(Spring {
                    k: 1.0,
                    anchor: 0.0,
                    velocity: 0.5,
                    t_ref: 0.0,
                }),
                pulses: vec![],
            }),
            Dof::Fixed,
            Dof::Free(ForceLaw {
                constant: -l * l,
                spring: None,
                pulses: vec![],
            }),
        ],
        rot: Dof::Fixed,
        contact: None,
    });
    let mut s = b.build().unwrap();
    // the drive anchor starts at the plate
    let x0 = s.bodies[1].pos.x;
    if let Dof::Free(law) = &mut s.bodies[1].dofs[0] {
        law.spring.as_mut().unwrap().anchor = x0;
    }
    s
}

pub fn engine(s: State, threads: usize) -> Engine {
    Engine::new(s, threads).unwrap()
}

/// Bitwise equality of the dynamic parts of two states.
pub fn same_bits(a: &State, b: &State) -> bool {
    let v = |x: &[Vec3]| {
        x.iter()
            .flat_map(|p| p.to_array())
            .map(f64::to_bits)
            .collect::<Vec<_>>()
    };
    a.step == b.step
        && a.time.to_bits() == b.time.to_bits()
        && v(&a.pos) == v(&b.pos)
        && v(&a.vel) == v(&b.vel)
        && v(&a.omega) == v(&b.omega)
        && v(&a.force) == v(&b.force)
        && a.image == b.image
        && a.bodies == b.bodies
}

/// The frictionless contact of the collision tests: k_n = 2000, restitution `e`.
pub fn frictionless(e: f64) -> ContactParams {
    ContactParams {
        kn: 2000.0,
        kt: 0.0,
        restitution: e,
        gamma_t: 0.0,
        mu: 0.0,
        ..Default::default()
    }
}
