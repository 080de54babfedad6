//! A fork–join team of threads that spin between the parallel sections of a step.
//!
//! A step of a small system lasts tens of microseconds and has two parallel sections; a
//! thread pool whose idle workers go to sleep pays a wake-up (a futex, often tens of µs on a
//! virtual machine) per section and loses most of the second core. The team's workers live
//! for one `Engine::steps` call and busy-wait on an epoch counter between sections, like MPI
//! ranks polling. A wait that lasts longer than a section should (another process wants the
//! core, or Python holds the caller) yields, then parks the thread, so an oversubscribed
//! machine is not burnt by spinning. Work is split by the caller into shares, so which thread
//! computes what never changes a result.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::thread::Thread;
use std::time::{Duration, Instant};

use super::cpu_clock;

/// A waiting thread spins this often (~150 µs: longer than a section of a step usually makes
/// a thread wait), then yields [`YIELDS`] times, then parks. (Measured on the quick fault: 256
/// spins parked too often and halved the 2-thread speed; with two 2-thread runs sharing 2
/// cores, 4096 spins keep each at ~4.7·10⁶ particle-steps/s where pure spinning fell to ~2·10⁶.)
const SPINS: u32 = 4096;
const YIELDS: u32 = 16;
/// Longest park before the condition is checked again (a safety net; wake-ups are explicit).
const PARK: Duration = Duration::from_millis(1);

type Job<'a> = &'a (dyn Fn(usize) + Sync);

struct Shared {
    epoch: AtomicUsize,
    done: AtomicUsize,
    stop: AtomicBool,
    /// A worker's job panicked (the section still completes; `run` then panics).
    panicked: AtomicBool,
    /// The longest wall time of a worker's share in the current section, in ns.
    worker_nanos: AtomicU64,
    /// With the share profile on ([`cpu_clock`]): each thread's CPU ns in its share of the
    /// current section (index tid; the caller's is kept by `run`).
    worker_cpu: Vec<AtomicU64>,
    /// The current section's job, lifetime erased (valid while `run` waits for it).
    job: Mutex<Option<Job<'static>>>,
    /// Who is parked: the caller, and each worker (index tid); their handles to wake them.
    main_parked: AtomicBool,
    worker_parked: Vec<AtomicBool>,
    main: Thread,
    workers: Mutex<Vec<Thread>>,
}

/// Handle to a running team; `run` executes one section on all its threads.
pub(crate) struct Team<'t> {
    shared: &'t Shared,
    threads: usize,
    /// Wall time of the sections (ns), and the part of it the caller, done with its own share,
    /// waited beyond the time the slowest worker's share took: time lost to a thread of the
    /// team that was not running (the machine has more runnable threads than cores), not to
    /// imbalance. Counted by the caller only.
    section_nanos: AtomicU64,
    late_nanos: AtomicU64,
}

/// Of a section that took `section` in all, the time lost waiting for threads that were not
/// running: what the caller waited after its own share (`worked`) beyond the time the slowest
/// worker's share took (`slowest`) more than the caller's.
fn lost(section: Duration, worked: Duration, slowest: Duration) -> Duration {
    let waited = section.saturating_sub(worked);
    let imbalance = slowest.saturating_sub(worked);
    waited.saturating_sub(imbalance)
}

