//! Everything that depends on the instruction set, and every `unsafe` of the hot loops: which
//! instruction set they run with ([`Isa`], chosen at run time per engine: wheels stay portable),
//! the dispatch that compiles a loop for AVX2 besides baseline x86-64 ([`Kernel`],
//! [`dispatch`]), the hand-written AVX2 loops that fill the contact lanes and drift the grains
//! ([`avx2`]), and the few unchecked accesses of the force pass.
//!
//! An AVX-512 version (8 lanes, gathers and compress-stores) was dropped: it was slower than the
//! AVX2 one on both AVX-512 hosts measured (a Xeon by 20–35 %, an AMD EPYC Zen 5 by 5–10 %;
//! docs/performance.md).
//!
//! Contract: every version computes the bits of the scalar code it replaces (the same IEEE
//! operations in the same order; Rust never contracts a product and a sum into an FMA), so the
//! choice of instruction set changes no result (`tests/isa.rs`, and the unit tests of
//! [`avx2`] against the scalar definitions).

pub(crate) mod avx2;

use std::sync::atomic::{AtomicU8, Ordering};

use crate::contact::lanes::{Lanes, CAP};
use crate::kick_drift::{Bad, DriftConsts, DriftJob};
use crate::math::Vec3;

/// An instruction set the passes can run with. The code writes no fused multiply-add and Rust
/// never lets LLVM contract a product and a sum, so every version computes the same bits
/// (`tests/isa.rs`). Each engine holds its own (`Engine::isa_choice`): by default the fastest on its
/// system, measured on its first steps (`crate::engine::IsaChoice`).
///
/// With AVX2 the lanes are filled by the load, transpose and table-permute loops of [`avx2`],
/// the law runs 4 lanes wide and the grains are drifted four at a time (the same bits again).
#[derive(Clone, Copy, PartialEq, Eq, Debug, PartialOrd, Ord)]
#[repr(u8)]
pub enum Isa {
    /// Baseline x86-64 (SSE2), or any other architecture.
    Base = 1,
    /// AVX2 and FMA: 4 lanes of f64.
    Avx2 = 2,
}

impl Isa {
    /// Every version, narrowest first.
    pub const ALL: [Isa; 2] = [Isa::Base, Isa::Avx2];

    /// The name `GRANFAULT_ISA` and the bindings use: `base`, `avx2`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Base => "base",
            Isa::Avx2 => "avx2",
        }
    }

    /// The version called `name` ([`Isa::name`]), if any.
    pub fn from_name(name: &str) -> Option<Isa> {
        Isa::ALL.into_iter().find(|i| i.name() == name)
    }

    /// Whether this CPU runs it.
    pub fn available(self) -> bool {
        self <= best_isa()
    }
}

static BEST: AtomicU8 = AtomicU8::new(0);

/// The widest version this CPU runs.
pub fn best_isa() -> Isa {
    match BEST.load(Ordering::Relaxed) {
        1 => Isa::Base,
        2 => Isa::Avx2,
        _ => {
            let best = detect();
            BEST.store(best as u8, Ordering::Relaxed);
            best
        }
    }
}

/// The versions this CPU runs, narrowest first.
pub fn available_isas() -> Vec<Isa> {
    Isa::ALL.into_iter().filter(|i| i.available()).collect()
}

fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            return Isa::Avx2;
        }
    }
    Isa::Base
}

/// A loop to compile for each instruction set: `run` must be `#[inline(always)]`, so that each
/// of [`dispatch`]'s versions holds its own copy, compiled with that version's features.
pub(crate) trait Kernel {
    type Out;
    fn run(self) -> Self::Out;
}

