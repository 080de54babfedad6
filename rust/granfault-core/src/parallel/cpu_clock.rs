//! The CPU-time profile of the team's sections, for benchmarks: how much of a multi-threaded
//! step is serial, how the sections' shares balance, and so the speed-up the step allows, in
//! CPU time of each thread (`CLOCK_THREAD_CPUTIME_ID`). A thread's CPU clock stops while the
//! thread is not running, so time stolen by the hypervisor or by other jobs does not enter,
//! unlike wall time; on a core at a fixed clock it counts cycles. (The VMs of this project
//! expose no hardware counters: `perf stat` reports cycles as not supported.)
//!
//! Off by default ([`set_share_profile`]): then a section pays one relaxed load.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

static ON: AtomicBool = AtomicBool::new(false);
static PROFILE: Mutex<ShareProfile> = Mutex::new(ShareProfile::EMPTY);

/// Sums over the profiled sections, in CPU ns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShareProfile {
    /// Sections run by a team.
    pub sections: u64,
    /// The caller's CPU time in the sections, from posting the job until every share is done
    /// (its own share and its wait).
    pub caller_in_sections: u64,
    /// Every thread's CPU time in its own shares.
    pub shares: u64,
    /// Per section, the longest share's CPU time: the sections' part of the critical path.
    pub longest_shares: u64,
}

impl ShareProfile {
    const EMPTY: ShareProfile = ShareProfile {
        sections: 0,
        caller_in_sections: 0,
        shares: 0,
        longest_shares: 0,
    };
}

/// Turn the profile on or off (it starts empty when turned on).
pub fn set_share_profile(on: bool) {
    *PROFILE.lock().expect("share profile") = ShareProfile::EMPTY;
    ON.store(on, Ordering::SeqCst);
}

/// The profile since it was turned on (or last taken), reset.
pub fn take_share_profile() -> ShareProfile {
    std::mem::take(&mut *PROFILE.lock().expect("share profile"))
}

pub(crate) fn profiling() -> bool {
    ON.load(Ordering::Relaxed)
}

/// Book one section: the caller's CPU ns in it and each thread's share in CPU ns.
pub(crate) fn book_section(caller: u64, shares: impl Iterator<Item = u64>) {
    let (sum, max) = shares.fold((0, 0), |(s, m), x| (s + x, m.max(x)));
    let mut p = PROFILE.lock().expect("share profile");
    p.sections += 1;
    p.caller_in_sections += caller;
    p.shares += sum;
    p.longest_shares += max;
}

/// [`thread_cpu_ns`] while the profile is on (`on`, read once per section), else 0.
pub(crate) fn stamp(on: bool) -> u64 {
    if on {
        thread_cpu_ns()
    } else {
        0
    }
}

/// This thread's CPU time, ns (0 where the clock is unavailable).
pub fn thread_cpu_ns() -> u64 {
    #[cfg(all(target_os = "linux", target_pointer_width = "64"))]
    {
        #[repr(C)]
        struct Timespec {
            sec: i64,
            nsec: i64,
        }
        extern "C" {
            fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
        }
        const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
        let mut t = Timespec { sec: 0, nsec: 0 };
        // SAFETY: `t` is a valid timespec to write; the call has no other effect
        if unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return (t.sec as u64) * 1_000_000_000 + t.nsec as u64;
        }
    }
    0
}
