//! Same bits whatever the thread count; clones and snapshots continue exactly like the original.

mod common;
use common::*;
use granfault_core::math::min_image;
use granfault_core::scheme::Scheme;
use granfault_core::snapshot::{from_bytes, to_bytes};

/// The slab with each integration scheme.
fn slabs(seed: u64) -> Vec<granfault_core::State> {
    Scheme::ALL
        .iter()
        .map(|&scheme| {
            let mut s = slab(10.0, 6, seed);
            s.config.scheme = scheme;
            s
        })
        .collect()
}

#[test]
fn threads_1_2_4_are_bitwise_equal_over_10k_steps() {
    for s in slabs(42) {
        threads_agree(s);
    }
}

fn threads_agree(s: granfault_core::State) {
    let mut runs: Vec<_> = [1, 2, 4].iter().map(|&t| engine(s.clone(), t)).collect();
    for e in runs.iter_mut() {
        e.steps(10_000).unwrap();
    }
    let base = runs[0].export_state();
    assert!(
        runs[0].neighbor_builds() > 1,
        "the test should cross list rebuilds"
    );
    assert!(
        runs[0].stats().contacts_gg > 100,
        "the packing should be dense"
    );
    for e in &runs[1..] {
        assert!(
            same_bits(&base, &e.export_state()),
            "thread count {} differs ({})",
            e.threads(),
            s.config.scheme.name()
        );
        assert_eq!(base.contacts, e.export_state().contacts);
    }
}

#[test]
fn the_skin_changes_no_bit() {
    // only touching pairs enter the sums, in pair order: which extra candidates the list holds
    // (and when it is rebuilt) must not matter
    let s = slab(10.0, 6, 9);
    let runs: Vec<_> = [0.05, 0.15, 0.4]
        .iter()
        .map(|&skin| {
            let mut st = s.clone();
            st.config.skin = skin;
            let mut e = engine(st, 1);
            e.steps(4000).unwrap();
            (e.neighbor_builds(), e.export_state())
        })
        .collect();
    assert!(runs[0].0 > runs[2].0, "a thinner skin rebuilds more often");
    for (_, st) in &runs[1..] {
        let mut a = runs[0].1.clone();
        a.config.skin = st.config.skin;
        assert!(same_bits(&a, st), "skin {} differs", st.config.skin);
    }
}

#[test]
fn clone_and_restored_snapshot_continue_bitwise() {
    for s in slabs(5) {
        copies_continue(s);
    }
}

/// The schemes differ (so the tests above see each), and only by the first and last step of
/// contacts: after 2000 steps of the slab they have drifted apart.
#[test]
fn the_schemes_give_different_trajectories() {
    let runs: Vec<_> = slabs(3)
        .into_iter()
        .map(|s| {
            let mut e = engine(s, 1);
            e.steps(2000).unwrap();
            e.export_state()
        })
        .collect();
    let mut a = runs[0].clone();
    a.config.scheme = runs[1].config.scheme;
    assert!(!same_bits(&a, &runs[1]), "onset ran as verlet");
}

fn copies_continue(s: granfault_core::State) {
    let scheme = s.config.scheme;
    let mut a = engine(s, 2);
    a.steps(1500).unwrap();
    let mut b = a.clone();
    let mut c =
        granfault_core::Engine::new(from_bytes(&to_bytes(&a.export_state())).unwrap(), 1).unwrap();
    assert!(
        !a.export_state().contacts.is_empty(),
        "history must be part of the copy"
    );
    for _ in 0..5 {
        a.steps(700).unwrap();
        b.steps(700).unwrap();
        c.steps(700).unwrap();
        let (sa, sb, sc) = (a.export_state(), b.export_state(), c.export_state());
        assert_eq!(sc.config.scheme, scheme, "the snapshot keeps the scheme");
        assert!(same_bits(&sa, &sb), "clone diverged at step {}", sa.step);
        assert!(
            same_bits(&sa, &sc),
            "restored snapshot diverged at step {}",
            sa.step
        );
        assert_eq!(sa.contacts, sc.contacts);
    }
}

#[test]
fn corrupted_or_truncated_snapshots_are_refused() {
    let e = engine(slab(10.0, 3, 1), 1);
    let bytes = to_bytes(&e.export_state());
    assert!(from_bytes(&bytes).is_ok());
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 0x10;
    assert!(from_bytes(&bad)
        .unwrap_err()
        .to_string()
        .contains("checksum"));
    assert!(from_bytes(&bytes[..bytes.len() - 9])
        .unwrap_err()
        .to_string()
        .contains("truncated"));
    assert!(from_bytes(b"hello").is_err());
    let mut v = bytes.clone();
    v[8] = 99;
    assert!(from_bytes(&v).unwrap_err().to_string().contains("version"));
}

