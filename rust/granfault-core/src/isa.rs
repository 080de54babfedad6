//! Which instruction set the hot loops run with. They are compiled for AVX-512 and AVX2 besides
//! baseline x86-64, and the best the CPU has is taken at run time (wheels stay portable).

use std::sync::atomic::{AtomicU8, Ordering};

/// The instruction set the passes run with, chosen once from what the CPU has (or by
/// [`set_isa`]). The code writes no fused multiply-add and Rust never lets LLVM contract a
/// product and a sum, so every version computes the same bits (`tests/isa.rs`).
///
/// The default is the widest available. With AVX-512 the lanes are also filled by the gather
/// and compress loops of `wide.rs`, with AVX2 by the load, transpose and table-permute loops of
/// `wide4.rs` (the same bits again); the grains are drifted by `wide4.rs` with either (its
/// AVX-512 drift was left behind when the drift took over the final kick and the guard's
/// screen: untestable on the AVX2 machine, and a few per cent of a step). Measured on a Xeon
/// (2 cores; `profile_step`, best of 3–5, alternating, before `wide4.rs`): AVX-512 against
/// AVX2 1.33× on a 1 546-sphere fault with 1 thread, 1.05× with 2, 1.50× on a 6 184-sphere
/// fault with 1 thread. On an AMD EPYC (Zen 3, no AVX-512), `wide4.rs` and the grain–body
/// lanes take a step of that fault from 1.59 to 1.20 million instructions (cachegrind).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(u8)]
pub enum Isa {
    /// Baseline x86-64 (SSE2), or any other architecture.
    Base = 1,
    /// AVX2 and FMA: 4 lanes of f64.
    Avx2 = 2,
    /// AVX-512 F/VL/DQ: 8 lanes of f64 and 32 vector registers.
    Avx512 = 3,
}

static ISA: AtomicU8 = AtomicU8::new(0);

/// The best version this CPU runs.
fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        let avx512 = is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512vl")
            && is_x86_feature_detected!("avx512dq");
        if avx2 && avx512 {
            return Isa::Avx512;
        }
        if avx2 {
            return Isa::Avx2;
        }
    }
    Isa::Base
}

/// The version in use.
pub fn isa() -> Isa {
    match ISA.load(Ordering::Relaxed) {
        1 => Isa::Base,
        2 => Isa::Avx2,
        3 => Isa::Avx512,
        _ => {
            let best = detect();
            ISA.store(best as u8, Ordering::Relaxed);
            best
        }
    }
}

/// Run the passes with `want` from now on, in every engine of the process (for tests and
/// benchmarks: the choice changes no bit). Refused, returning the version kept, when the CPU
/// lacks it.
pub fn set_isa(want: Isa) -> Isa {
    let got = if want as u8 <= detect() as u8 { want } else { detect() };
    ISA.store(got as u8, Ordering::Relaxed);
    got
}

/// For a job type with an `#[inline(always)] fn run_body<const ..: bool>(self, args) -> ret`:
/// `run`, which dispatches to `run_avx512`, `run_avx2` (the body compiled with those features)
/// or the baseline body, after [`isa()`](crate::isa::isa).
macro_rules! isa_versions {
    (<$($g:ident),*> $ret:ty; $($arg:ident: $ty:ty),*) => {
        pub(crate) fn run<$(const $g: bool),*>(self, $($arg: $ty),*) -> $ret {
            match $crate::isa::isa() {
                // SAFETY: the CPU has the features (checked at run time by `isa`)
                #[cfg(target_arch = "x86_64")]
                $crate::isa::Isa::Avx512 => unsafe { self.run_avx512::<$($g),*>($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                $crate::isa::Isa::Avx2 => unsafe { self.run_avx2::<$($g),*>($($arg),*) },
                _ => self.run_body::<$($g),*>($($arg),*),
            }
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq")]
        unsafe fn run_avx512<$(const $g: bool),*>(self, $($arg: $ty),*) -> $ret {
            self.run_body::<$($g),*>($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        unsafe fn run_avx2<$(const $g: bool),*>(self, $($arg: $ty),*) -> $ret {
            self.run_body::<$($g),*>($($arg),*)
        }
    };
}
pub(crate) use isa_versions;

