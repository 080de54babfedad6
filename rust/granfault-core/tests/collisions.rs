//! Binary collisions against the analytic restitution and contact time (docs/model.md §1).

mod common;

use common::frictionless;
use granfault_core::accuracy::binary_collision;
use granfault_core::contact::contact_time;
use granfault_core::scheme::Scheme;

/// Mean and worst relative error over 8 onset phases.
fn errors(wall: bool, steps_per_contact: f64) -> (f64, f64, f64, f64) {
    let p = frictionless(0.8);
    let meff = if wall { 1.0 } else { 0.5 };
    let tc = contact_time(p.kn, meff, p.restitution);
    let dt = tc / steps_per_contact;
    let (mut me, mut we, mut mt, mut wt) = (0.0, 0.0f64, 0.0, 0.0f64);
    let n = 8;
    for k in 0..n {
        let c =
            binary_collision(p, Scheme::Verlet, wall, 1.0, 0.0, dt, k as f64 / n as f64).unwrap();
        let ee = (c.restitution - 0.8).abs() / 0.8;
        let et = (c.duration - tc).abs() / tc;
        me += ee / n as f64;
        mt += et / n as f64;
        we = we.max(ee);
        wt = wt.max(et);
    }
    (me, we, mt, wt)
}

#[test]
fn head_on_restitution_and_duration_converge() {
    // Measured (relative error, mean over 8 onset phases | worst), grain-grain, e = 0.8:
    //   t_c/dt =  10: e 1.7e-2 | 4.5e-2   t_c 1.6e-2 | 1.6e-2
    //   t_c/dt =  20: e 7.7e-3 | 2.0e-2   t_c 6.6e-3 | 6.7e-3
    //   t_c/dt =  50: e 2.3e-3 | 7.7e-3   t_c 2.4e-3 | 2.4e-3
    //   t_c/dt = 100: e 1.1e-3 | 3.8e-3   t_c 1.2e-3 | 1.2e-3
    // (grain-wall the same within 30 %). Velocity Verlet with half-step dashpot velocities is
    // first order here; the bounds sit just above the worst case and each refinement must help.
    for wall in [false, true] {
        let mut last = f64::INFINITY;
        for (steps, tol_e, tol_t) in [
            (10.0, 0.05, 0.02),
            (20.0, 0.025, 0.01),
            (50.0, 0.01, 0.004),
            (100.0, 0.005, 0.002),
        ] {
            let (me, we, mt, wt) = errors(wall, steps);
            println!("wall={wall} t_c/dt={steps}: e err mean {me:.2e} max {we:.2e}; t_c err mean {mt:.2e} max {wt:.2e}");
            assert!(
                we < tol_e,
                "restitution error {we} at t_c/dt = {steps} (wall = {wall})"
            );
            assert!(
                wt < tol_t,
                "duration error {wt} at t_c/dt = {steps} (wall = {wall})"
            );
            assert!(me < last, "error did not shrink with dt");
            last = me;
        }
    }
}

/// Relative errors of e over `n` onset phases (k + 1/2)/n, grain–grain, with `scheme`:
/// (mean, standard deviation, worst |error|).
fn phase_errors(scheme: Scheme, e: f64, steps_per_contact: f64, n: usize) -> (f64, f64, f64) {
    let p = frictionless(e);
    let dt = contact_time(p.kn, 0.5, e) / steps_per_contact;
    let errs: Vec<f64> = (0..n)
        .map(|k| {
            let phase = (k as f64 + 0.5) / n as f64;
            let c = binary_collision(p, scheme, false, 1.0, 0.0, dt, phase).unwrap();
            c.restitution / e - 1.0
        })
        .collect();
    let mean = errs.iter().sum::<f64>() / n as f64;
    let var = errs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
    let worst = errs.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    (mean, var.sqrt(), worst)
}

