//! `cargo bench --bench step`: cost of one step of a dense periodic fault (grains between a
//! fixed rough bottom plate and a top plate under pressure P = 1 with a spring drive).
//!
//! Plain harness (std::time::Instant, no extra crates). Reports, per system size and variant:
//! particle-steps/s (spheres × steps / wall s, best of a few timed chunks after warm-up) with 1
//! and 2 threads, ns per particle-step, neighbour builds per 1000 steps, contacts per grain,
//! clone time / step time, snapshot and state bytes per sphere, the heap an engine holds, and
//! the time of a neighbour rebuild and of the pair kernel alone (replicas through the public
//! `neighbor` / `contact` API).
//!
//! One frictional packing is prepared per size (compressed, quenched, settled; see
//! `common::settled_fault`) and every variant starts from it: frictional (μ = 0.2, rotations),
//! fric-norot (rotations off), frictionless (μ = 0: no tangential history), fric+gravity
//! (g = 10⁻³: the gravity code path, same dynamics) and fric+zbounds (finite z_min/z_max: the
//! guard also scans heights). The 10⁵-grain size runs only frictional and frictionless.
//! The machine load and the share of CPU time the hypervisor stole during the timed chunks
//! (steal%, from /proc/stat) are printed next to every row; p-st/CPU-s (per CPU-second of the
//! process) is the figure to trust on a busy machine, and a 2-thread row with much stolen
//! time does not measure two cores.
//!
//! Environment:
//! - `GRANFAULT_BENCH=quick` (≈ 1 000 grains only, short chunks), `full` (default: 10³, 10⁴,
//!   1.6·10⁴ grains, and 10⁵ briefly), or a comma list of plate sides `l` (grains = 10 l²),
//!   e.g. `GRANFAULT_BENCH=10,40`.
//! - `GRANFAULT_BENCH_THREADS=1,2` thread counts (default 1,2).
//! - `GRANFAULT_BENCH_OUT=path` where to write the table (default
//!   `benches/results/step.txt`, the one baseline, in full mode; `step-quick.txt` etc. for other modes,
//!   which are not kept; the date and host are in the table's header; `-` for none;
//!   a relative path is taken from the repository's top, not from the crate's directory where cargo runs benches).
//! - `GRANFAULT_BENCH_LAMMPS=r1,r2`: LAMMPS rates measured on this machine (1 and 2 ranks) to
//!   print ratios against (`benches/fault_vs_lammps.py` measures both on the same fault).

mod common;

use common::{
    cpu_seconds, cpu_ticks, escaped, load, load1, settled_fault, slab, steal_percent, variant_of,
    Variant,
};
use granfault_core::contact::{hooke_silbert, ContactConsts, PairGeom, PairOut};
use granfault_core::math::min_image;
use granfault_core::neighbor::{BuildInput, NeighborList};
use granfault_core::snapshot::to_bytes;
use granfault_core::{Engine, State, Vec3};
use rayon::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::fmt::Write as _;
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

// ----- a counting allocator: live heap bytes, to state memory per grain exactly ----------------

struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LIVE.fetch_add(l.size(), Ordering::Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
        System.dealloc(p, l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        LIVE.fetch_add(l.size(), Ordering::Relaxed);
        System.alloc_zeroed(l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE.fetch_add(new, Ordering::Relaxed);
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
        System.realloc(p, l, new)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn live() -> usize {
    LIVE.load(Ordering::Relaxed)
}

/// Best (smallest) wall time of `reps` calls of `f`, after one warm-up call.
fn best_of<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    f();
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn contacts_per_grain(e: &Engine) -> f64 {
    let st = e.stats();
    (2 * st.contacts_gg + st.contacts_gb) as f64 / e.state().n_grains as f64
}

/// UTC calendar date from the system clock (days-from-civil inverse, H. Hinnant).
fn utc_date() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs() as i64;
    let z = secs.div_euclid(86400) + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!("{y:04}-{m:02}-{d:02}")
}

fn utc_time() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs();
    format!(
        "{} {:02}:{:02}:{:02} UTC",
        utc_date(),
        secs / 3600 % 24,
        secs / 60 % 60,
        secs % 60
    )
}

/// Output goes to stdout and to the results file.
struct Report {
    text: String,
}
impl Report {
    fn line(&mut self, s: impl AsRef<str>) {
        println!("{}", s.as_ref());
        self.text.push_str(s.as_ref());
        self.text.push('\n');
    }
}

// ----- replicas of the engine's inner loops through the public API ---------------------------

fn build_input<'a>(s: &'a State, friction: bool) -> BuildInput<'a> {
    BuildInput {
        pos: &s.pos,
        radius: &s.radius,
        n_grains: s.n_grains,
        lx: s.config.lx,
        ly: s.config.ly,
        skin: s.config.skin,
        friction,
    }
}

