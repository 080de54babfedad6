//! Every compiled version of the force pass (baseline, AVX2, AVX-512 with its gather and
//! compress loops) computes the same bits, for every variant of the pass. Alone in its binary:
//! the version is a process-wide setting.

mod common;
use common::*;
use granfault_core::{set_isa, Isa, State, Vec3};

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
    vec![("monodisperse", s), ("polydisperse", poly), ("no rotation", norot), ("frictionless", frictionless)]
}

#[test]
fn every_instruction_set_gives_the_same_bits() {
    for (name, s) in variants() {
        let mut runs = Vec::new();
        for want in [Isa::Base, Isa::Avx2, Isa::Avx512] {
            let got = set_isa(want);
            if got != want {
                eprintln!("this CPU lacks {want:?}: not compared");
                continue;
            }
            for threads in [1, 2] {
                let mut e = engine(s.clone(), threads);
                e.steps(2000).unwrap();
                runs.push((want, threads, e.neighbor_builds(), e.export_state()));
            }
        }
        assert!(runs.len() >= 2);
        assert!(runs[0].2 > 1, "{name}: the test should cross list rebuilds");
        let (_, _, _, base) = &runs[0];
        for (isa, threads, _, st) in &runs[1..] {
            assert!(same_bits(base, st), "{name}: {isa:?} on {threads} threads differs from the baseline");
        }
    }
}
