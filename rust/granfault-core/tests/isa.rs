//! Every compiled version of the force pass (baseline, AVX2, AVX-512) computes the same bits.
//! Alone in its binary: the version is a process-wide setting.

mod common;
use common::*;
use granfault_core::{set_isa, Isa};

#[test]
fn every_instruction_set_gives_the_same_bits() {
    let mut s = slab(10.0, 6, 17);
    s.config.track_energy = true; // the variant of the pass with the most arithmetic
    let mut runs = Vec::new();
    for want in [Isa::Base, Isa::Avx2, Isa::Avx512] {
        let got = set_isa(want);
        if got != want {
            eprintln!("this CPU lacks {want:?}: not compared");
            continue;
        }
        for threads in [1, 2] {
            let mut e = engine(s.clone(), threads);
            e.steps(3000).unwrap();
            runs.push((want, threads, e.neighbor_builds(), e.export_state()));
        }
    }
    assert!(runs.len() >= 2);
    assert!(runs[0].2 > 1, "the test should cross list rebuilds");
    let (_, _, _, base) = &runs[0];
    for (isa, threads, _, st) in &runs[1..] {
        assert!(same_bits(base, st), "{isa:?} on {threads} threads differs from the baseline");
    }
}
