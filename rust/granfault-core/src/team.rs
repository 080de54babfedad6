//! A fork–join team of threads that spin between the parallel sections of a step.
//!
//! A step of a small system lasts tens of microseconds and has two parallel sections; a
//! thread pool whose idle workers go to sleep pays a wake-up (a futex, often tens of µs on a
//! virtual machine) per section and loses most of the second core. The team's workers live
//! for one `Engine::steps` call and busy-wait on an epoch counter between sections, like MPI
//! ranks polling, yielding the core only after a long wait. Work is split by the caller into
//! exactly one share per thread, so which thread computes what never changes a result.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Spins before a waiting thread starts yielding its core (a few tens of µs).
const SPINS_BEFORE_YIELD: u32 = 1 << 14;

type Job<'a> = &'a (dyn Fn(usize) + Sync);

struct Shared {
    epoch: AtomicUsize,
    done: AtomicUsize,
    stop: AtomicBool,
    /// A worker's job panicked (the section still completes; `run` then panics).
    panicked: AtomicBool,
    /// The current section's job, lifetime erased (valid while `run` waits for it).
    job: Mutex<Option<Job<'static>>>,
}

/// Handle to a running team; `run` executes one section on all its threads.
pub(crate) struct Team<'t> {
    shared: &'t Shared,
    threads: usize,
}

fn wait_until(cond: impl Fn() -> bool) {
    let mut spins = 0u32;
    while !cond() {
        if spins < SPINS_BEFORE_YIELD {
            std::hint::spin_loop();
            spins += 1;
        } else {
            std::thread::yield_now();
        }
    }
}

/// Run `body` with a team of `threads` threads (the caller is thread 0), at most as many as
/// the machine has cores: spinning threads beyond that only take turns.
pub(crate) fn with_team<R>(threads: usize, body: impl FnOnce(&Team) -> R) -> R {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.clamp(1, cores);
    let shared = Shared {
        epoch: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        stop: AtomicBool::new(false),
        panicked: AtomicBool::new(false),
        job: Mutex::new(None),
    };
    std::thread::scope(|scope| {
        for tid in 1..threads {
            let sh = &shared;
            scope.spawn(move || {
                let mut seen = 0;
                loop {
                    wait_until(|| sh.epoch.load(Ordering::Acquire) != seen || sh.stop.load(Ordering::Acquire));
                    if sh.stop.load(Ordering::Acquire) {
                        break;
                    }
                    seen = sh.epoch.load(Ordering::Acquire);
                    let job = sh.job.lock().expect("team job").expect("a job is posted");
                    if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(tid))).is_err() {
                        sh.panicked.store(true, Ordering::Release);
                    }
                    sh.done.fetch_add(1, Ordering::AcqRel);
                }
            });
        }
        let team = Team { shared: &shared, threads };
        // stop the workers also when `body` panics (the scope would wait for them forever)
        struct StopOnDrop<'a>(&'a Shared);
        impl Drop for StopOnDrop<'_> {
            fn drop(&mut self) {
                self.0.stop.store(true, Ordering::Release);
            }
        }
        let _stop = StopOnDrop(&shared);
        body(&team)
    })
}

impl Team<'_> {
    /// Call `job(tid)` on every thread of the team (tid 0 here) and wait for all of them.
    pub(crate) fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        if self.threads == 1 {
            job(0);
            return;
        }
        let sh = self.shared;
        // SAFETY: the erased reference is only used by the workers between the epoch bump
        // below and their `done` increment, and this function does not return before all of
        // them have incremented `done`; the job outlives that window.
        let erased: Job<'static> = unsafe { std::mem::transmute::<Job<'_>, Job<'static>>(job) };
        *sh.job.lock().expect("team job") = Some(erased);
        sh.done.store(0, Ordering::Release);
        sh.epoch.fetch_add(1, Ordering::AcqRel);
        // the workers must be done with `job` before this returns, even if it panics here
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(0)));
        wait_until(|| sh.done.load(Ordering::Acquire) == self.threads - 1);
        *sh.job.lock().expect("team job") = None;
        if let Err(e) = mine {
            std::panic::resume_unwind(e);
        }
        assert!(!sh.panicked.load(Ordering::Acquire), "a team thread panicked");
    }

    /// `f` over the jobs, thread `tid` taking jobs tid, tid + threads, ...; results in job
    /// order.
    pub(crate) fn map<J: Send, R: Send>(&self, jobs: Vec<J>, f: impl Fn(J) -> R + Sync) -> Vec<R> {
        if jobs.len() <= 1 || self.threads == 1 {
            return jobs.into_iter().map(f).collect();
        }
        let n = jobs.len();
        let slots: Vec<Mutex<Option<J>>> = jobs.into_iter().map(|j| Mutex::new(Some(j))).collect();
        let out: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
        self.run(&|tid| {
            for k in (tid..n).step_by(self.threads) {
                let j = slots[k].lock().expect("job slot").take().expect("job taken once");
                *out[k].lock().expect("result slot") = Some(f(j));
            }
        });
        out.into_iter().map(|m| m.into_inner().expect("result slot").expect("every job ran")).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_thread_runs_its_share_once_per_section() {
        for threads in [1, 2, 3] {
            let r = with_team(threads, |team| {
                let mut sums = Vec::new();
                for section in 0..200usize {
                    // more jobs than threads too: each runs once, results in job order
                    let jobs: Vec<usize> = (0..threads + 1).map(|t| t + section).collect();
                    sums.push(team.map(jobs, |x| x * 2).iter().sum::<usize>());
                }
                sums
            });
            let want: Vec<usize> = (0..200).map(|s| (0..threads + 1).map(|t| 2 * (t + s)).sum()).collect();
            assert_eq!(r, want);
        }
    }
}
