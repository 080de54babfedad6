//! Reference cases with analytic answers, shared by the tests and the accuracy reports.

use crate::builder::{BodySpec, Builder};
use crate::contact::ContactParams;
use crate::engine::Engine;
use crate::error::Result;
use crate::math::Vec3;
use crate::scheme::Scheme;
use crate::state::Config;

/// What a binary collision measured.
#[derive(Debug, Clone, Copy)]
pub struct Collision {
    /// Normal restitution: −(relative normal velocity after)/(before).
    pub restitution: f64,
    /// Contact duration, with onset and end located by linear interpolation of the overlap.
    pub duration: f64,
    /// Kinetic energy after over before (translational + rotational).
    pub energy_ratio: f64,
    /// Largest |F_t| / (μ |F_n|) seen during the contact (≤ 1 when the cap holds).
    pub cap_ratio: f64,
}

/// Collide grain 0 (radius 1/2, mass 1) with a second grain (`wall = false`) or with an
/// immovable sphere of a fixed body (`wall = true`). The approach speed is `v0`; the impact
/// angle `angle_deg` is measured from the normal (0 = head on). `phase` in [0, 1) shifts the
/// contact onset within a time step; `scheme` integrates it.
pub fn binary_collision(
    params: ContactParams,
    scheme: Scheme,
    wall: bool,
    v0: f64,
    angle_deg: f64,
    dt: f64,
    phase: f64,
) -> Result<Collision> {
    let mut cfg = Config::new(20.0, 20.0);
    cfg.grain_grain = params;
    cfg.grain_body = params;
    cfg.dt = dt;
    cfg.scheme = scheme;
    cfg.min_contact_steps = 1.0;
    cfg.skin = 0.5;
    let a = angle_deg.to_radians();
    // grain 0 moves along +z towards the target; its offset b = sin(a) along x sets the angle
    let gap = v0 * dt * (3.0 + phase);
    let target = Vec3::new(10.0, 10.0, 10.0);
    let start = target + Vec3::new(a.sin(), 0.0, -(a.cos() + gap));
    let mut b = Builder::new(cfg);
    let vel = Vec3::new(0.0, 0.0, v0);
    b.grain(start, vel, 0.5, 1.0);
    if wall {
        b.body(BodySpec::fixed_sphere(target, 1.0));
    } else {
        b.grain(target, Vec3::ZERO, 0.5, 1.0);
    }
    let mut e = Engine::new(b.build()?, 1)?;
    let normal_vel = |e: &Engine| -> (f64, Vec3) {
        let s = e.state();
        let d = s.pos[0] - s.pos[1];
        let n = d / d.length();
        ((s.vel[0] - s.vel[1]).dot(n), n)
    };
    let overlap = |e: &Engine| 1.0 - (e.state().pos[0] - e.state().pos[1]).length();
    let ke = |e: &Engine| e.kinetic_translational() + e.kinetic_rotational();
    let ke0 = ke(&e);
    let mut prev = overlap(&e);
    let mut t_on = None;
    let mut t_off = None;
    let mut vn_before = None;
    let mut cap_ratio: f64 = 0.0;
    let max_steps = (50.0 / (v0 * dt)).ceil() as u64 + 200_000;
    for _ in 0..max_steps {
        let t0 = e.state().time;
        let (vn, _) = normal_vel(&e);
        e.steps(1)?;
        let ov = overlap(&e);
        if prev <= 0.0 && ov > 0.0 && t_on.is_none() {
            vn_before = Some(vn);
            t_on = Some(t0 + dt * (-prev) / (ov - prev));
        }
        if t_on.is_some() && ov > 0.0 && params.mu > 0.0 {
            for (_, _, delta, f) in e.contacts() {
                let (_, n) = normal_vel(&e);
                let _ = delta;
                let fnorm = f.dot(n);
                let ft = (f - n * fnorm).length();
                if fnorm.abs() > 0.0 {
                    cap_ratio = cap_ratio.max(ft / (params.mu * fnorm.abs()));
                }
            }
        }
        if t_on.is_some() && prev > 0.0 && ov <= 0.0 {
            t_off = Some(t0 + dt * prev / (prev - ov));
            break;
        }
        prev = ov;
    }
    let (t_on, t_off) = match (t_on, t_off) {
        (Some(a), Some(b)) => (a, b),
        _ => {
            return Err(crate::error::invalid(
                "v0",
                "the grains never separated; raise v0",
            ))
        }
    };
    let (vn_after, _) = normal_vel(&e);
    Ok(Collision {
        restitution: -vn_after / vn_before.unwrap(),
        duration: t_off - t_on,
        energy_ratio: ke(&e) / ke0,
        cap_ratio,
    })
}