/// Run `k` compiled for `isa`, which the CPU must have ([`Isa::available`]; the engine only
/// holds such a one).
pub(crate) fn dispatch<K: Kernel>(isa: Isa, k: K) -> K::Out {
    debug_assert!(isa.available());
    match isa {
        // SAFETY: the CPU has the features (the engine holds no other version)
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { run_avx2(k) },
        _ => k.run(),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<K: Kernel>(k: K) -> K::Out {
    k.run()
}

/// What a span screen reads: the half list and the spheres.
pub(crate) struct SpanInput<'a> {
    pub nbr: &'a [u32],
    pub first: &'a [u32],
    pub pos: &'a [Vec3],
    pub radius: &'a [f64],
    /// R when every sphere has it (read by the AVX2 screen only).
    pub uniform_radius: Option<f64>,
    pub lx: f64,
    pub ly: f64,
}

/// Whether sphere and pair indices stay within the gathers' 32-bit offsets (3 per `Vec3`).
pub(crate) fn fits(n_spheres: usize, n_pairs: usize) -> bool {
    n_spheres.max(n_pairs) < (i32::MAX as usize) / 3
}

/// The AVX2 screen of the listed pairs `p0..p1` (whole rows): the touching pairs whose second
/// member is below `limit` appended to `out`, with `body = Some((first body sphere, lanes))`
/// the touching grain–body pairs to those lanes, the springs (`xi` from pair `base`; untouched
/// without friction `F`) of the others cleared.
///
/// Relies on what the force pass guarantees (debug builds check the room): the CPU has AVX2
/// (the pass's `fill`) and the indices [`fits`]; the list's indices are in bounds of `s`; `out`
/// and the body lanes have room for `p1 − p0` rounded up to 4 more lanes.
#[inline(always)]
pub(crate) fn screen_span<const F: bool>(
    s: &SpanInput,
    (p0, p1): (usize, usize),
    limit: u32,
    body: Option<(u32, &mut Lanes)>,
    xi: &mut [Vec3],
    base: usize,
    out: &mut Lanes,
) {
    debug_assert!(Isa::Avx2.available());
    debug_assert!(out.n + (p1 - p0).next_multiple_of(4) <= CAP && (!F || p1 - base <= xi.len()));
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the CPU has AVX2 and the indices are in bounds (see above)
    unsafe {
        match s.uniform_radius {
            Some(_) => avx2::screen_span::<F, true>(s, (p0, p1), limit, body, xi, base, out),
            None => avx2::screen_span::<F, false>(s, (p0, p1), limit, body, xi, base, out),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (s, p0, p1, limit, body, xi, base, out);
}

/// The AVX2 gather of the lanes' velocities v_i − v_j, spins (with rotations `R`), springs
/// (with friction `F`, `xi` from pair `base`) and effective masses (`uniform`: every pair's,
/// else from `inv_m`); `v`, `o` hold the spheres from `a`. Relies on the CPU having AVX2 (as in
/// [`screen_span`]) and on the lanes' indices being in bounds (they come from the list).
#[inline(always)]
pub(crate) fn gather<const F: bool, const R: bool>(
    l: &mut Lanes,
    vox: (&[Vec3], &[Vec3], &[Vec3]),
    a: usize,
    base: usize,
    uniform: Option<f64>,
    inv_m: &[f64],
) {
    debug_assert!(Isa::Avx2.available());
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the CPU has AVX2; the indices are in bounds (see above)
    unsafe {
        avx2::gather::<F, R>(l, vox, a, base, uniform, inv_m);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (l, vox, a, base, uniform, inv_m);
}

/// The grains' kick and drift of `share` ([`DriftJob`]), four at a time with `isa` AVX2, else
/// one by one.
pub(crate) fn drift<const R: bool>(isa: Isa, k: &DriftConsts, share: DriftJob) -> (f64, Bad) {
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Base {
        debug_assert!(isa.available());
        // SAFETY: the CPU has AVX2 (the engine holds no version it lacks); `k` holds every grain of the share
        return unsafe { avx2::drift::<R>(k, share) };
    }
    share.each::<R>(k, 0)
}

/// Ask the caches for the second members of the `CAP` listed pairs from `from` (the next
/// block): their positions, and for the range's grains (`a..b`) velocities, spins, forces and
/// torques. In layer order a row's partners in the next layer lie about a layer's worth of
/// spheres ahead, beyond L2 for large systems; the screen and the gather would wait for them.
/// Into L2, not L1: a block's lanes (~60 KB) would evict them from L1 before the next block
/// (measured at 3.6·10⁴ grains: best 135 and 154 ns per particle-step against 143 and 183).
#[inline(always)]
pub(crate) fn prefetch_partners(
    (nbr, pos): (&[u32], &[Vec3]),
    (v, o, f, t): (&[Vec3], &[Vec3], &[Vec3], &[Vec3]),
    a: usize,
    b: usize,
    from: usize,
) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        let to = (from + CAP).min(nbr.len());
        for &j in &nbr[from.min(to)..to] {
            let j = j as usize;
            // SAFETY: prefetches never fault; the pointers are in bounds
            unsafe {
                _mm_prefetch::<_MM_HINT_T1>(pos.as_ptr().add(j) as *const i8);
                if j < b {
                    for x in [v, o, f, t] {
                        _mm_prefetch::<_MM_HINT_T1>(x.as_ptr().add(j - a) as *const i8);
                    }
                }
            }
        }
    }
}

/// Whether two runs of vectors hold the same bits (not values: −0 and +0 compare equal).
pub(crate) fn same_bits(a: &[Vec3], b: &[Vec3]) -> bool {
    // SAFETY: a Vec3 is three f64 without padding, so a run of n is 3n u64
    let bits =
        |v: &[Vec3]| unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u64, 3 * v.len()) };
    bits(a) == bits(b)
}
