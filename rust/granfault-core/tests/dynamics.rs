//! Conservation laws and the Coulomb cap.

mod common;
use common::*;
use granfault_core::accuracy::binary_collision;
use granfault_core::contact::{ContactParams, LawKind};
use granfault_core::scheme::Scheme;

/// Oblique impacts (0–89°) of both contact laws: the Coulomb cap holds and kinetic energy never
/// grows.
#[test]
fn oblique_impacts_respect_cap_and_never_gain_energy() {
    // (law, dt): the Hertzian contact at v = v_ref = 1 is ~3× shorter
    for (law, dt) in [(LawKind::HookeSilbert, 2e-3), (LawKind::HertzMindlin, 1e-3)] {
        for wall in [false, true] {
            // dissipative contacts only: with e = 1 velocity Verlet itself moves the energy of a
            // head-on collision by ~1e-3 either way at this dt (onset phase), which is not a gain
            // of the tangential law
            for e in [0.5, 0.8, 0.95] {
                let p = ContactParams {
                    restitution: e,
                    law,
                    ..Default::default()
                };
                for deg in (0..90).step_by(3).chain([89]) {
                    for phase in [0.0, 0.37, 0.71] {
                        let c =
                            binary_collision(p, Scheme::Verlet, wall, 1.0, deg as f64, dt, phase)
                                .unwrap();
                        assert!(
                            c.cap_ratio <= 1.0 + 1e-12,
                            "cap exceeded {} at {deg}° ({law:?})",
                            c.cap_ratio
                        );
                        assert!(
                            c.energy_ratio <= 1.0 + 1e-12,
                            "energy gain {:.3e} at {deg}° (e = {e}, wall = {wall}, phase {phase}, {law:?})",
                            c.energy_ratio - 1.0
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn periodic_gas_conserves_momentum_to_roundoff() {
    let mut en = engine(gas(6, ContactParams::default(), 7), 2);
    let p0 = en.momentum();
    en.steps(5000).unwrap();
    let p1 = en.momentum();
    assert!((p1 - p0).length() < 1e-11, "momentum drift {:?}", p1 - p0);
    assert!(
        en.kinetic_rotational() > 0.0,
        "friction should spin the grains"
    );
}

#[test]
fn isolated_cluster_conserves_angular_momentum() {
    // angular momentum about the origin needs no periodic images: a small cluster in a big box
    let mut s = gas(3, ContactParams::default(), 11);
    s.config.lx = 40.0;
    s.config.ly = 40.0;
    for p in s.pos.iter_mut() {
        *p += granfault_core::Vec3::new(15.0, 15.0, 0.0);
    }
    // pack them closer so they collide: shrink the lattice towards its centre
    let c = s.pos.iter().fold(granfault_core::Vec3::ZERO, |a, p| a + *p) / s.pos.len() as f64;
    for p in s.pos.iter_mut() {
        *p = c + (*p - c) * 0.85;
    }
    let mut en = engine(s, 2);
    let l0 = en.angular_momentum();
    let p0 = en.momentum();
    en.steps(4000).unwrap();
    let l1 = en.angular_momentum();
    assert!(
        en.kinetic_rotational() > 0.0,
        "friction should spin the grains"
    );
    assert!((en.momentum() - p0).length() < 1e-11);
    assert!(
        (l1 - l0).length() < 1e-9 * (1.0 + l0.length()),
        "angular momentum drift {:?}",
        l1 - l0
    );
}

#[test]
fn elastic_frictionless_gas_conserves_energy() {
    let p = ContactParams {
        restitution: 1.0,
        mu: 0.0,
        kt: 0.0,
        ..Default::default()
    };
    let mut en = engine(gas(6, p, 3), 1);
    let e0 = en.kinetic_translational() + en.elastic_energy();
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        en.steps(200).unwrap();
        let e = en.kinetic_translational() + en.elastic_energy();
        worst = worst.max(((e - e0) / e0).abs());
    }
    // dt = 1e-3 resolves a contact (t_c = 0.05) with 50 steps: Verlet's energy error is bounded
    // and O(dt²): measured ~1e-4 relative.
    assert!(worst < 2e-3, "relative energy error {worst}");
    assert!(
        !en.has_history(),
        "a frictionless system carries no tangential history"
    );
    assert_eq!(en.history_bytes(), 0);
}

/// Relative energy-balance residual after `steps` of a state with the books open.
fn residual(mut s: granfault_core::State, dt: f64, t_end: f64) -> f64 {
    s.config.track_energy = true;
    s.config.dt = dt;
    let mut en = engine(s, 2);
    en.steps((t_end / dt).round() as u64).unwrap();
    assert!(en.state().dissipated > 0.0);
    en.energy_residual().abs() / en.energy_scale()
}

/// The residual is first order in dt (measured: gas 1.7e-2 → 3.8e-3, slab 7.0e-2 → 1.8e-2 for
/// dt / 4): the dashpots see half-step velocities and contact onsets fall between steps, the same
/// first-order error the collision tests measure on e. Required: small, and shrinking at least
/// 2.5× for a 4× smaller dt.
#[test]
fn energy_books_balance_and_converge() {
    // dissipative frictional gas (no external work): E(t) - E(0) + D = 0 up to integration error
    let g = gas(5, ContactParams::default(), 4);
    let coarse = residual(g.clone(), 2e-3, 2.0);
    let fine = residual(g, 5e-4, 2.0);
    println!("gas: residual {coarse:.2e} (dt 2e-3), {fine:.2e} (dt 5e-4)");
    assert!(coarse < 3e-2 && fine < coarse / 2.5, "{coarse} {fine}");
    // the slab: pressure and spring do work on the top plate
    let s = slab(10.0, 4, 8);
    let coarse = residual(s.clone(), 5e-3, 5.0);
    let fine = residual(s, 1.25e-3, 5.0);
    println!("slab: residual {coarse:.2e} (dt 5e-3), {fine:.2e} (dt 1.25e-3)");
    assert!(coarse < 0.1 && fine < coarse / 2.5, "{coarse} {fine}");
}

#[test]
fn energy_books_cost_nothing_when_off() {
    let mut en = engine(slab(10.0, 2, 8), 1);
    en.steps(100).unwrap();
    assert!(en.energy_residual().is_nan());
    assert_eq!(en.state().dissipated, 0.0);
}
