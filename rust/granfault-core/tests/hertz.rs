//! The Hertz–Mindlin law in the engine against the closed forms of its binary collision
//! (`contact::hertz`; docs/model.md §1).

mod common;

use common::{engine, gas, same_bits, slab};
use granfault_core::accuracy::binary_collision;
use granfault_core::contact::hertz::{collision, gamma_n, t_star};
use granfault_core::contact::{ContactParams, LawKind};
use granfault_core::scheme::Scheme;

/// The review's stiffness, frictionless, e = 0.8 at v_ref = 1.
fn hertz(mu: f64) -> ContactParams {
    ContactParams {
        law: LawKind::HertzMindlin,
        kt: 2000.0 * 2.0 / 7.0,
        mu,
        v_ref: 1.0,
        ..Default::default()
    }
}

/// The restitution and duration a collision at speed `v` has with the class's fixed γ_n (the
/// one that gives e at v_ref): ζ(v) = γ_n t*(v) sqrt(R* v t*(v)).
fn predicted(p: ContactParams, meff: f64, reff: f64, v: f64) -> (f64, f64) {
    let g = gamma_n(&p, meff, reff);
    let at_v = ContactParams { v_ref: v, ..p };
    let ts = t_star(&at_v, meff, reff);
    let c = collision(g * ts * (reff * v * ts).sqrt());
    (c.restitution, c.duration * ts)
}

/// Head-on grain–grain and grain–wall collisions over two decades of impact speed: the engine's
/// restitution and contact time follow the closed form (e exact at v_ref, falling slowly with
/// v; t_c ∝ v^(−1/5) up to the change of the damping), to the first-order error of the scheme.
/// Asserted at t_c/dt = 50: within 1.5 % (e) and 0.5 % (t_c) at v = 0.01, 0.1 and 1 (at 10 the
/// overlap would pass the 0.2 d guard); the errors at t_c/dt = 10, 20, 50 are printed by
/// `hertzian_collision_error_against_steps_per_contact`.
#[test]
fn binary_collision_follows_the_hertzian_closed_form() {
    let p = hertz(0.0);
    for (wall, meff, reff) in [(false, 0.5, 0.25), (true, 1.0, 0.25)] {
        let mut durations = Vec::new();
        for v in [0.01, 0.1, 1.0] {
            let (e, tc) = predicted(p, meff, reff, v);
            let dt = tc / 50.0;
            let (mut me, mut mt) = (0.0, 0.0);
            for k in 0..8 {
                let c =
                    binary_collision(p, Scheme::Verlet, wall, v, 0.0, dt, k as f64 / 8.0).unwrap();
                me += (c.restitution - e).abs() / e / 8.0;
                mt += (c.duration - tc).abs() / tc / 8.0;
            }
            assert!(
                me < 1.5e-2,
                "wall {wall}, v {v}: e error {me:.2e} (closed form {e:.4})"
            );
            assert!(mt < 5e-3, "wall {wall}, v {v}: t_c error {mt:.2e}");
            durations.push(tc);
        }
        // two decades of speed: the duration falls by ≈ 100^(1/5) = 2.5 (the damping's change
        // with v moves it by a few per cent)
        let ratio = durations[0] / durations[2];
        assert!(
            (ratio / 100f64.powf(0.2) - 1.0).abs() < 0.1,
            "t_c(0.01)/t_c(1) = {ratio}"
        );
        // the restitution is the class's e at v_ref = 1 and falls with the speed
        let (e001, _) = predicted(p, meff, reff, 0.01);
        let (e01, _) = predicted(p, meff, reff, 0.1);
        let (e1, _) = predicted(p, meff, reff, 1.0);
        assert!(
            (e1 - 0.8).abs() < 1e-9 && e001 > e01 && e01 > e1,
            "{e001} {e01} {e1}"
        );
    }
}

/// A dense frictional Hertzian packing (the sheared slab, 10⁴ steps): the same bits on 1 and 2
/// threads and after a snapshot; a frictionless Hertzian gas carries no tangential history.
#[test]
fn hertzian_systems_are_deterministic_and_frictionless_ones_keep_no_history() {
    let mut s = slab(10.0, 4, 5);
    for c in [&mut s.config.grain_grain, &mut s.config.grain_body] {
        c.law = LawKind::HertzMindlin;
    }
    s.config.dt = granfault_core::validate::auto_dt(&s).unwrap();
    let mut one = engine(s.clone(), 1);
    let mut two = engine(s.clone(), 2);
    one.steps(10_000).unwrap();
    two.steps(10_000).unwrap();
    assert!(same_bits(&one.export_state(), &two.export_state()));
    let bytes = granfault_core::snapshot::to_bytes(&one.export_state());
    let back = granfault_core::snapshot::from_bytes(&bytes).unwrap();
    assert_eq!(back.config.grain_grain.law, LawKind::HertzMindlin);
    let mut restored = engine(back, 1);
    one.steps(1000).unwrap();
    restored.steps(1000).unwrap();
    assert!(same_bits(&one.export_state(), &restored.export_state()));
    assert!(one
        .export_state()
        .contacts
        .iter()
        .any(|c| c.xi.length() > 0.0));

    let mut f = gas(6, hertz(0.0), 5);
    f.config.dt = granfault_core::validate::auto_dt(&f).unwrap();
    let mut fl = engine(f, 1);
    fl.steps(2000).unwrap();
    assert!(
        fl.export_state().contacts.is_empty(),
        "a frictionless system keeps no history"
    );
}

/// One contact law per system: a grain–body class with another law is refused, naming it.
#[test]
fn mixed_laws_are_refused() {
    let mut s = gas(3, hertz(0.2), 1);
    s.config.grain_body = ContactParams::default();
    s.config.dt = 1e-3;
    let err = granfault_core::Engine::new(s, 1).err().expect("mixed laws");
    assert!(err.to_string().contains("grain_body.law"), "{err}");
}

/// The error of the engine's Hertzian collision against the closed form at 10, 20 and 50 steps
/// per contact (grain–grain, v = v_ref = 1, mean over 8 onset phases): first order in dt, as
/// the Hooke law's (the dashpot reads the half-step velocity).
#[test]
fn hertzian_collision_error_against_steps_per_contact() {
    let p = hertz(0.0);
    let (e, tc) = predicted(p, 0.5, 0.25, 1.0);
    let mut errs = Vec::new();
    for steps in [10.0, 20.0, 50.0] {
        let (mut me, mut mt) = (0.0, 0.0);
        for k in 0..8 {
            let c = binary_collision(
                p,
                Scheme::Verlet,
                false,
                1.0,
                0.0,
                tc / steps,
                k as f64 / 8.0,
            )
            .unwrap();
            me += (c.restitution - e).abs() / e / 8.0;
            mt += (c.duration - tc).abs() / tc / 8.0;
        }
        println!("t_c/dt = {steps}: restitution error {me:.2e}, contact time error {mt:.2e}");
        errs.push(me);
    }
    // first order: five times the steps, at least three times less error
    assert!(errs[0] > 3.0 * errs[2], "{errs:?}");
}
