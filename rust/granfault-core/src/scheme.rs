//! The integration schemes a system can use (one per system, [`crate::state::Config::scheme`]).
//!
//! Both are velocity Verlet (half kick, drift, forces at the new positions with the dashpots
//! at the half-step velocity, half kick): they differ only in the normal force of the linear
//! law in the first and the last step of a contact.
//!
//! - [`Scheme::Verlet`]: the force at the step's positions, as LAMMPS. The kick of step n
//!   stands for the force over [t_n − dt/2, t_n + dt/2]; a contact that begins or ends inside
//!   that window gets the whole window's force (or none of it), so the dashpot, which jumps
//!   at the onset from 0 to m_eff γ_n v_n, gives an impulse error of order γ_n v_n dt that
//!   depends on where in the step the contact began: the spread of the restitution over
//!   onset phases, first order in dt.
//! - [`Scheme::Onset`]: in the first and last step of a contact (of the Hooke–Silbert law) the
//!   kick carries the impulse of the spring and dashpot from the contact's onset, and to its
//!   end, with the overlap linear in time over the step: see
//!   [`crate::contact::hooke::onset_normal`]. Every other step of a contact is Verlet's, bit
//!   for bit, so the time-step limits (set by the contact's oscillation while it lasts) are
//!   Verlet's. Cost: a few more operations per touching pair.

/// An integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scheme {
    /// Velocity Verlet, the dashpot at the half-step velocity (LAMMPS). The default.
    #[default]
    Verlet,
    /// Velocity Verlet with the onset and the end of each contact integrated over the step.
    Onset,
}

impl Scheme {
    /// Every scheme, in tag order.
    pub const ALL: [Scheme; 2] = [Scheme::Verlet, Scheme::Onset];

    /// Its name in the bindings, the command line and messages.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Verlet => "verlet",
            Scheme::Onset => "onset",
        }
    }

    /// The scheme called `name` (None: no such scheme).
    pub fn from_name(name: &str) -> Option<Scheme> {
        Scheme::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Its tag in snapshots (format 3 on; older formats imply Verlet).
    pub fn tag(self) -> u8 {
        match self {
            Scheme::Verlet => 0,
            Scheme::Onset => 1,
        }
    }

    /// The scheme of a snapshot tag (None: a tag this granfault does not know).
    pub fn from_tag(tag: u8) -> Option<Scheme> {
        Scheme::ALL.into_iter().find(|s| s.tag() == tag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_tags_round_trip() {
        for s in Scheme::ALL {
            assert_eq!(Scheme::from_name(s.name()), Some(s));
            assert_eq!(Scheme::from_tag(s.tag()), Some(s));
        }
        assert_eq!(Scheme::from_name("rk4"), None);
        assert_eq!(Scheme::from_tag(7), None);
    }
}
