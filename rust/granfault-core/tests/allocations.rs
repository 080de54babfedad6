//! Allocation-free stepping: between list builds (and, with a team, between re-plans of its
//! ranges) a step asks the heap for nothing. A `steps` call with more than one thread starts its
//! team (spawning threads allocates), once per call. Counted by a global allocator of this test
//! binary.

mod common;
use common::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static CALLS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts the calls
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        CALLS.fetch_add(1, Ordering::Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        CALLS.fetch_add(1, Ordering::Relaxed);
        System.realloc(p, l, new)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_between_list_builds_allocate_nothing() {
    for threads in [1, 2] {
        for track_energy in [false, true] {
            let mut s = slab(10.0, 6, 42);
            s.config.track_energy = track_energy;
            let mut e = engine(s, threads);
            // warm up: the buffers reach their sizes (a checkpoint is taken at step 0 and 1000)
            e.steps(1100).unwrap();
            // what starting a team costs, without a step (none on one thread)
            let c0 = CALLS.load(Ordering::Relaxed);
            e.steps(0).unwrap();
            let team = CALLS.load(Ordering::Relaxed) - c0;
            assert!(threads > 1 || team == 0, "steps(0) on one thread allocated {team} times");
            let (mut quiet, mut busy) = (0, 0);
            for chunk in 0..40 {
                let (b0, p0) = (e.neighbor_builds(), e.plans());
                let c0 = CALLS.load(Ordering::Relaxed);
                // chunks of 20 steps, every fifth a call per step (its last step is not fused)
                let n_calls = if chunk % 5 == 0 {
                    (0..20).for_each(|_| e.steps(1).unwrap());
                    20
                } else {
                    e.steps(20).unwrap();
                    1
                };
                let calls = CALLS.load(Ordering::Relaxed) - c0;
                if e.neighbor_builds() == b0 && e.plans() == p0 {
                    quiet += 1;
                    assert_eq!(
                        calls,
                        n_calls * team,
                        "{threads} threads, energy books {track_energy}: chunk {chunk} allocated {calls} times in {n_calls} calls ({team} to start a team)"
                    );
                } else {
                    busy += 1;
                }
            }
            // the test must see quiet chunks (and, driven at v = 0.5, some rebuilds)
            assert!(quiet >= 10 && busy >= 1, "{threads} threads: {quiet} quiet chunks, {busy} with a build or plan");
        }
    }
}