/// Order of convergence log2(err(s)/err(2s)) over two halvings of dt.
fn orders(err: impl Fn(f64) -> f64, s0: f64) -> (f64, f64) {
    let (a, b, c) = (err(s0), err(2.0 * s0), err(4.0 * s0));
    println!(
        "  errors at t_c/dt = {s0}, {}, {}: {a:.3e} {b:.3e} {c:.3e}",
        2.0 * s0,
        4.0 * s0
    );
    ((a / b).log2(), (b / c).log2())
}

/// Each scheme's order on the analytic binary collision (the restitution over onset phases,
/// at t_c/dt = 10, 20, 40 unless said), asserted within the stated bands:
/// - Verlet: the spread of e over 16 onset phases (e = 0.8) is first order (the dashpot's jump
///   at the onset, an impulse error γ_n v dt of random phase): order in [0.8, 1.3] (measured
///   1.24, 1.03);
/// - onset: the spread over 256 phases is of order 1.5–2 (band [1.3, 2.2], measured 1.55,
///   1.80): what is left are the few phases whose last step lies in the band where the end of
///   the contact cannot be judged (see `onset_normal`), a band of width ~γ_n dt/m_eff whose
///   error is itself first order — so onset's worst error over the phases is first order too
///   (band [0.8, 1.2], measured 1.09, 1.04) and at most 0.6 of Verlet's (measured 0.50, 0.52,
///   0.52);
/// - the elastic collision's worst error (e = 1, 16 phases) is fourth order with onset, against
///   Verlet's third (bands [3.5, 5] and [2.5, 4.5]; measured 4.02, 4.01 and 2.93, 3.02);
/// - the mean error of e = 0.8 (16 phases, t_c/dt = 20, 40, 80) stays first order in both (the
///   dashpot reads the half-step velocity; bands [0.5, 1.5] and [0.7, 1.3], measured 1.16,
///   1.08 and 0.75, 0.91).
#[test]
fn each_scheme_converges_at_its_order() {
    let spread = |s: Scheme, n: usize| move |spc: f64| phase_errors(s, 0.8, spc, n).1;
    let worst = |s: Scheme| move |spc: f64| phase_errors(s, 0.8, spc, 256).2;
    let worst_elastic = |s: Scheme| move |spc: f64| phase_errors(s, 1.0, spc, 16).2;
    let mean = |s: Scheme| move |spc: f64| phase_errors(s, 0.8, spc, 16).0.abs();
    let check = |name: &str, (p1, p2): (f64, f64), lo: f64, hi: f64| {
        println!("{name}: orders {p1:.2} {p2:.2}");
        assert!(
            p1 >= lo && p1 <= hi && p2 >= lo && p2 <= hi,
            "{name}: orders {p1:.2}, {p2:.2} outside [{lo}, {hi}]"
        );
    };
    check(
        "verlet spread",
        orders(spread(Scheme::Verlet, 16), 10.0),
        0.8,
        1.3,
    );
    check(
        "onset spread",
        orders(spread(Scheme::Onset, 256), 10.0),
        1.3,
        2.2,
    );
    check("onset worst", orders(worst(Scheme::Onset), 10.0), 0.8, 1.2);
    for spc in [10.0, 20.0, 40.0] {
        let (o, v) = (worst(Scheme::Onset)(spc), worst(Scheme::Verlet)(spc));
        println!("worst error at t_c/dt = {spc}: onset {o:.3e}, verlet {v:.3e}");
        assert!(
            o < 0.6 * v,
            "onset's worst error {o} against Verlet's {v} at {spc}"
        );
    }
    check(
        "verlet elastic worst",
        orders(worst_elastic(Scheme::Verlet), 10.0),
        2.5,
        4.5,
    );
    check(
        "onset elastic worst",
        orders(worst_elastic(Scheme::Onset), 10.0),
        3.5,
        5.0,
    );
    check("verlet mean", orders(mean(Scheme::Verlet), 20.0), 0.5, 1.5);
    check("onset mean", orders(mean(Scheme::Onset), 20.0), 0.7, 1.3);
}
