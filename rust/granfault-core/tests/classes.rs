//! Per-body contact classes and the grains' viscous damping (docs/model.md §1, §7).

mod common;

use common::{engine, frictionless, same_bits, slab};
use granfault_core::builder::{BodySpec, Builder};
use granfault_core::contact::ContactParams;
use granfault_core::math::Vec3;
use granfault_core::{snapshot, Config, Engine};

fn sphere_body(at: Vec3, contact: Option<ContactParams>) -> BodySpec {
    BodySpec {
        contact,
        ..BodySpec::fixed_sphere(at, 1.0)
    }
}

/// Two grains fall head-on (no gravity) onto two fixed single-sphere bodies: one with the
/// default grain–body class (e = 0.9), one with its own (e = 0.5). Each rebounds with its
/// body's restitution (200 steps per contact: the dashpot's first-order error is 5e-3 at
/// e = 0.5, measured 1.9e-2 at 50 steps).
#[test]
fn each_body_collides_with_its_own_restitution() {
    let mut cfg = Config::new(8.0, 8.0);
    cfg.grain_grain = frictionless(0.8);
    cfg.grain_body = frictionless(0.9);
    cfg.dt = std::f64::consts::PI / (2000.0f64).sqrt() / 200.0;
    let mut b = Builder::new(cfg);
    let v0 = -1.0;
    b.grain(Vec3::new(2.0, 2.0, 1.6), Vec3::new(0.0, 0.0, v0), 0.5, 1.0);
    b.grain(Vec3::new(6.0, 6.0, 1.6), Vec3::new(0.0, 0.0, v0), 0.5, 1.0);
    b.body(sphere_body(Vec3::new(2.0, 2.0, 0.0), None));
    b.body(sphere_body(
        Vec3::new(6.0, 6.0, 0.0),
        Some(frictionless(0.5)),
    ));
    let mut e = engine(b.build().unwrap(), 1);
    e.steps((2.0 / e.state().config.dt) as u64).unwrap();
    let s = e.state();
    let (e1, e2) = (s.vel[0].z / -v0, s.vel[1].z / -v0);
    assert!((e1 - 0.9).abs() < 1e-2, "default class: e = {e1}");
    assert!((e2 - 0.5).abs() < 1e-2, "own class: e = {e2}");
    // the time step checks see the body's class: a stiffer own class limits dt
    let mut stiff = s.clone();
    stiff.bodies[1].contact = Some(ContactParams {
        kn: 2.0e8,
        ..frictionless(0.5)
    });
    let err = Engine::new(stiff, 1)
        .err()
        .expect("dt too coarse for the stiff class");
    assert!(err.to_string().contains("body"), "{err}");
}

/// A body given its own class equal to the shared one moves the grain–body pairs to the scalar
/// law: the run keeps the same bits, on 1 and 2 threads.
#[test]
fn own_class_equal_to_shared_keeps_the_bits() {
    let base = slab(10.0, 4, 7);
    let mut own = base.clone();
    let gb = own.config.grain_body;
    for b in &mut own.bodies {
        b.contact = Some(gb);
    }
    for threads in [1, 2] {
        let (mut a, mut b) = (engine(base.clone(), threads), engine(own.clone(), threads));
        a.steps(400).unwrap();
        b.steps(400).unwrap();
        let mut sb = b.export_state();
        for body in &mut sb.bodies {
            body.contact = None;
        }
        assert!(same_bits(&a.export_state(), &sb), "threads = {threads}");
    }
}

/// A free grain in the bath: v(t) → v0 exp(−η t) at first order in dt (the drag reads the
/// half-step velocity, as the dashpots: error ≈ η² t dt / 2 · v), and the energy books account
/// the drag's loss.
#[test]
fn damping_decays_a_free_grain_exponentially() {
    let eta = 0.5;
    let run = |dt: f64| {
        let mut cfg = Config::new(8.0, 8.0);
        cfg.damping = eta;
        cfg.track_energy = true;
        cfg.dt = dt;
        let mut b = Builder::new(cfg);
        b.grain(Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, 0.0, 0.0), 0.5, 1.0);
        b.grain(Vec3::new(5.0, 5.0, 5.0), Vec3::ZERO, 0.5, 1.0);
        let mut e = engine(b.build().unwrap(), 1);
        e.steps((2.0 / dt).round() as u64).unwrap();
        let v = e.state().vel[0].x;
        let lost = 0.5 * (1.0 - v * v);
        let dissipated = e.state().dissipated;
        assert!(
            (dissipated - lost).abs() < 1e-3 * lost,
            "dissipated {dissipated} against the kinetic energy lost {lost}"
        );
        (v - (-eta * 2.0f64).exp()).abs()
    };
    let (coarse, fine) = (run(1e-3), run(5e-4));
    assert!(coarse < 3e-4, "error {coarse}");
    let order = (coarse / fine).log2();
    assert!((order - 1.0).abs() < 0.1, "order {order}");
}

/// Damping and body classes survive a snapshot, and the restored system continues bit for bit.
#[test]
fn snapshot_keeps_damping_and_classes() {
    let mut s = slab(10.0, 3, 11);
    s.config.damping = 0.25;
    s.bodies[0].contact = Some(ContactParams {
        restitution: 0.5,
        ..s.config.grain_body
    });
    let mut a = engine(s, 1);
    a.steps(100).unwrap();
    let bytes = snapshot::to_bytes(&a.export_state());
    let restored = snapshot::from_bytes(&bytes).unwrap();
    assert_eq!(restored.config.damping, 0.25);
    assert_eq!(restored.bodies[0].contact.unwrap().restitution, 0.5);
    let mut b = engine(restored, 1);
    a.steps(200).unwrap();
    b.steps(200).unwrap();
    assert!(same_bits(&a.export_state(), &b.export_state()));
}
