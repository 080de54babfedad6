//! Input checks and the stability guard.

mod common;
use common::*;
use granfault_core::body::Dof;
use granfault_core::contact::ContactParams;
use granfault_core::error::{Error, Instability};
use granfault_core::{Engine, Vec3};

fn param_name(e: Error) -> String {
    match e {
        Error::InvalidParameter { name, .. } => name,
        other => panic!("expected InvalidParameter, got {other}"),
    }
}

#[test]
fn coarse_dt_is_refused_and_names_dt() {
    let mut s = slab(10.0, 2, 1);
    s.config.dt = 0.02; // t_0 = 0.0497 for grain-grain: 2.5 steps
    let e = Engine::new(s.clone(), 1).err().unwrap();
    assert_eq!(param_name(e.clone()), "dt");
    assert!(e.to_string().contains("dt <="), "{e}");
    // an explicit override lowers the limit
    s.config.min_contact_steps = 2.0;
    assert!(Engine::new(s, 1).is_ok());
}

#[test]
fn strong_damping_and_elastic_limits_run() {
    for e in [0.05, 1.0] {
        let p = ContactParams {
            restitution: e,
            ..Default::default()
        };
        let mut s = gas(4, p, 2);
        s.config.grain_grain = p;
        s.config.dt = granfault_core::validate::auto_dt(&s).unwrap();
        let mut en = Engine::new(s, 1).unwrap();
        en.steps(2000).unwrap();
        assert!(en.kinetic_translational().is_finite());
    }
}