/// Wait for `cond`: spin, yield, then park with `parked` raised (the waker checks it after
/// making `cond` true; both sides use sequentially consistent order, so no wake-up is lost).
fn wait_until(cond: impl Fn() -> bool, parked: &AtomicBool) {
    for k in 0..SPINS + YIELDS {
        if cond() {
            return;
        }
        if k < SPINS {
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
    loop {
        parked.store(true, Ordering::SeqCst);
        if cond() {
            parked.store(false, Ordering::SeqCst);
            return;
        }
        std::thread::park_timeout(PARK);
        parked.store(false, Ordering::SeqCst);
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
        worker_nanos: AtomicU64::new(0),
        worker_cpu: (0..threads).map(|_| AtomicU64::new(0)).collect(),
        job: Mutex::new(None),
        main_parked: AtomicBool::new(false),
        worker_parked: (0..threads).map(|_| AtomicBool::new(false)).collect(),
        main: std::thread::current(),
        workers: Mutex::new(Vec::new()),
    };
    std::thread::scope(|scope| {
        for tid in 1..threads {
            let sh = &shared;
            let handle = scope.spawn(move || {
                let mut seen = 0;
                loop {
                    wait_until(
                        || {
                            sh.epoch.load(Ordering::SeqCst) != seen
                                || sh.stop.load(Ordering::SeqCst)
                        },
                        &sh.worker_parked[tid],
                    );
                    if sh.stop.load(Ordering::Acquire) {
                        break;
                    }
                    seen = sh.epoch.load(Ordering::Acquire);
                    let job = sh.job.lock().expect("team job").expect("a job is posted");
                    let profiled = cpu_clock::profiling();
                    let cpu0 = cpu_clock::stamp(profiled);
                    let start = Instant::now();
                    if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(tid))).is_err()
                    {
                        sh.panicked.store(true, Ordering::Release);
                    }
                    sh.worker_nanos
                        .fetch_max(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
                    if profiled {
                        let cpu = cpu_clock::thread_cpu_ns().saturating_sub(cpu0);
                        sh.worker_cpu[tid].store(cpu, Ordering::Relaxed);
                    }
                    if sh.done.fetch_add(1, Ordering::SeqCst) + 1 == threads - 1
                        && sh.main_parked.load(Ordering::SeqCst)
                    {
                        sh.main.unpark();
                    }
                }
            });
            shared
                .workers
                .lock()
                .expect("team threads")
                .push(handle.thread().clone());
        }
        let team = Team {
            shared: &shared,
            threads,
            section_nanos: AtomicU64::new(0),
            late_nanos: AtomicU64::new(0),
        };
        // stop the workers also when `body` panics (the scope would wait for them forever)
        struct StopOnDrop<'a>(&'a Shared);
        impl Drop for StopOnDrop<'_> {
            fn drop(&mut self) {
                self.0.stop.store(true, Ordering::SeqCst);
                for t in self.0.workers.lock().expect("team threads").iter() {
                    t.unpark();
                }
            }
        }
        let _stop = StopOnDrop(&shared);
        body(&team)
    })
}

impl Team<'_> {
    /// Threads of the team, the caller included.
    pub(crate) fn threads(&self) -> usize {
        self.threads
    }

    /// The sections' wall time since the last call and the part of it lost waiting for
    /// threads that were not running, in ns (see [`Team::late_nanos`]).
    pub(crate) fn take_lost(&self) -> (u64, u64) {
        (
            self.section_nanos.swap(0, Ordering::Relaxed),
            self.late_nanos.swap(0, Ordering::Relaxed),
        )
    }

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
        sh.done.store(0, Ordering::SeqCst);
        sh.worker_nanos.store(0, Ordering::Relaxed);
        sh.epoch.fetch_add(1, Ordering::SeqCst);
        for (tid, t) in sh.workers.lock().expect("team threads").iter().enumerate() {
            if sh.worker_parked[tid + 1].load(Ordering::SeqCst) {
                t.unpark();
            }
        }
        // the workers must be done with `job` before this returns, even if it panics here
        let profiled = cpu_clock::profiling();
        let cpu0 = cpu_clock::stamp(profiled);
        let start = Instant::now();
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(0)));
        let worked = start.elapsed();
        let cpu_share = cpu_clock::stamp(profiled);
        wait_until(
            || sh.done.load(Ordering::SeqCst) == self.threads - 1,
            &sh.main_parked,
        );
        if profiled {
            let cpu_end = cpu_clock::thread_cpu_ns();
            let workers = sh.worker_cpu[1..].iter().map(|c| c.load(Ordering::Relaxed));
            cpu_clock::book_section(
                cpu_end.saturating_sub(cpu0),
                std::iter::once(cpu_share.saturating_sub(cpu0)).chain(workers),
            );
        }
        // the wait beyond what the slowest worker's own share took (its job's wall time: a
        // larger share is imbalance, not lateness)
        let section = start.elapsed();
        let late = lost(
            section,
            worked,
            Duration::from_nanos(sh.worker_nanos.load(Ordering::Relaxed)),
        );
        self.section_nanos
            .fetch_add(section.as_nanos() as u64, Ordering::Relaxed);
        self.late_nanos
            .fetch_add(late.as_nanos() as u64, Ordering::Relaxed);
        *sh.job.lock().expect("team job") = None;
        if let Err(e) = mine {
            std::panic::resume_unwind(e);
        }
        assert!(
            !sh.panicked.load(Ordering::Acquire),
            "a team thread panicked"
        );
    }

    /// `f` over the jobs, thread `tid` taking jobs tid, tid + threads, ...; the results folded
    /// into `init` by `add` in job order. Up to [`INLINE`] jobs are held on the stack (a step
    /// allocates nothing), more in a list.
    pub(crate) fn fold<J: Send, R: Send, A>(
        &self,
        jobs: impl ExactSizeIterator<Item = J>,
        f: impl Fn(J) -> R + Sync,
        init: A,
        add: impl FnMut(A, R) -> A,
    ) -> A {
        let n = jobs.len();
        if n <= 1 || self.threads == 1 {
            return jobs.map(f).fold(init, add);
        }
        let mut jobs = jobs.map(|j| Mutex::new(Some(j)));
        if n <= INLINE {
            let slots: [Mutex<Option<J>>; INLINE] =
                std::array::from_fn(|_| jobs.next().unwrap_or_else(|| Mutex::new(None)));
            let out: [Mutex<Option<R>>; INLINE] = std::array::from_fn(|_| Mutex::new(None));
            self.run_slots(&slots[..n], &out[..n], &f);
            in_order(out.into_iter().take(n)).fold(init, add)
        } else {
            let slots: Vec<Mutex<Option<J>>> = jobs.collect();
            let out: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
            self.run_slots(&slots, &out, &f);
            in_order(out).fold(init, add)
        }
    }

    /// Run the jobs of `slots` into `out`, thread `tid` taking tid, tid + threads, ...
    fn run_slots<J: Send, R: Send>(
        &self,
        slots: &[Mutex<Option<J>>],
        out: &[Mutex<Option<R>>],
        f: &(impl Fn(J) -> R + Sync),
    ) {
        self.run(&|tid| {
            for k in (tid..slots.len()).step_by(self.threads) {
                let j = slots[k]
                    .lock()
                    .expect("job slot")
                    .take()
                    .expect("job taken once");
                *out[k].lock().expect("result slot") = Some(f(j));
            }
        });
    }
}