/// The contact law over every pair of a public `NeighborList`, results into a per-pair buffer
/// (the engine's force pass before session 2; it now adds each pair to its spheres at once):
/// the cost of the law alone, without sums or integration, for the kernel% column.
fn pair_pass<const F: bool, const R: bool>(
    s: &State,
    nl: &NeighborList,
    inv_m: &[f64],
    xi: &mut [Vec3],
    out: &mut [PairOut],
) -> u64 {
    // Hooke–Silbert constants (the reference pair matters only to a Hertzian law)
    let gg = ContactConsts::new(&s.config.grain_grain, 0.5, 0.25);
    let gb = ContactConsts::new(&s.config.grain_body, 1.0, 0.25);
    let (lx, ly, dt, ng) = (s.config.lx, s.config.ly, s.config.dt, s.n_grains);
    let pair = |p: usize, o: &mut PairOut, x: &mut Vec3| -> u64 {
        let (i, j) = (nl.first[p] as usize, nl.nbr[p] as usize);
        let (pi, pj) = (s.pos[i], s.pos[j]);
        let d = Vec3::new(
            min_image(pi.x - pj.x, lx),
            min_image(pi.y - pj.y, ly),
            pi.z - pj.z,
        );
        let (ri, rj) = (s.radius[i], s.radius[j]);
        let rs = ri + rj;
        let r2 = d.length_squared();
        if r2 >= rs * rs {
            *o = PairOut::default();
            if F {
                *x = Vec3::ZERO;
            }
            return 0;
        }
        let r = r2.sqrt();
        let n = d / r;
        let delta = rs - r;
        let h = 0.5 * delta;
        let spin = if R {
            s.omega[i] * (ri - h) + s.omega[j] * (rj - h)
        } else {
            Vec3::ZERO
        };
        let c = if j >= ng { &gb } else { &gg };
        let meff = 1.0 / (inv_m[i] + inv_m[j]);
        let geom = PairGeom {
            n,
            delta,
            vr: s.vel[i] - s.vel[j],
            spin,
            meff,
            ri,
            rj,
        };
        let (res, _) = hooke_silbert::<F, false>(c, &geom, x, dt);
        *o = res;
        1
    };
    if F {
        out.par_iter_mut()
            .zip(xi.par_iter_mut())
            .enumerate()
            .with_min_len(2048)
            .map(|(p, (o, x))| pair(p, o, x))
            .sum()
    } else {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(2048)
            .map(|(p, o)| {
                let mut u = Vec3::ZERO;
                pair(p, o, &mut u)
            })
            .sum()
    }
}

// ----- one measurement -----------------------------------------------------------------------

struct Row {
    variant: Variant,
    threads: usize,
    grains: usize,
    spheres: usize,
    rate: f64,
    /// spheres × steps per CPU-second of the process (all its threads; mean over the chunks)
    cpu_rate: f64,
    builds_per_k: f64,
    z: f64,
    pairs_per_grain: f64,
    clone_over_step: f64,
    snap_b: f64,
    heap_b: f64,
    history_b: f64,
    rebuild_over_step: f64,
    kernel_share: f64,
    load: f64,
    /// % of the machine's CPU time stolen by the hypervisor during the timed chunks
    steal: f64,
}

struct Plan {
    /// quenched rounds of 100 steps and free steps of the frictional preparation
    quench_rounds: u64,
    free: u64,
    /// steps each variant runs from the prepared packing before it is timed
    adapt: u64,
    /// target wall time of one timed chunk (s)
    chunk_s: f64,
    reps: usize,
    variants: Vec<Variant>,
}

fn plan_for(l: usize, quick: bool) -> Plan {
    let all = vec![
        Variant::Frictional,
        Variant::NoRotation,
        Variant::Frictionless,
        Variant::Gravity,
        Variant::ZBounds,
    ];
    if quick {
        return Plan {
            quench_rounds: 6,
            free: 400,
            adapt: 100,
            chunk_s: 0.15,
            reps: 3,
            variants: all,
        };
    }
    match l {
        0..=40 => Plan {
            quench_rounds: 10,
            free: 1000,
            adapt: 300,
            chunk_s: 0.3,
            reps: 5,
            variants: all,
        },
        // 10⁵ grains: briefly, the review's fault and the frictionless one, from a packing
        // prepared like the smaller ones (same layers and steps, so the same contacts per grain)
        _ => Plan {
            quench_rounds: 10,
            free: 1000,
            adapt: 100,
            chunk_s: 0.4,
            reps: 2,
            variants: vec![Variant::Frictional, Variant::Frictionless],
        },
    }
}

