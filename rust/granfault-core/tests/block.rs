//! Validation tests of the single-block models (physics, integrator accuracy, determinism,
//! bad input).
use granfault_core::block::{
    integrate::EventKind, phase_diagram, run, stick_slip_reference, BlockError, BlockParams, Model,
    PhaseConfig, PlateTangential, RunConfig, Scheme,
};

fn cfg(dt: f64, t_end: f64, t_tr: f64) -> RunConfig {
    RunConfig::new(dt, t_end, t_tr)
}

/// Max |x − x_ref| of a run sampled every 0.5 against the analytic stick-slip solution.
fn stick_slip_error(scheme: Scheme, dt: f64) -> f64 {
    let p = BlockParams::defaults(Model::A);
    let mut c = cfg(dt, 100.0, 0.0);
    c.scheme = scheme;
    c.record_every = (0.5 / dt).round() as usize;
    let out = run(&p, &c).unwrap();
    let r = stick_slip_reference(&p, &out.trajectory.t).unwrap();
    out.trajectory
        .x
        .iter()
        .zip(&r.x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn event_scheme_matches_analytic_stick_slip_at_fourth_order() {
    let e1 = stick_slip_error(Scheme::EventRk4, 1e-2);
    let e2 = stick_slip_error(Scheme::EventRk4, 5e-3);
    assert!(e1 < 1e-4, "event RK4 dt=1e-2 error {e1}");
    // Halving dt gains at least 2^3.5 ≈ 11 for a 4th-order scheme.
    assert!(
        e1 / e2 > 11.0,
        "event RK4 order: e(1e-2)={e1}, e(5e-3)={e2}"
    );
}

#[test]
fn fixed_scheme_is_limited_by_stepping_over_resets() {
    let fixed = stick_slip_error(Scheme::FixedRk4, 1e-3);
    let event = stick_slip_error(Scheme::EventRk4, 1e-2);
    assert!(
        fixed > 1e3 * event,
        "fixed dt=1e-3 error {fixed} vs event dt=1e-2 error {event}"
    );
}

#[test]
fn unvibrated_block_stick_slips_below_v_star_and_slides_above() {
    // Criterion (stated in params.rs): v* = μ_s m g / sqrt(m k_t) = 0.05. Below it the block's
    // kinetic energy cannot stretch the tangential spring to the reset threshold, so it stops
    // between slips (stick-slip); above it the resets follow one another while the block keeps
    // moving at ≈ V_d (sliding, φ → 0).
    let base = BlockParams::defaults(Model::A);
    let slow = run(
        &BlockParams {
            v_d: 0.01,
            ..base.clone()
        },
        &cfg(2e-3, 600.0, 100.0),
    )
    .unwrap()
    .summary;
    assert!(
        slow.phi > 3.0 && slow.stuck_fraction > 0.5,
        "slow drive: {slow:?}"
    );
    let fast = run(
        &BlockParams {
            v_d: 0.2,
            ..base.clone()
        },
        &cfg(2e-3, 300.0, 100.0),
    )
    .unwrap()
    .summary;
    assert!(
        fast.phi < 0.01 && fast.stuck_fraction == 0.0,
        "fast drive: {fast:?}"
    );
    // Strong tangential damping (γ_t = 6, drive oscillator overdamped) suppresses stick-slip at the slow drive.
    let damped = run(
        &BlockParams {
            v_d: 0.02,
            gamma_t: 6.0,
            ..base.clone()
        },
        &cfg(2e-3, 600.0, 100.0),
    )
    .unwrap()
    .summary;
    assert!(damped.phi < 0.1, "strong damping: {damped:?}");
}

#[test]
fn stick_slip_slips_start_when_drive_force_reaches_static_friction() {
    // In the quasi-static stick phase the drive force k_d (V_d t − x) is balanced by k_t F, so
    // at every reset that starts a slip the drive force equals μ_s m g within k_t-spring jitter.
    let p = BlockParams {
        v_d: 0.005,
        ..BlockParams::defaults(Model::A)
    };
    let t: Vec<f64> = vec![400.0];
    let r = stick_slip_reference(&p, &t).unwrap();
    // Resets separated by long sticks: the first reset after a quiet interval of > 20.
    let mut starts = vec![];
    for w in r.reset_times.windows(2) {
        if w[1] - w[0] > 20.0 {
            starts.push(w[1]);
        }
    }
    assert!(
        starts.len() >= 3,
        "expected several stick phases, got resets {:?}",
        r.reset_times.len()
    );
    let at = stick_slip_reference(&p, &starts).unwrap();
    for (ti, xi) in starts.iter().zip(&at.x) {
        let drive = p.k_d * (p.v_d * ti - xi);
        assert!(
            (drive - p.mu_s * p.mass * p.g).abs() < 0.02,
            "drive force {drive} at slip onset t={ti}"
        );
    }
}

#[test]
fn reset_rule_zeroes_f_exactly_when_kt_f_reaches_mu_s_n() {
    let p = BlockParams::defaults(Model::A).with_vibration(1.0, 0.01);
    let mut c = cfg(2e-3, 60.0, 0.0);
    c.record_events = true;
    c.record_every = 1;
    let out = run(&p, &c).unwrap();
    let resets: Vec<_> = out
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Reset)
        .collect();
    assert!(resets.len() > 50);
    for e in &resets {
        let gap = (p.k_t * e.f_before.abs() - p.mu_s * e.normal).abs();
        assert!(
            gap < 1e-8,
            "reset at t={} with |k_t F| - mu_s N = {gap}",
            e.t
        );
    }
    let tr = &out.trajectory;
    for i in 0..tr.t.len() {
        if tr.mode[i] == 1 {
            assert!(
                p.k_t * tr.f_shear[i].abs() <= p.mu_s * tr.normal[i] + 1e-9,
                "Coulomb cap broken at t={}",
                tr.t[i]
            );
        } else {
            assert_eq!(
                tr.f_shear[i], 0.0,
                "F must be 0 out of loaded contact (t={})",
                tr.t[i]
            );
        }
    }
}

fn liftoffs(p: &BlockParams) -> u64 {
    run(p, &cfg(1e-3, 40.0, 10.0)).unwrap().summary.n_liftoffs
}

#[test]
fn model_a_detaches_where_a_omega_squared_crosses_g() {
    // Below the contact resonance the block lifts off once A (2πf)² exceeds g. With a finite k_n the
    // exact linear-response threshold of δ reaching 0 is A = g |k_n − mω² + iγ_nω| / (k_n ω²),
    // within 4 % of g/(2πf)² at f = 1 and within 0.5 % at f = 0.3.
    for &f in &[0.3, 1.0] {
        let base = BlockParams::defaults(Model::A).with_vibration(f, 0.0);
        let ac = base.detachment_amplitude();
        assert!((ac - base.g / (2.0 * std::f64::consts::PI * f).powi(2)).abs() < 1e-15);
        assert_eq!(
            liftoffs(&base.with_vibration(f, 0.95 * ac)),
            0,
            "f={f}: no lift-off at 0.95 A_c"
        );
        assert!(
            liftoffs(&base.with_vibration(f, 1.05 * ac)) > 0,
            "f={f}: lift-off at 1.05 A_c"
        );
    }
}

#[test]
fn models_b_and_c_reduce_to_a_on_a_flat_plate() {
    let a = BlockParams::defaults(Model::A).with_vibration(2.0, 0.03);
    let b = BlockParams {
        model: Model::B,
        amp_x: 0.0,
        ..a.clone()
    };
    let c = BlockParams {
        model: Model::C,
        amp_x: 0.0,
        p_l: a.mass * a.g,
        ..a.clone()
    };
    let rc = cfg(2e-3, 50.0, 10.0);
    let (ra, rb, rcc) = (
        run(&a, &rc).unwrap(),
        run(&b, &rc).unwrap(),
        run(&c, &rc).unwrap(),
    );
    assert_eq!(ra.final_state, rb.final_state);
    assert_eq!(ra.final_state, rcc.final_state);
    assert_eq!(ra.summary.phi, rcc.summary.phi);
}

#[test]
fn plate_tangential_is_the_printed_reading_without_slope_or_vibration() {
    let alt = |p: &BlockParams, t: PlateTangential| BlockParams {
        plate_tangential: t,
        ..p.clone()
    };
    let readings = [PlateTangential::Friction, PlateTangential::FrictionAndDrag];
    let rc = cfg(2e-3, 40.0, 5.0);
    let flat = BlockParams {
        amp_x: 0.0,
        ..BlockParams::defaults(Model::C).with_vibration(3.0, 0.01)
    };
    let still = BlockParams::defaults(Model::C);
    for p in [flat, still] {
        for t in readings {
            let (a, b) = (run(&p, &rc).unwrap(), run(&alt(&p, t), &rc).unwrap());
            assert_eq!(a.final_state, b.final_state);
            assert_eq!(a.summary, b.summary);
        }
    }
    // With a slope and a vibration each reading changes the run, and differently.
    let p = BlockParams::defaults(Model::C).with_vibration(20.0, 1e-3);
    let finals: Vec<_> = [PlateTangential::Off, readings[0], readings[1]]
        .iter()
        .map(|&t| run(&alt(&p, t), &rc).unwrap().final_state)
        .collect();
    assert_ne!(finals[0], finals[1]);
    assert_ne!(finals[1], finals[2]);
}

#[test]
fn phase_diagram_is_identical_for_one_and_two_threads() {
    let p = BlockParams::defaults(Model::C);
    let freqs = [0.5, 3.0, 20.0];
    let amps = [1e-4, 1e-2];
    let mut c = PhaseConfig {
        t_transient: 10.0,
        t_avg: 30.0,
        ..PhaseConfig::default()
    };
    c.threads = 1;
    let one = phase_diagram(&p, &freqs, &amps, &c).unwrap();
    c.threads = 2;
    let two = phase_diagram(&p, &freqs, &amps, &c).unwrap();
    assert_eq!(one, two);
    assert_eq!(one.len(), 6);
    assert_eq!((one[1].freq, one[1].amp), (0.5, 1e-2));
}

#[test]
fn bad_inputs_are_refused_with_the_parameter_named() {
    let ok = BlockParams::defaults(Model::A);
    let name_of = |r: Result<(), BlockError>| match r {
        Err(BlockError::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    assert_eq!(
        name_of(
            BlockParams {
                amp: -1.0,
                ..ok.clone()
            }
            .validate()
        ),
        "amp"
    );
    assert_eq!(
        name_of(
            BlockParams {
                freq: 0.0,
                ..ok.clone()
            }
            .validate()
        ),
        "freq"
    );
    assert_eq!(
        name_of(
            BlockParams {
                g: -1.0,
                ..ok.clone()
            }
            .validate()
        ),
        "g"
    );
    assert_eq!(
        name_of(
            BlockParams {
                mu_s: -0.1,
                ..ok.clone()
            }
            .validate()
        ),
        "mu_s"
    );
    assert_eq!(
        name_of(
            BlockParams {
                k_n: f64::NAN,
                ..ok.clone()
            }
            .validate()
        ),
        "k_n"
    );
    assert_eq!(
        name_of(
            BlockParams {
                amp_x: 0.1,
                ..ok.clone()
            }
            .validate()
        ),
        "amp_x"
    );
    let c = BlockParams {
        model: Model::C,
        p_l: 0.0,
        ..BlockParams::defaults(Model::C)
    };
    assert_eq!(name_of(c.validate()), "p_l");
    assert_eq!(name_of(cfg(0.0, 10.0, 0.0).validate()), "dt");
    assert_eq!(name_of(cfg(-1e-3, 10.0, 0.0).validate()), "dt");
    assert_eq!(name_of(cfg(1e-3, 10.0, 10.0).validate()), "t_transient");
    assert!(matches!(
        run(&ok, &cfg(0.0, 1.0, 0.0)),
        Err(BlockError::InvalidParameter { name: "dt", .. })
    ));
    assert!(matches!(
        Model::parse("D"),
        Err(BlockError::InvalidParameter { name: "model", .. })
    ));
}

#[test]
fn a_far_too_large_step_is_reported_not_panicking() {
    let p = BlockParams {
        k_n: 1e8,
        ..BlockParams::defaults(Model::A)
    }
    .with_vibration(1.0, 1e-3);
    assert!(matches!(
        run(&p, &cfg(0.05, 50.0, 0.0)),
        Err(BlockError::Unstable { .. })
    ));
}

#[test]
fn event_scheme_matches_analytic_bouncing_on_the_vibrating_plate() {
    use granfault_core::block::bouncing_reference;
    let f = 1.0;
    let p = BlockParams::defaults(Model::A)
        .with_vibration(f, 2.0 / (2.0 * std::f64::consts::PI * f).powi(2));
    let mut c = cfg(1e-3, 5.0, 0.0);
    c.record_every = 100;
    c.record_events = true;
    let out = run(&p, &c).unwrap();
    let r = bouncing_reference(&p, &out.trajectory.t).unwrap();
    let err = out
        .trajectory
        .z
        .iter()
        .zip(&r.z)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-6, "z error {err}");
    let touch: Vec<f64> = out
        .events
        .iter()
        .filter(|e| e.kind == EventKind::TouchDown)
        .map(|e| e.t)
        .collect();
    assert_eq!(touch.len(), r.touchdown_times.len());
    assert!(
        touch.len() >= 4,
        "expected a bounce per cycle, got {}",
        touch.len()
    );
    for (a, b) in touch.iter().zip(&r.touchdown_times) {
        assert!((a - b).abs() < 1e-6, "touch-down at {a} vs exact {b}");
    }
    let mut cf = c.clone();
    cf.scheme = Scheme::FixedRk4;
    let fixed = run(&p, &cf).unwrap();
    let err_fixed = fixed
        .trajectory
        .z
        .iter()
        .zip(&r.z)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err_fixed > 100.0 * err, "fixed {err_fixed} vs event {err}");
}