/// The results of a section's jobs, in job order (every job has run).
fn in_order<R>(out: impl IntoIterator<Item = Mutex<Option<R>>>) -> impl Iterator<Item = R> {
    out.into_iter()
        .map(|m| m.into_inner().expect("result slot").expect("every job ran"))
}

/// Jobs of a section held on the stack (more than the threads of a small machine times the
/// moving bodies that share out their spheres).
const INLINE: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_thread_runs_its_share_once_per_section() {
        for threads in [1, 2, 3] {
            with_team(threads, |team| {
                for section in 0..200usize {
                    // more jobs than threads too, and more than are held on the stack: each
                    // runs once, and the results come in job order
                    let jobs: Vec<usize> = (0..threads + 1 + (section % 2) * INLINE)
                        .map(|t| t + section)
                        .collect();
                    let want: Vec<usize> = jobs.iter().map(|x| x * 2).collect();
                    let got = team.fold(
                        jobs.into_iter(),
                        |x| x * 2,
                        Vec::new(),
                        |mut a, r| {
                            a.push(r);
                            a
                        },
                    );
                    assert_eq!(got, want, "{threads} threads, section {section}");
                }
            });
        }
    }

    #[test]
    fn lost_time_is_the_wait_beyond_the_slowest_share() {
        let us = Duration::from_micros;
        // the caller's share 10, a worker's 30, all done at 32: 2 lost, 20 were imbalance
        assert_eq!(lost(us(32), us(10), us(30)), us(2));
        // a worker that started late (descheduled): its share 5, done at 2000 → 1990 lost
        assert_eq!(lost(us(2000), us(10), us(5)), us(1990));
        // no wait at all
        assert_eq!(lost(us(10), us(10), us(4)), us(0));
    }

    #[test]
    fn workers_time_their_shares() {
        with_team(2, |team| {
            if team.threads() < 2 {
                return; // a one-core machine has no team
            }
            team.run(&|tid| {
                if tid == 1 {
                    std::thread::sleep(Duration::from_millis(3));
                }
            });
            // the worker's share took at least its 3 ms (so it counts as imbalance, not loss)
            assert!(team.shared.worker_nanos.load(Ordering::Relaxed) >= 3_000_000);
            let (section, late) = team.take_lost();
            assert!(section >= 3_000_000 && late <= section);
        });
    }
}