fn measure(
    settled: &State,
    l: usize,
    v: Variant,
    thread_list: &[usize],
    plan: &Plan,
    rep: &mut Report,
) -> Vec<Row> {
    let state = variant_of(settled, v);
    let (ng, ns) = (state.n_grains, state.n_spheres());
    let mut e = Engine::new(state, *thread_list.iter().max().unwrap()).expect("engine");
    let t = Instant::now();
    e.steps(plan.adapt).expect("adapt");
    let settle_s = t.elapsed().as_secs_f64();
    let friction = e.has_history();
    let rotation = friction && e.state().config.rotation;
    let mut rows = Vec::new();
    for &th in thread_list {
        e.set_threads(th).unwrap();
        // calibrate the chunk length from a short run
        let t = Instant::now();
        e.steps(20).unwrap();
        let per_step = t.elapsed().as_secs_f64() / 20.0;
        let chunk = ((plan.chunk_s / per_step) as u64).clamp(20, 5000);
        let b0 = e.neighbor_builds();
        let mut total_steps = 0u64;
        let c0 = cpu_seconds();
        let k0 = cpu_ticks();
        let dt_chunk = best_of(plan.reps, || {
            e.steps(chunk).unwrap();
            total_steps += chunk;
        });
        let cpu_per_step = (cpu_seconds() - c0) / total_steps as f64;
        let steal = steal_percent(k0, cpu_ticks());
        let builds = e.neighbor_builds() - b0;
        let step_s = dt_chunk / chunk as f64;
        let rate = ns as f64 / step_s;

        // clone (export + fresh workspace: list build + one force evaluation)
        let clone_s = best_of(3, || {
            black_box(e.clone());
        });

        // heap of one running engine: live bytes a clone adds once it has stepped (state,
        // workspace and the pass's buffers, which a clone starts without; the pool is shared)
        let before = live();
        let mut c = e.clone();
        c.steps(2).unwrap();
        let heap = live() - before;
        drop(c);
        let snap = to_bytes(&e.export_state()).len();

        // neighbour rebuild alone (serial, as in the engine), into a list that already holds
        // the previous build (so the history carry-over is included)
        let s = e.state().clone();
        let inp = build_input(&s, friction);
        let mut nl = NeighborList::default();
        nl.rebuild(&inp);
        if friction {
            nl.xi
                .iter_mut()
                .for_each(|x| *x = Vec3::new(1e-9, 0.0, 0.0));
        }
        let rebuild_s = best_of(3, || nl.rebuild(&inp));

        // pair kernel alone over that list
        let mut inv_m = vec![0.0; ns];
        for (x, m) in inv_m.iter_mut().zip(&s.mass).take(ng) {
            *x = 1.0 / m;
        }
        for b in &s.bodies {
            inv_m[b.first..b.first + b.offsets.len()].fill(b.inv_contact_mass());
        }
        let mut out = vec![PairOut::default(); nl.n_pairs()];
        let mut xi = vec![Vec3::ZERO; if friction { nl.n_pairs() } else { 0 }];
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(th)
            .build()
            .unwrap();
        let kernel_s = pool.install(|| {
            best_of(5, || {
                let n = match (friction, rotation) {
                    (false, _) => pair_pass::<false, false>(&s, &nl, &inv_m, &mut xi, &mut out),
                    (true, false) => pair_pass::<true, false>(&s, &nl, &inv_m, &mut xi, &mut out),
                    (true, true) => pair_pass::<true, true>(&s, &nl, &inv_m, &mut xi, &mut out),
                };
                black_box(n);
            })
        });

        let row = Row {
            variant: v,
            threads: th,
            grains: ng,
            spheres: ns,
            rate,
            cpu_rate: ns as f64 / cpu_per_step,
            builds_per_k: 1000.0 * builds as f64 / total_steps as f64,
            z: contacts_per_grain(&e),
            pairs_per_grain: e.n_pairs() as f64 / ng as f64,
            clone_over_step: clone_s / step_s,
            snap_b: snap as f64 / ns as f64,
            heap_b: heap as f64 / ng as f64,
            history_b: e.history_bytes() as f64 / ng as f64,
            rebuild_over_step: rebuild_s / step_s,
            kernel_share: kernel_s / step_s,
            load: load1(),
            steal,
        };
        rep.line(fmt_row(&row));
        rows.push(row);
    }
    eprintln!(
        "  ({} l={l}: {} adaptation steps in {:.2} s)",
        v.name(),
        plan.adapt,
        settle_s
    );
    rows
}

