//! The team's fallback to one thread: a team on a machine with more runnable threads than
//! cores waits a time slice whenever one of its threads is not running; it watches its
//! sections and continues on the calling thread for a while when it loses too much (see
//! [`Engine::steps`]). No result depends on it.

use super::Engine;
use crate::parallel::team::Team;
use crate::parallel::Exec;

/// Steps over which a team's lateness is judged, and the share of its sections' time lost
/// waiting for threads that were not running above which it falls back (see [`Engine::steps`]).
pub(super) const PROBE_STEPS: u64 = 100;
const LATE_FRACTION: f64 = 1.0 / 3.0;
/// Steps run on one thread after a team was found late: at first, and at most.
pub(super) const BACKOFF_MIN: u64 = 1_000;
const BACKOFF_MAX: u64 = 64_000;

impl Engine {
    /// Add what the team lost since the last look to the probe window.
    pub(super) fn add_lost(&mut self, team: &Team) {
        let (section, late) = team.take_lost();
        let p = &mut self.work.probe;
        (p.1, p.2) = (p.1 + section, p.2 + late);
    }

    /// The team's lateness over the last [`PROBE_STEPS`] team steps decides whether the steps
    /// go on with it or on the calling thread alone (see [`Engine::steps`]).
    pub(super) fn watch_team<'a>(&mut self, exec: Exec<'a>) -> Exec<'a> {
        let Exec::Team(team) = exec else { return exec };
        self.add_lost(team);
        let w = &mut self.work;
        let (_, section, late) = std::mem::take(&mut w.probe);
        // a team that scales 1.5× on a quiet machine breaks even with one thread when it loses
        // a third of its time; two windows in a row, so that one hiccup of the host does not
        // count
        if late as f64 <= LATE_FRACTION * section as f64 {
            (w.late_windows, w.backoff) = (0, BACKOFF_MIN);
            return exec;
        }
        w.late_windows += 1;
        if w.late_windows < 2 {
            return exec;
        }
        w.late_windows = 0;
        w.serial_until = self.state.step + w.backoff;
        w.backoff = (2 * w.backoff).min(BACKOFF_MAX);
        w.fallbacks += 1;
        Exec::Serial
    }
}
