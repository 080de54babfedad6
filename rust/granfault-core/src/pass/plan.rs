//! Planning the force pass: the grain rows cut into one range per thread of about equal cost,
//! each row's cuts (local | foreign | body pairs), the rows of the foreign shares, and the
//! blocks each range walks. Fixed between list builds and re-plans; no result depends on it.

use super::Plan;
use crate::contact::lanes::CAP;

/// Cut rows 0..n into at most `parts` contiguous ranges of about equal weight, given the
/// prefix sums of the row weights (`prefix[i]` = weight of rows before i, length n + 1).
fn split_rows(prefix: &[u64], parts: usize) -> Vec<(usize, usize)> {
    let n = prefix.len() - 1;
    let total = prefix[n];
    let mut out = Vec::with_capacity(parts);
    let mut a = 0;
    for k in 1..=parts {
        let b = if k == parts {
            n
        } else {
            let target = total * k as u64 / parts as u64;
            prefix.partition_point(|&s| s < target).clamp(a, n)
        };
        if b > a {
            out.push((a, b));
            a = b;
        }
    }
    out
}

/// Pairs of row `i` its range evaluates itself in step 2 (all but the foreign ones).
pub(crate) fn own_pairs(start: &[u32], cuts: &[(u32, u32)], i: usize) -> u64 {
    (start[i + 1] - start[i] - (cuts[i].1 - cuts[i].0)) as u64
}

/// The work split of the pass for `parts` threads: (row ranges, row cuts, rows of the step-1
/// shares). Ranges balance the pairs each range evaluates itself (all but its foreign ones,
/// which step 1 spreads evenly over the threads), each weighted by its row's relative cost
/// (`row_cost`, per grain; empty: all 1).
pub(crate) fn plan(
    start: &[u32],
    nbr: &[u32],
    n_grains: usize,
    parts: usize,
    row_cost: &[f64],
) -> Plan {
    if n_grains == 0 {
        return (Vec::new(), Vec::new(), Vec::new());
    }
    let prefix = |w: &dyn Fn(usize) -> u64| -> Vec<u64> {
        let mut p = Vec::with_capacity(n_grains + 1);
        p.push(0);
        for i in 0..n_grains {
            p.push(p[i] + w(i));
        }
        p
    };
    let pairs = |i: usize| (start[i + 1] - start[i]) as u64;
    let first = split_rows(&prefix(&pairs), parts);
    let cuts0 = row_cuts(start, nbr, n_grains, &first);
    let factor = |i: usize| {
        row_cost
            .get(i)
            .map_or(1024, |c| (1024.0 * c).round() as u64)
    };
    let own = |i: usize| own_pairs(start, &cuts0, i) * factor(i);
    let ranges = split_rows(&prefix(&own), parts);
    let cuts = row_cuts(start, nbr, n_grains, &ranges);
    let foreign = |i: usize| (cuts[i].1 - cuts[i].0) as u64;
    if ranges.len() < 2 {
        return (ranges, cuts, Vec::new());
    }
    // the shares leave out the rows before the first foreign pair and after the last (only rows
    // near a cut have any: walking the others cost as much as the foreign pairs themselves)
    let lo = (0..n_grains).find(|&i| foreign(i) > 0).unwrap_or(n_grains);
    let hi = (lo..n_grains)
        .rfind(|&i| foreign(i) > 0)
        .map_or(lo, |i| i + 1);
    let shares = split_rows(&prefix(&foreign), parts)
        .into_iter()
        .map(|(a, b)| (a.max(lo), b.min(hi)))
        .filter(|(a, b)| a < b)
        .collect();
    (ranges, cuts, shares)
}

/// Row cuts (first foreign pair, first body pair) for `ranges`; see [`ForceBuffers::cuts`].
fn row_cuts(
    start: &[u32],
    nbr: &[u32],
    n_grains: usize,
    ranges: &[(usize, usize)],
) -> Vec<(u32, u32)> {
    let cut =
        |a: usize, b: usize, limit: usize| a + nbr[a..b].partition_point(|&j| (j as usize) < limit);
    let mut cuts = Vec::with_capacity(n_grains);
    for &(a, b) in ranges {
        for i in a..b {
            let (lo, hi) = (start[i] as usize, start[i + 1] as usize);
            cuts.push((cut(lo, hi, b) as u32, cut(lo, hi, n_grains) as u32));
        }
    }
    cuts
}

/// [`ForceBuffers::foreign_at`] for row `cuts`: the prefix sums of the rows' foreign pairs.
pub(crate) fn foreign_offsets(cuts: &[(u32, u32)]) -> Vec<u32> {
    let mut at = Vec::with_capacity(cuts.len() + 1);
    at.push(0);
    for (k, &(q1, q2)) in cuts.iter().enumerate() {
        at.push(at[k] + (q2 - q1));
    }
    at
}

/// Per range of `ranges`, one past its last sphere that is the second member of a foreign pair
/// (whose first member lies in an earlier range; `a` if none): only the spheres before it start
/// their sums with foreign contributions. Pairs of row i from `cuts[i].0` to `cuts[i].1` are
/// the foreign ones.
pub(crate) fn foreign_ends(
    nbr: &[u32],
    cuts: &[(u32, u32)],
    ranges: &[(usize, usize)],
) -> Vec<usize> {
    let mut end: Vec<usize> = ranges.iter().map(|r| r.0).collect();
    for &(q1, q2) in cuts {
        for &j in &nbr[q1 as usize..q2 as usize] {
            let k = ranges.partition_point(|r| r.1 <= j as usize);
            end[k] = end[k].max(j as usize + 1);
        }
    }
    end
}

/// The rows where the blocks of range `a..b` start: whole rows while their listed pairs (all
/// kinds) add up to at most [`CAP`]; a row with more is a block of its own (evaluated pair by
/// pair). Fixed between list builds, so planned with the ranges, not found every step.
pub(crate) fn blocks(start: &[u32], (a, b): (usize, usize)) -> Vec<u32> {
    let mut out = Vec::new();
    let mut r = a;
    while r < b {
        out.push(r as u32);
        let mut next = r;
        while next < b && (start[next + 1] - start[r]) as usize <= CAP {
            next += 1;
        }
        r = next.max(r + 1);
    }
    out
}
