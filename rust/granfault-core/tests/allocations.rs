//! Allocation-free stepping: between list builds (and, with a team, between re-plans of its
//! ranges) a step asks the heap for nothing. A `steps` call with more than one thread starts its
//! team, and spawning a thread allocates (a dozen blocks, once per call, none when the call runs
//! without a team on a busy machine, see `Engine::steps`). Counted by a global allocator of this
//! test binary.

mod common;
use common::*;
use granfault_core::Engine;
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

/// Allocations made by `run`, and whether no list build, plan or checkpoint (a copy of the
/// state every 1000 steps, for the replay after a failure) happened meanwhile.
fn counted(e: &mut Engine, run: impl FnOnce(&mut Engine)) -> (usize, bool) {
    let (b0, p0, s0) = (e.neighbor_builds(), e.plans(), e.state().step);
    let c0 = CALLS.load(Ordering::Relaxed);
    run(e);
    let calls = CALLS.load(Ordering::Relaxed) - c0;
    let no_checkpoint = (s0..e.state().step).all(|s| s % 1000 != 0);
    (
        calls,
        e.neighbor_builds() == b0 && e.plans() == p0 && no_checkpoint,
    )
}

/// At most this many allocations start a team (spawning its thread: 12–13 measured).
const TEAM_START: usize = 30;

#[test]
fn steps_between_list_builds_allocate_nothing() {
    for threads in [1, 2] {
        for track_energy in [false, true] {
            let mut s = slab(10.0, 6, 42);
            s.config.track_energy = track_energy;
            let mut e = engine(s, threads);
            // warm up: the buffers reach their sizes
            e.steps(1100).unwrap();
            // what starting a team may cost (about a dozen blocks measured; none on one thread)
            let team = if threads == 1 { 0 } else { TEAM_START };
            let (mut quiet, mut busy) = (0, 0);
            for chunk in 0..24 {
                // one call of 60 steps, or (one thread) 20 calls of one step: their last steps
                // are not fused with the next
                let (calls, clean) = counted(&mut e, |e| {
                    if threads == 1 && chunk % 4 == 0 {
                        (0..20).for_each(|_| e.steps(1).unwrap());
                    } else {
                        e.steps(60).unwrap();
                    }
                });
                if !clean {
                    busy += 1;
                    continue;
                }
                quiet += 1;
                // one allocation per step would add 60
                assert!(
                    calls <= team,
                    "{threads} threads, energy books {track_energy}: chunk {chunk} allocated {calls} times ({team} to start a team)"
                );
            }
            // the test must see quiet chunks (and, driven at v = 0.5, some rebuilds)
            assert!(
                quiet >= 5 && busy >= 1,
                "{threads} threads: {quiet} quiet chunks, {busy} with a build or plan"
            );
        }
    }
}
