//! Which instruction set an engine's passes run with ([`IsaChoice`]): forced (by the
//! environment variable `GRANFAULT_ISA` or [`Engine::force_isa`]), or measured on the system
//! itself. Every version gives the same bits (`tests/isa.rs`), so the choice changes no result,
//! only the speed.
//!
//! The measurement uses the run's own first steps: they go in blocks of [`TRIAL_BLOCK`] steps,
//! each block with one candidate, the candidates in turn for [`TRIAL_ROUNDS`] rounds; then the
//! engine keeps the candidate whose fastest block was fastest (the minimum: another job on the
//! machine only ever adds time). A block's time leaves out its neighbour-list builds: they do
//! not depend on the instruction set, and a block that happened to hold one more would lose by
//! it (a build of a sticking fault takes tens of steps' worth of a block's time). No step is
//! run twice, so the trial costs only what the slower
//! versions lose against the kept one, over at most `TRIAL_ROUNDS × TRIAL_BLOCK ×
//! (candidates − 1)` = 200 steps with the two versions: 0.03 % of the quick fault's 8·10⁵ steps.
//! A block spans `steps` calls (only the time inside them counts), a clone keeps its original's
//! choice, and a restored snapshot measures again.

use std::time::Instant;

use super::Engine;
use crate::error::{invalid, Result};
use crate::simd::{available_isas, Isa};

/// Steps per trial block (a block of the quick fault takes about 10 ms on one core).
pub const TRIAL_BLOCK: u64 = 50;
/// Rounds of blocks over the candidates.
pub const TRIAL_ROUNDS: usize = 4;

/// How an engine's instruction set was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IsaHow {
    /// By timing the candidates on the first steps (done).
    Measured,
    /// The timing is still running: the current version is the candidate of this block.
    Measuring,
    /// By `GRANFAULT_ISA` or [`Engine::force_isa`].
    Forced,
    /// The CPU runs one version only.
    Only,
}

impl IsaHow {
    pub fn name(self) -> &'static str {
        match self {
            IsaHow::Measured => "measured",
            IsaHow::Measuring => "measuring",
            IsaHow::Forced => "forced",
            IsaHow::Only => "only",
        }
    }
}

/// The instruction set of an engine and how it was chosen.
#[derive(Clone, Debug)]
pub struct IsaChoice {
    current: Isa,
    how: IsaHow,
    /// Per candidate, its fastest trial block so far in ns per step (NaN before its first).
    timings: Vec<(Isa, f64)>,
    /// The block under way: its index over rounds × candidates, its steps and ns so far.
    block: usize,
    block_steps: u64,
    block_ns: u128,
    /// Time of the neighbour-list builds since the last booking (left out of the blocks).
    list_ns: u128,
}

impl IsaChoice {
    fn new(current: Isa, how: IsaHow, timings: Vec<(Isa, f64)>) -> IsaChoice {
        IsaChoice {
            current,
            how,
            timings,
            block: 0,
            block_steps: 0,
            block_ns: 0,
            list_ns: 0,
        }
    }

    /// Measure among every version the CPU runs (one version: use it).
    pub fn measured() -> IsaChoice {
        let cands = available_isas();
        if cands.len() == 1 {
            return IsaChoice::new(cands[0], IsaHow::Only, Vec::new());
        }
        let timings = cands.iter().map(|&i| (i, f64::NAN)).collect();
        IsaChoice::new(cands[0], IsaHow::Measuring, timings)
    }

    /// Steps the measurement takes on this CPU (0 with one version): the blocks of every round.
    pub fn trial_steps() -> u64 {
        match available_isas().len() {
            1 => 0,
            n => TRIAL_ROUNDS as u64 * TRIAL_BLOCK * n as u64,
        }
    }

    /// `isa`, refused when the CPU lacks it (`what` names the setting in the error).
    pub fn forced(isa: Isa, what: &str) -> Result<IsaChoice> {
        if !isa.available() {
            let have: Vec<_> = available_isas().iter().map(|i| i.name()).collect();
            return Err(invalid(
                what,
                format!(
                    "{}: this CPU lacks it; it runs {} (or leave the choice to the engine's measurement)",
                    isa.name(),
                    have.join(", ")
                ),
            ));
        }
        Ok(IsaChoice::new(isa, IsaHow::Forced, Vec::new()))
    }

    /// What `GRANFAULT_ISA` asks for: unset, empty or `auto`: [`IsaChoice::measured`]; `base`,
    /// `avx2`: that version ([`IsaChoice::forced`]); anything else is refused (`avx512` with
    /// the reason it was dropped).
    pub fn from_env() -> Result<IsaChoice> {
        match std::env::var("GRANFAULT_ISA") {
            Err(_) => Ok(IsaChoice::measured()),
            Ok(v) if v.is_empty() || v == "auto" => Ok(IsaChoice::measured()),
            Ok(v) => match Isa::from_name(&v) {
                Some(isa) => IsaChoice::forced(isa, "GRANFAULT_ISA"),
                None => Err(invalid("GRANFAULT_ISA", unknown_isa(&v))),
            },
        }
    }

