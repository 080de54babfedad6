//! The neighbour list's upkeep — rebuilds, the adaptive Verlet skin — and the force pass's
//! plan of thread ranges, re-made at each build and from the ranges' measured times. No result
//! depends on either (only touching pairs enter the sums).

use super::Engine;
use crate::neighbor::BuildInput;
use crate::pass::plan::{blocks, foreign_ends, foreign_offsets, plan};

/// Automatic skin: rebuilds closer than this many steps thicken it, farther than
/// [`SKIN_SLOW`] thin it, by [`SKIN_FACTOR`], within [`SKIN_MIN`], [`SKIN_MAX`] (units of d).
/// A choice: a build costs ~4 steps, so ~1 build per 100 steps keeps it under 5 %.
const SKIN_FAST: u64 = 50;
const SKIN_SLOW: u64 = 500;
const SKIN_FACTOR: f64 = 1.25;
const SKIN_MIN: f64 = 0.04;
const SKIN_MAX: f64 = 0.5;
/// Steps between re-plans of the force pass's shares from their measured times.
pub(super) const REPLAN_EVERY: u64 = 200;

impl Engine {
    pub(super) fn rebuild_list(&mut self) {
        self.adapt_skin();
        let inp = BuildInput {
            pos: &self.state.pos,
            radius: &self.state.radius,
            n_grains: self.state.n_grains,
            lx: self.state.config.lx,
            ly: self.state.config.ly,
            skin: self.work.skin,
            friction: self.work.friction,
        };
        let mut nl = std::mem::take(&mut self.work.nl);
        let timed = self.work.isa.measuring().then(std::time::Instant::now);
        nl.rebuild(&inp);
        if let Some(t) = timed {
            self.work.isa.list_build_took(t.elapsed().as_nanos());
        }
        self.work.nl = nl;
        self.partition();
    }

    /// Thicken the skin when the list was rebuilt after fewer than [`SKIN_FAST`] steps (a slip,
    /// a fast drive: rebuilds would dominate), thin it after more than [`SKIN_SLOW`] (a
    /// sticking fault: fewer candidate pairs), within [[`SKIN_MIN`], [`SKIN_MAX`]] and what the
    /// box allows. It starts from `config.skin`; no result depends on it (only touching pairs
    /// enter the sums), so it lives in the workspace and is not saved.
    fn adapt_skin(&mut self) {
        let w = &mut self.work;
        let s = &self.state;
        let since = s.step.saturating_sub(w.last_build_step);
        w.last_build_step = s.step;
        if w.nl.builds == 0 {
            return;
        }
        let rmax = s.radius.iter().cloned().fold(0.0, f64::max);
        // the cell list needs l >= 2 (2 R_max + skin) along x and y (validate_config)
        let box_max = 0.5 * s.config.lx.min(s.config.ly) - 2.0 * rmax;
        let hi = SKIN_MAX.min(0.99 * box_max).max(w.skin);
        if since < SKIN_FAST {
            w.skin = (w.skin * SKIN_FACTOR).min(hi);
        } else if since > SKIN_SLOW {
            w.skin = (w.skin / SKIN_FACTOR).max(SKIN_MIN.min(w.skin));
        }
    }

    /// Row ranges of the force pass, one per thread (results do not depend on them).
    pub(super) fn partition(&mut self) {
        let ng = self.state.n_grains;
        let nl = &self.work.nl;
        // learn each row's relative cost from the times of the ranges: the rows of a range that
        // took longer than the mean get dearer. Damped (the square root of the ratio per plan),
        // so that the split settles instead of swinging: a range's cost per pair is not uniform.
        let f = &mut self.work.forces;
        f.row_cost.resize(ng, 1.0);
        if f.ranges.len() > 1
            && f.range_seconds.len() == f.ranges.len()
            && f.range_seconds.iter().all(|&t| t > 0.0)
        {
            let mean = f.range_seconds.iter().sum::<f64>() / f.range_seconds.len() as f64;
            for (&(a, b), &t) in f.ranges.iter().zip(&f.range_seconds) {
                let step = (t / mean).sqrt();
                for c in &mut f.row_cost[a.min(ng)..b.min(ng)] {
                    *c = (*c * step).clamp(1.0 / 16.0, 16.0);
                }
            }
        }
        let (ranges, cuts, shares) = plan(&nl.start, &nl.nbr, ng, self.work.threads, &f.row_cost);
        f.foreign_at = foreign_offsets(&cuts);
        f.blocks = ranges.iter().map(|&r| blocks(&nl.start, r)).collect();
        f.foreign_to = foreign_ends(&nl.nbr, &cuts, &ranges);
        (f.ranges, f.cuts, f.foreign_rows) = (ranges, cuts, shares);
        f.range_seconds.clear();
        self.work.steps_since_plan = 0;
        self.work.plans += 1;
    }
}
