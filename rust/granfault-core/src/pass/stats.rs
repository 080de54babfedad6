//! What a force pass counts (all order-independent: integers and a max with a fixed tie rule,
//! so the same for any thread count).

/// No pair (the overlap statistic of a pass without contacts).
pub(crate) const NO_PAIR: u32 = u32::MAX;

/// Counts gathered during the force pass (all order-independent: integers and a max).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    pub contacts_gg: u64,
    pub contacts_gb: u64,
    pub sliding: u64,
    /// Largest δ / min(d_i, d_j) and the pair where it occurs.
    pub max_overlap: f64,
    pub max_pair: u32,
}

impl StepStats {
    pub(crate) fn merge(a: StepStats, b: StepStats) -> StepStats {
        let (max_overlap, max_pair) = if b.max_overlap > a.max_overlap
            || (b.max_overlap == a.max_overlap && b.max_pair < a.max_pair)
        {
            (b.max_overlap, b.max_pair)
        } else {
            (a.max_overlap, a.max_pair)
        };
        StepStats {
            contacts_gg: a.contacts_gg + b.contacts_gg,
            contacts_gb: a.contacts_gb + b.contacts_gb,
            sliding: a.sliding + b.sliding,
            max_overlap,
            max_pair,
        }
    }
    pub(crate) fn empty() -> StepStats {
        StepStats {
            max_pair: NO_PAIR,
            ..Default::default()
        }
    }
    /// Keep the largest overlap, and among equal ones the smallest pair id (so the result does
    /// not depend on the order pairs are seen in).
    #[inline(always)]
    pub(crate) fn offer_overlap(&mut self, ov: f64, p: u32) {
        if self.max_pair == NO_PAIR
            || ov > self.max_overlap
            || (ov == self.max_overlap && p < self.max_pair)
        {
            self.max_overlap = ov;
            self.max_pair = p;
        }
    }
}