    /// The version the passes run with now.
    pub fn current(&self) -> Isa {
        self.current
    }

    pub fn how(&self) -> IsaHow {
        self.how
    }

    /// Each candidate's fastest trial block, ns per step (empty unless measured or measuring).
    pub fn timings(&self) -> &[(Isa, f64)] {
        &self.timings
    }

    /// Whether the trial is running (the list builds are then timed).
    pub(super) fn measuring(&self) -> bool {
        self.how == IsaHow::Measuring
    }

    /// A neighbour-list build took `ns` (it is left out of the block's time).
    pub(super) fn list_build_took(&mut self, ns: u128) {
        self.list_ns += ns;
    }

    /// Steps left in the trial block under way, None when no trial is running.
    fn block_left(&self) -> Option<u64> {
        self.measuring().then(|| TRIAL_BLOCK - self.block_steps)
    }

    /// Book `steps` steps that took `ns` with the current candidate (less the list builds among
    /// them); at the end of a block move to the next candidate, after the last round keep the
    /// fastest.
    fn book(&mut self, steps: u64, ns: u128) {
        self.block_steps += steps;
        self.block_ns += ns.saturating_sub(std::mem::take(&mut self.list_ns));
        if self.block_steps < TRIAL_BLOCK {
            return;
        }
        let n = self.timings.len();
        let per_step = self.block_ns as f64 / self.block_steps as f64;
        let t = &mut self.timings[self.block % n].1;
        *t = t.min(per_step); // NaN (no block yet) gives way to any time
        self.block += 1;
        (self.block_steps, self.block_ns) = (0, 0);
        if self.block < TRIAL_ROUNDS * n {
            self.current = self.timings[self.block % n].0;
            return;
        }
        let fastest = self
            .timings
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("candidates");
        self.current = fastest.0;
        self.how = IsaHow::Measured;
    }
}

/// Why `name` names no version, and which do.
pub fn unknown_isa(name: &str) -> String {
    let dropped = if name == "avx512" {
        " (the AVX-512 version was dropped: AVX2 was faster on every AVX-512 CPU measured, \
         docs/performance.md)"
    } else {
        ""
    };
    format!("{name:?} is no instruction set{dropped}; give auto, base or avx2")
}

impl Engine {
    /// The instruction set the passes run with now, and how it was chosen ([`IsaChoice`]).
    pub fn isa_choice(&self) -> &IsaChoice {
        &self.work.isa
    }

    /// Run the passes with `isa` from now on (refused when the CPU lacks it). The bits do not
    /// change.
    pub fn force_isa(&mut self, isa: Isa) -> Result<()> {
        self.work.isa = IsaChoice::forced(isa, "isa")?;
        Ok(())
    }

    /// Choose the instruction set again by timing the candidates on the next steps.
    pub fn measure_isa(&mut self) {
        self.work.isa = IsaChoice::measured();
    }

    /// `run(self, n)`, with the first steps timed in trial blocks while a measurement runs.
    pub(super) fn with_isa_trial(
        &mut self,
        mut n: u64,
        run: fn(&mut Engine, u64) -> Result<()>,
    ) -> Result<()> {
        while n > 0 {
            let Some(left) = self.work.isa.block_left() else {
                break;
            };
            let m = left.min(n);
            let t = Instant::now();
            run(self, m)?;
            self.work.isa.book(m, t.elapsed().as_nanos());
            n -= m;
        }
        run(self, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trial_keeps_the_fastest_block_and_ends() {
        let mut c = IsaChoice::measured();
        if c.how() == IsaHow::Only {
            return; // one version: nothing to choose
        }
        let n = c.timings().len();
        // the last candidate is fast in its second round only, the others are slow
        for k in 0..TRIAL_ROUNDS * n {
            assert_eq!(c.how(), IsaHow::Measuring);
            assert_eq!(c.current(), c.timings()[k % n].0);
            let ns = if k % n == n - 1 && k / n == 1 {
                10
            } else {
                100
            };
            c.book(TRIAL_BLOCK / 2, ns as u128 * TRIAL_BLOCK as u128 / 2);
            c.book(TRIAL_BLOCK / 2, ns as u128 * TRIAL_BLOCK as u128 / 2);
        }
        assert_eq!(c.how(), IsaHow::Measured);
        assert_eq!(c.current(), *available_isas().last().unwrap());
        assert_eq!(c.timings()[n - 1].1, 10.0);
        assert_eq!(c.block_left(), None);
        assert_eq!(
            IsaChoice::trial_steps(),
            (TRIAL_ROUNDS * n) as u64 * TRIAL_BLOCK
        );
    }

    #[test]
    fn a_version_the_cpu_lacks_is_refused_by_name() {
        for isa in Isa::ALL {
            match IsaChoice::forced(isa, "isa") {
                Ok(c) => assert!(isa.available() && c.current() == isa),
                Err(e) => assert!(!isa.available() && e.to_string().contains(isa.name())),
            }
        }
    }
}