const HEADER: &str = "  grains spheres variant      thr  p-steps/s  ns/p-step  p-st/CPU-s  builds/1k  Z    pairs/g  clone/step  rebuild/step  kernel%  snapB/sph  heapB/grain  histB/grain  load1  steal%";

fn fmt_row(r: &Row) -> String {
    format!(
        "{:>8} {:>7} {:<12} {:>3}  {:>9.3e}  {:>9.1}  {:>10.3e}  {:>9.1}  {:>4.2} {:>7.1}  {:>10.1}  {:>12.2}  {:>6.0}%  {:>9.1}  {:>11.0}  {:>11.0}  {:>5.2}  {:>6.1}",
        r.grains,
        r.spheres,
        r.variant.name(),
        r.threads,
        r.rate,
        1e9 / r.rate,
        r.cpu_rate,
        r.builds_per_k,
        r.z,
        r.pairs_per_grain,
        r.clone_over_step,
        r.rebuild_over_step,
        100.0 * r.kernel_share,
        r.snap_b,
        r.heap_b,
        r.history_b,
        r.load,
        r.steal
    )
}

/// Cost of a `steps` call (a checkpoint at most every 1000 steps, a team start with threads > 1):
/// n × steps(1) against steps(n), the two taken alternately.
fn call_overhead(l: usize, rep: &mut Report) {
    let mut e = Engine::new(slab(l as f64, 10, 7, Variant::Frictional), 1).unwrap();
    e.steps(300).unwrap();
    let n = 200;
    let (mut chunked, mut single) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..4 {
        chunked = chunked.min(best_of(1, || e.steps(n).unwrap()));
        single = single.min(best_of(1, || {
            for _ in 0..n {
                e.steps(1).unwrap();
            }
        }));
    }
    rep.line(format!(
        "  steps(1) x {n} vs steps({n}), {} grains, 1 thread: {:.3} s vs {:.3} s -> {:.2} extra step-equivalents per steps() call",
        e.state().n_grains,
        single,
        chunked,
        (single - chunked) / (chunked / n as f64) / n as f64
    ));
}