#[test]
fn how_the_steps_are_called_changes_no_bit() {
    // one call, calls of odd sizes, and a recorder sampling every 7 steps: a step's drift is
    // done by the pass before it only when nothing reads the state in between, so every way of
    // calling must give the same states and the same samples; the pair forces `contacts`
    // reports are kept only by a pass that does not drift, and must be those of the last step
    let mut s = slab(10.0, 6, 5);
    s.config.track_energy = true;
    let names: Vec<String> = ["step", "ke_trans", "ke_rot", "energy", "contacts_gg"]
        .map(String::from)
        .to_vec();
    for threads in [1, 2] {
        let mut one = engine(s.clone(), threads);
        one.steps(2100).unwrap();
        let mut pieces = engine(s.clone(), threads);
        let mut sampled = engine(s.clone(), threads);
        sampled.set_recorder(Some(
            granfault_core::record::Recorder::new(7, &names, s.bodies.len()).unwrap(),
        ));
        let mut reference = engine(s.clone(), threads);
        reference.set_recorder(Some(
            granfault_core::record::Recorder::new(7, &names, s.bodies.len()).unwrap(),
        ));
        let mut done = 0;
        for (k, n) in [1u64, 2, 3, 5, 8, 13, 21, 34, 55, 89]
            .iter()
            .cycle()
            .enumerate()
        {
            let n = (*n).min(2100 - done);
            pieces.steps(n).unwrap();
            sampled.steps(n).unwrap();
            done += n;
            if done == 2100 {
                break;
            }
            assert!(k < 1000);
        }
        for _ in 0..2100 {
            reference.steps(1).unwrap();
        }
        assert!(
            one.neighbor_builds() > 1,
            "the test should cross list rebuilds"
        );
        let base = one.export_state();
        let contact_bits = |e: &granfault_core::Engine| {
            e.contacts()
                .into_iter()
                .map(|(i, j, d, f)| (i, j, d.to_bits(), f.to_array().map(f64::to_bits)))
                .collect::<Vec<_>>()
        };
        let contacts = contact_bits(&one);
        assert!(contacts.len() > 100);
        for (name, e) in [
            ("pieces", &pieces),
            ("sampled", &sampled),
            ("step by step", &reference),
        ] {
            assert!(
                same_bits(&base, &e.export_state()),
                "{name} on {threads} threads differs from one call"
            );
            assert!(
                contact_bits(e) == contacts,
                "{name}'s contacts on {threads} threads differ"
            );
        }
        // and they add up to the forces on the grains (gravity is off in the slab)
        let st = one.export_state();
        let mut sum = vec![granfault_core::Vec3::ZERO; st.pos.len()];
        for (i, j, _, f) in one.contacts() {
            sum[i as usize] += f;
            sum[j as usize] -= f;
        }
        for (g, (got, want)) in sum.iter().zip(&st.force).take(st.n_grains).enumerate() {
            assert!(
                (*got - *want).length() <= 1e-12 * (1.0 + want.length()),
                "grain {g}: {got} against {want}"
            );
        }
        // the last step's statistics, recomputed from those contacts: counts, the largest
        // δ / min(d_i, d_j), and the sliding ones (|F_t| at the Coulomb cap μ|F_n|)
        let stats = one.stats();
        let ng = st.n_grains as u32;
        let (mut gg, mut gb, mut sliding, mut largest) = (0, 0, 0, f64::NEG_INFINITY);
        for (i, j, d, f) in one.contacts() {
            let (ri, rj) = (st.radius[i as usize], st.radius[j as usize]);
            largest = largest.max(d * (0.5 / ri).max(0.5 / rj));
            let (a, b) = (st.pos[i as usize], st.pos[j as usize]);
            let d_ij = granfault_core::Vec3::new(
                min_image(a.x - b.x, st.config.lx),
                min_image(a.y - b.y, st.config.ly),
                a.z - b.z,
            );
            let n = d_ij.normalize();
            let (fn_, ft) = (f.dot(n), (f - n * f.dot(n)).length());
            let mu = if j < ng {
                st.config.grain_grain.mu
            } else {
                st.config.grain_body.mu
            };
            sliding += (ft >= mu * fn_.abs() * (1.0 - 1e-9)) as u64;
            if j < ng {
                gg += 1;
            } else {
                gb += 1;
            }
        }
        assert_eq!(
            (stats.contacts_gg, stats.contacts_gb),
            (gg, gb),
            "contact counts on {threads} threads"
        );
        assert_eq!(
            stats.max_overlap.to_bits(),
            largest.to_bits(),
            "largest overlap on {threads} threads"
        );
        assert!(sliding > 0, "the test should have sliding contacts");
        assert_eq!(
            stats.sliding, sliding,
            "sliding contacts on {threads} threads"
        );
        let cols = |e: &granfault_core::Engine| {
            e.recorder()
                .unwrap()
                .columns
                .iter()
                .map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(
            cols(&sampled),
            cols(&reference),
            "samples on {threads} threads"
        );
        assert_eq!(reference.recorder().unwrap().columns[0].len(), 300);
    }
}