/// A way to spoil a state, and the parameter the error must name.
type Spoil = (Box<dyn Fn(&mut granfault_core::State)>, &'static str);

#[test]
fn bad_values_name_their_parameter() {
    let base = slab(10.0, 2, 1);
    let cases: Vec<Spoil> = vec![
        (
            Box::new(|s| s.config.grain_grain.restitution = 0.0),
            "grain_grain.restitution",
        ),
        (
            Box::new(|s| s.config.grain_body.restitution = 1.2),
            "grain_body.restitution",
        ),
        (
            Box::new(|s| s.config.grain_grain.mu = -0.1),
            "grain_grain.mu",
        ),
        (Box::new(|s| s.config.dt = -1.0), "dt"),
        (Box::new(|s| s.config.dt = f64::NAN), "dt"),
        (Box::new(|s| s.radius[0] = -0.5), "radii"),
        (Box::new(|s| s.mass[3] = 0.0), "masses"),
        (Box::new(|s| s.pos[2].x = f64::NAN), "positions"),
        (Box::new(|s| s.config.lx = 2.0), "lx"),
    ];
    for (f, name) in cases {
        let mut s = base.clone();
        f(&mut s);
        assert_eq!(param_name(Engine::new(s, 1).err().unwrap()), name);
    }
}

#[test]
fn under_resolved_vibration_is_refused() {
    let mut s = slab(10.0, 2, 1);
    s.bodies[0].dofs[2] = Dof::Prescribed(granfault_core::body::Motion {
        base: s.bodies[0].pos.z,
        velocity: 0.0,
        amplitude: 0.1,
        frequency: 50.0, // 4 steps per period at dt = 5e-3
        phase: 0.0,
    });
    let e = Engine::new(s, 1).err().unwrap();
    assert_eq!(param_name(e), "bodies[0].z.frequency");
}

#[test]
fn blow_up_stops_at_last_good_step_naming_particle() {
    let mut s = slab(10.0, 3, 9);
    s.config.max_overlap = 0.05;
    // hurl one grain at the bottom plate
    s.vel[0] = Vec3::new(0.0, 0.0, -40.0);
    let mut en = Engine::new(s, 1).unwrap();
    let err = en.steps(400).unwrap_err();
    match err {
        Error::Unstable {
            kind,
            step,
            particle,
            restored_step,
            ref detail,
            ..
        } => {
            println!("{detail} at step {step}");
            assert_eq!(kind, Instability::Overlap);
            assert_eq!(particle, 0);
            assert_eq!(restored_step, step - 1, "state must be the last good step");
            assert_eq!(en.state().step, step - 1);
        }
        other => panic!("expected Unstable, got {other}"),
    }
}

#[test]
fn escaping_grain_is_caught() {
    let mut s = slab(10.0, 3, 9);
    s.config.z_min = 0.0;
    s.config.z_max = 100.0;
    s.vel[5] = Vec3::new(0.0, 0.0, 0.0);
    s.pos[5].z = 99.9;
    s.vel[5].z = 10.0;
    let mut en = Engine::new(s.clone(), 1).unwrap();
    let detail = match en.steps(100).unwrap_err() {
        Error::Unstable {
            kind,
            particle,
            detail,
            ..
        } => {
            assert_eq!(kind, Instability::Escaped);
            assert_eq!(particle, 5);
            detail
        }
        other => panic!("{other}"),
    };
    // the height it names is the one of the failed step, however the steps were called
    let mut one_by_one = Engine::new(s, 1).unwrap();
    let again = loop {
        if let Err(Error::Unstable { detail, .. }) = one_by_one.steps(1) {
            break detail;
        }
    };
    assert_eq!(detail, again);
}

#[test]
fn failure_after_many_short_calls_and_a_change_restores_the_last_good_step() {
    // the checkpoint is taken at most every 1000 steps and dropped when the state is changed
    // from outside: after short calls, a kick and a failure, the engine must hold exactly the
    // state that stepping to the last good step without failing gives
    let mut s = slab(10.0, 3, 9);
    s.config.max_overlap = 0.05;
    let kicked = || {
        let mut en = Engine::new(s.clone(), 1).unwrap();
        for _ in 0..120 {
            en.steps(10).unwrap(); // crosses a checkpoint refresh at 1000 steps
        }
        // hurl the highest grain down: it crosses the slab before it hits the plate
        let st = en.state();
        let top = (0..st.n_grains)
            .max_by(|&i, &j| st.pos[i].z.total_cmp(&st.pos[j].z))
            .unwrap();
        let mut v: Vec<Vec3> = st.vel[..st.n_grains].to_vec();
        v[top] = Vec3::new(0.0, 0.0, -8.0);
        en.set_grain_velocities(&v, None);
        en
    };
    let mut short = kicked();
    let err = (0..400)
        .find_map(|_| short.steps(1).err())
        .expect("the kick makes it fail");
    let Error::Unstable { kind, step, .. } = err else {
        panic!("{err}")
    };
    assert_eq!(kind, Instability::Overlap);
    assert!(
        step > 1201,
        "the failure comes some steps after the kick: {step}"
    );
    let mut long = kicked();
    assert!(long.steps(400).is_err());
    let mut truth = kicked();
    truth.steps(step - 1 - 1200).unwrap();
    let want = truth.export_state();
    assert!(
        same_bits(&short.export_state(), &want),
        "short calls: not the last good step"
    );
    assert!(
        same_bits(&long.export_state(), &want),
        "one call: not the last good step"
    );
}

#[test]
fn a_refused_law_leaves_the_system_as_it_was() {
    let mut e = engine(slab(10.0, 2, 1), 1);
    e.steps(20).unwrap();
    let before = e.export_state();
    let vib = |frequency: f64| {
        Dof::Prescribed(granfault_core::body::Motion {
            base: before.bodies[0].pos.z,
            velocity: 0.0,
            amplitude: 0.1,
            frequency,
            phase: 0.0,
        })
    };
    // rejected by the body check, then by the time-step check of the whole system
    assert_eq!(
        param_name(e.set_body_law(0, 2, vib(-1.0)).unwrap_err()),
        "bodies[0].z"
    );
    assert_eq!(
        param_name(e.set_body_law(0, 2, vib(50.0)).unwrap_err()),
        "bodies[0].z.frequency"
    );
    assert!(same_bits(&before, &e.export_state()) && before.bodies == e.export_state().bodies);
    // and it runs on exactly as an untouched copy
    let mut twin = engine(before.clone(), 1);
    e.steps(50).unwrap();
    twin.steps(50).unwrap();
    assert!(same_bits(&e.export_state(), &twin.export_state()));
    // a valid one is taken
    e.set_body_law(0, 2, vib(1.0)).unwrap();
    assert!(matches!(e.state().bodies[0].dofs[2], Dof::Prescribed(_)));
    // setting the fixed bottom plate free changes its contacts' effective masses: the engine
    // then runs as one built with that law
    let mut freed = engine(before.clone(), 1);
    let free = Dof::Free(granfault_core::body::ForceLaw {
        constant: -1.0,
        spring: None,
        pulses: vec![],
    });
    assert!(!freed.state().bodies[0].movable());
    freed.set_body_law(0, 2, free.clone()).unwrap();
    let mut built_free = before.clone();
    built_free.bodies[0].dofs[2] = free;
    let mut built = engine(built_free, 1);
    freed.steps(200).unwrap();
    built.steps(200).unwrap();
    assert!(
        same_bits(&freed.export_state(), &built.export_state()),
        "a freed body runs as one built free"
    );
    let mut untouched = engine(before.clone(), 1);
    untouched.steps(200).unwrap();
    assert!(
        !same_bits(&freed.export_state(), &untouched.export_state()),
        "the test should see the freed plate move"
    );
}

#[test]
fn a_failure_long_into_a_call_restores_exactly_the_last_good_step() {
    // the bottom plate driven up against the held top plate until an overlap passes the
    // limit, more than two checkpoint intervals (1000 steps) into one call: the engine
    // restores its last checkpoint (taken between two steps of the call) and replays to the
    // last good step, which must be bit for bit the state a step-by-step run reaches
    let mut s = slab(10.0, 3, 9);
    s.config.max_overlap = 0.05;
    s.bodies[0].dofs[2] = Dof::Prescribed(granfault_core::body::Motion {
        base: s.bodies[0].pos.z,
        velocity: 0.1,
        amplitude: 0.0,
        frequency: 0.0,
        phase: 0.0,
    });
    s.bodies[1].dofs[2] = Dof::Fixed;
    let mut en = Engine::new(s.clone(), 2).unwrap();
    let Error::Unstable { restored_step, .. } = en.steps(20_000).unwrap_err() else {
        panic!("expected Unstable")
    };
    assert!(
        restored_step > 2000,
        "the failure should come after checkpoints inside the call (step {restored_step})"
    );
    let mut reference = Engine::new(s, 1).unwrap();
    for _ in 0..restored_step {
        reference.steps(1).unwrap();
    }
    assert!(same_bits(&en.export_state(), &reference.export_state()));
}
