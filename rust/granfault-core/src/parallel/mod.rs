//! Running a step's parallel sections: the spinning thread team ([`team`]), where a section
//! runs ([`Exec`]: here, or one share per thread of a team) and the disjoint pieces of the
//! state each share works on ([`split_at_offsets`]). Results are folded in job order, so no
//! result depends on the thread count or on which thread ran what.

pub mod cpu_clock;
pub(crate) mod team;

use team::Team;

/// Where the parallel sections run: here, or one share per thread of a team.
#[derive(Clone, Copy)]
pub(crate) enum Exec<'a> {
    Serial,
    Team(&'a Team<'a>),
}

impl Exec<'_> {
    /// How many threads run the jobs.
    pub(crate) fn threads(&self) -> usize {
        match self {
            Exec::Team(t) => t.threads(),
            Exec::Serial => 1,
        }
    }

    /// `f` over the jobs, its results folded into `init` by `add` in job order (so the result
    /// does not depend on which thread ran what).
    pub(crate) fn fold<J: Send, R: Send, A>(
        self,
        jobs: impl ExactSizeIterator<Item = J>,
        f: impl Fn(J) -> R + Sync,
        init: A,
        add: impl FnMut(A, R) -> A,
    ) -> A {
        match self {
            Exec::Team(t) => t.fold(jobs, f, init, add),
            Exec::Serial => jobs.map(f).fold(init, add),
        }
    }
}

/// The pieces [a, b) of `v` for ascending, non-overlapping `cuts`, as disjoint mutable slices.
pub(crate) fn split_at_offsets<T, I: Iterator<Item = (usize, usize)>>(
    v: &mut [T],
    cuts: I,
) -> Pieces<'_, T, I> {
    pieces_if(true, v, cuts)
}

/// The pieces of `v` for `cuts` when `used`, else as many empty pieces (the spring list of a
/// frictionless system, the drift buffer of a pass that does not drift, the pair forces of
/// one that does).
pub(crate) fn pieces_if<T, I: Iterator<Item = (usize, usize)>>(
    used: bool,
    v: &mut [T],
    cuts: I,
) -> Pieces<'_, T, I> {
    Pieces {
        rest: v,
        pos: 0,
        cuts,
        used,
    }
}

/// The disjoint pieces `v[a..b]` for cuts (a, b) in increasing order, one at a time (no
/// list is allocated: the step allocates nothing between list builds).
pub(crate) struct Pieces<'a, T, I> {
    rest: &'a mut [T],
    /// Index in `v` of `rest[0]`.
    pos: usize,
    cuts: I,
    used: bool,
}

impl<'a, T, I: Iterator<Item = (usize, usize)>> Iterator for Pieces<'a, T, I> {
    type Item = &'a mut [T];

    fn next(&mut self) -> Option<&'a mut [T]> {
        let (a, b) = self.cuts.next()?;
        if !self.used {
            return Some(Default::default());
        }
        let rest = std::mem::take(&mut self.rest);
        let (_, rest) = rest.split_at_mut(a - self.pos);
        let (piece, rest) = rest.split_at_mut(b - a);
        self.rest = rest;
        self.pos = b;
        Some(piece)
    }
}
