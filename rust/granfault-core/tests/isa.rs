//! Every compiled version of the force pass (baseline, AVX2 with its load, transpose and
//! permute loops) computes the same bits, for every variant of the pass; the engine's own
//! choice by measurement gives them too, and a forced version is the one that runs.

mod common;
use common::*;
use granfault_core::engine::IsaHow;
use granfault_core::{Isa, State, Vec3};

/// The slab, and variants that take the other code paths of the pass: grains of several sizes
/// and masses (effective masses per pair instead of one), rotations off, no friction.
fn variants() -> Vec<(&'static str, State)> {
    let mut s = slab(10.0, 6, 17);
    s.config.track_energy = true; // the variant of the pass with the most arithmetic
    s.forces_valid = false;
    let mut poly = s.clone();
    for i in 0..poly.n_grains {
        let f = 0.9 + 0.1 * ((i * 7919) % 13) as f64 / 12.0;
        poly.radius[i] *= f;
        poly.mass[i] *= f * f * f;
    }
    let mut norot = s.clone();
    norot.config.rotation = false;
    norot.omega.iter_mut().for_each(|w| *w = Vec3::ZERO);
    let mut frictionless = s.clone();
    frictionless.config.grain_grain.mu = 0.0;
    frictionless.config.grain_body.mu = 0.0;
    frictionless.omega.iter_mut().for_each(|w| *w = Vec3::ZERO);
    // Hertz–Mindlin, polydisperse (R* per pair) with a dt for its shorter contacts at the
    // slab's speeds (v_ref = 1)
    let mut hertz = poly.clone();
    for c in [&mut hertz.config.grain_grain, &mut hertz.config.grain_body] {
        c.law = granfault_core::contact::LawKind::HertzMindlin;
    }
    hertz.config.dt = granfault_core::validate::auto_dt(&hertz).unwrap();
    // the onset scheme (its force in the first and last step of a contact), with friction and
    // polydisperse, and frictionless
    let mut onset = poly.clone();
    onset.config.scheme = granfault_core::scheme::Scheme::Onset;
    let mut onset_frictionless = frictionless.clone();
    onset_frictionless.config.scheme = granfault_core::scheme::Scheme::Onset;
    vec![
        ("monodisperse", s),
        ("polydisperse", poly),
        ("hertz", hertz),
        ("no rotation", norot),
        ("frictionless", frictionless),
        ("onset", onset),
        ("onset frictionless", onset_frictionless),
        ("big grain", big_grain()),
    ]
}

/// A grain of radius 5 in a shell of 300 small ones falling onto it: its row lists more pairs
/// than the lanes hold, so it takes the pass's pair-by-pair path for long rows.
fn big_grain() -> State {
    let mut cfg = granfault_core::Config::new(24.0, 24.0);
    cfg.grain_grain = granfault_core::contact::ContactParams::default();
    cfg.grain_body = cfg.grain_grain;
    cfg.dt = 1e-3;
    cfg.track_energy = true;
    let mut b = granfault_core::builder::Builder::new(cfg);
    let c = Vec3::new(12.0, 12.0, 12.0);
    b.grain(c, Vec3::ZERO, 5.0, 1000.0);
    let n = 300;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for k in 0..n {
        // a Fibonacci sphere of radius 5.55 (the small grains 0.5 apart from the big one)
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let u = Vec3::new(
            r * (golden * k as f64).cos(),
            r * (golden * k as f64).sin(),
            z,
        );
        b.grain(c + u * 5.55, -u * 0.5, 0.5, 1.0);
    }
    let mut s = b.build().unwrap();
    s.config.z_min = f64::NEG_INFINITY;
    s
}

/// The last step's statistics (contacts, sliding contacts, largest overlap and its pair), as bits.
fn stats_bits(e: &granfault_core::Engine) -> (u64, u64, u64, u64, u32) {
    let s = e.stats();
    (
        s.contacts_gg,
        s.contacts_gb,
        s.sliding,
        s.max_overlap.to_bits(),
        s.max_pair,
    )
}

#[test]
fn every_instruction_set_gives_the_same_bits() {
    for (name, s) in variants() {
        let mut runs = Vec::new();
        // each version forced, then the engine's measured choice (None)
        for want in [Some(Isa::Base), Some(Isa::Avx2), None] {
            if want.is_some_and(|w| !w.available()) {
                eprintln!("this CPU lacks {want:?}: not compared");
                continue;
            }
            for threads in [1, 2] {
                let mut e = engine(s.clone(), threads);
                match want {
                    Some(w) => e.force_isa(w).unwrap(),
                    None => e.measure_isa(),
                }
                // in uneven chunks: trial blocks span calls
                for n in [7, 993, 1000] {
                    e.steps(n).unwrap();
                }
                let choice = e.isa_choice();
                match want {
                    Some(w) => assert!(choice.current() == w && choice.how() == IsaHow::Forced),
                    None => assert!(
                        matches!(choice.how(), IsaHow::Measured | IsaHow::Only),
                        "{name}: the trial ends within 2000 steps ({:?})",
                        choice.how()
                    ),
                }
                let want = want.unwrap_or(choice.current());
                runs.push((
                    want,
                    threads,
                    e.neighbor_builds(),
                    e.export_state(),
                    stats_bits(&e),
                ));
            }
        }
        assert!(runs.len() >= 2);
        assert!(runs[0].2 > 1, "{name}: the test should cross list rebuilds");
        let (_, _, _, base, base_stats) = &runs[0];
        for (isa, threads, _, st, stats) in &runs[1..] {
            assert!(
                same_bits(base, st),
                "{name}: {isa:?} on {threads} threads differs from the baseline"
            );
            assert_eq!(
                base_stats, stats,
                "{name}: {isa:?} on {threads} threads: statistics of the last step"
            );
        }
    }
}
