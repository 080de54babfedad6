//! Binary collisions against the analytic restitution and contact time (docs/model.md §1).

mod common;

use common::frictionless;
use granfault_core::accuracy::binary_collision;
use granfault_core::contact::contact_time;

/// Mean and worst relative error over 8 onset phases.
fn errors(wall: bool, steps_per_contact: f64) -> (f64, f64, f64, f64) {
    let p = frictionless(0.8);
    let meff = if wall { 1.0 } else { 0.5 };
    let tc = contact_time(p.kn, meff, p.restitution);
    let dt = tc / steps_per_contact;
    let (mut me, mut we, mut mt, mut wt) = (0.0, 0.0f64, 0.0, 0.0f64);
    let n = 8;
    for k in 0..n {
        let c = binary_collision(p, wall, 1.0, 0.0, dt, k as f64 / n as f64).unwrap();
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