fn main() {
    // cargo bench passes `--bench`; ignore arguments, configure through the environment
    let mode = std::env::var("GRANFAULT_BENCH").unwrap_or_else(|_| "full".into());
    let quick = mode == "quick";
    let sizes: Vec<usize> = match mode.as_str() {
        "quick" => vec![10],
        "full" | "" => vec![10, 32, 40, 100],
        list => list
            .split(',')
            .map(|s| {
                s.trim()
                    .parse()
                    .expect("GRANFAULT_BENCH: quick, full or l1,l2,...")
            })
            .collect(),
    };
    let threads: Vec<usize> = std::env::var("GRANFAULT_BENCH_THREADS")
        .map(|s| {
            s.split(',')
                .map(|x| x.trim().parse().expect("GRANFAULT_BENCH_THREADS"))
                .collect()
        })
        .unwrap_or_else(|_| vec![1, 2]);

    let mut rep = Report {
        text: String::new(),
    };
    rep.line(format!(
        "granfault-core step benchmark  {}  mode={mode}",
        utc_time()
    ));
    rep.line(format!(
        "machine: {} cpus ({}), load avg at start {}",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(0),
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(
                |c| c.lines().find(|l| l.starts_with("model name")).map(|l| l
                    .split(':')
                    .nth(1)
                    .unwrap_or("")
                    .trim()
                    .to_string())
            )
            .unwrap_or_default(),
        load()
    ));
    rep.line("system: slab(l, 10 layers): 10 l^2 grains (d=1, m=1) on a jittered lattice between two rough plates of");
    rep.line("        l^2 glued spheres (square lattice, random heights: no holes), periodic l x l, P = 1 on the top plate,");
    rep.line("        spring drive k = 1, v = 0.5; kn=2000, e=0.8, mu=0.2, dt=5e-3, skin 0.25. One frictional packing per");
    rep.line("        size (compressed at 20 P with quenches, then settled); every variant starts from it.");
    rep.line("        Variants: fric-norot = rotation off; frictionless = mu 0 (no history); fric+gravity = g (0,0,-1e-3)");
    rep.line("        (code path, same dynamics); fric+zbounds = finite z_min/z_max (guard scans heights).");
    rep.line("        LAMMPS on the same packing at the same moment: benches/compare_lammps.sh");
    rep.line(format!(
        "State::bytes_per_sphere() = {} B",
        State::bytes_per_sphere()
    ));
    rep.line("columns: p-steps/s = spheres x steps / wall s (best chunk); p-st/CPU-s = the same per CPU-second of the");
    rep.line("         process (all threads, mean of the chunks: insensitive to other jobs; with 2 threads it shows");
    rep.line("         parallel efficiency); Z = contacts per grain (2 gg + gb)/grains;");
    rep.line("         pairs/g = Verlet pairs per grain; clone/step = Engine::clone time / one step; rebuild/step = one");
    rep.line("         NeighborList::rebuild (public API, serial, with history carry) / one step; kernel% = the contact law");
    rep.line("         alone over every listed pair (th rayon threads, per-pair buffer) / one step; snapB/sph = snapshot bytes per sphere;");
    rep.line("         heapB/grain = live heap of one Engine (state+workspace) per grain; histB/grain = tangential history");
    rep.line("");
    rep.line(HEADER);
    let mut all = Vec::new();
    for &l in &sizes {
        let plan = plan_for(l, quick);
        let t = Instant::now();
        let settled = settled_fault(
            l,
            plan.quench_rounds,
            plan.free,
            *threads.iter().max().unwrap(),
        );
        rep.line(format!(
            "  -- l = {l}: frictional packing prepared in {} steps ({:.1} s; {} grains escaped); every variant starts from it",
            plan.quench_rounds * 100 + plan.free,
            t.elapsed().as_secs_f64(),
            escaped(&settled)
        ));
        for &v in &plan.variants {
            all.extend(measure(&settled, l, v, &threads, &plan, &mut rep));
        }
    }
    rep.line("");
    // per-core flatness and the LAMMPS comparison
    for &th in &threads {
        let fr: Vec<&Row> = all
            .iter()
            .filter(|r| r.variant == Variant::Frictional && r.threads == th)
            .collect();
        if fr.len() > 1 {
            let ns: Vec<f64> = fr.iter().map(|r| 1e9 / r.rate).collect();
            let (lo, hi) = ns
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            let cpu: Vec<f64> = fr.iter().map(|r| 1e9 / r.cpu_rate).collect();
            let (clo, chi) = cpu
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            rep.line(format!(
                "frictional, {th} thread(s): ns/particle-step from {:.1} to {:.1} over {}..{} grains: spread {:+.0}% (target within 20%); \
                 CPU-ns/particle-step {:.1} to {:.1}: {:+.0}%",
                lo,
                hi,
                fr.first().unwrap().grains,
                fr.last().unwrap().grains,
                100.0 * (hi / lo - 1.0),
                clo,
                chi,
                100.0 * (chi / clo - 1.0)
            ));
        }
    }
    // LAMMPS on this machine, if measured (`python benches/fault_vs_lammps.py` runs both side
    // by side on the same fault; this slab is not that fault, so these ratios are indicative)
    if let Ok(rates) = std::env::var("GRANFAULT_BENCH_LAMMPS") {
        let lmp: Vec<f64> = rates
            .split(',')
            .map(|x| {
                x.parse()
                    .expect("GRANFAULT_BENCH_LAMMPS: rates on 1 and 2 ranks, e.g. 6.8e6,7.8e6")
            })
            .collect();
        for r in all.iter().filter(|r| r.variant == Variant::Frictional) {
            let Some(&l) = lmp.get(r.threads - 1) else {
                continue;
            };
            rep.line(format!(
                "vs LAMMPS gran/hooke/history ({l:.2e} p-steps/s on {} rank(s), given): {} grains, {} thr: {:.2}x wall",
                r.threads, r.grains, r.threads, r.rate / l
            ));
        }
    }
    if let Some(&l) = sizes.first() {
        call_overhead(l, &mut rep);
    }
    rep.line(format!("load avg at end {}  ({})", load(), utc_time()));

    let out = std::env::var("GRANFAULT_BENCH_OUT").unwrap_or_else(|_| {
        let tag = if mode == "full" {
            String::new()
        } else {
            format!("-{}", mode.replace(',', "_"))
        };
        format!(
            "{}/../../benches/results/step{tag}.txt",
            env!("CARGO_MANIFEST_DIR")
        )
    });
    if out != "-" {
        let top = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let out = top.join(&out);
        if let Some(dir) = out.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        let mut text = String::new();
        let _ = write!(text, "{}", rep.text);
        match std::fs::write(&out, text) {
            Ok(()) => eprintln!("wrote {}", out.display()),
            Err(err) => eprintln!("could not write {}: {err}", out.display()),
        }
    }
}
