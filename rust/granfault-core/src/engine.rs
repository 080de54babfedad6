//! The engine: a [`State`] plus its workspace, advanced by velocity Verlet.
//!
//! One step (the loop LAMMPS's `fix nve/sphere` + `pair gran/hooke/history` perform):
//!
//! ```text
//! v  += dt/2 · F/m ;  ω += dt/2 · τ/I          (grains, free body dofs)
//! x  += dt · v     ;  wrap x, y into the box    (prescribed dofs: q = q(t + dt))
//! t  += dt
//! rebuild the Verlet list if a sphere moved more than skin/2
//! F, τ = contact forces (half-step velocities in the dashpots, as LAMMPS) + gravity + laws
//! v  += dt/2 · F/m ;  ω += dt/2 · τ/I
//! guard: finite values, overlaps below the limit, grains inside [z_min, z_max]
//! ```
//!
//! Physics switches are decided once per system: the kernel is monomorphised over
//! `FRICTION` (tangential history exists at all), `ROTATION` (grains spin) and `ENERGY` (the
//! energy books). The force pass (with the final kick fused in) is in [`crate::forces`]; with
//! more than one thread, `steps` runs the drift and the force pass on a spinning team
//! ([`crate::team`]), one share per thread. No result depends on the thread count, on the
//! shares, or on the Verlet skin (which adapts itself, see `adapt_skin`).

use crate::body::{Dof, ForceLaw, Pulse};
use crate::contact::ContactConsts;
use crate::drift::{DriftConsts, DriftJob};
use crate::place::PlaceJob;
use crate::forces::{force_pass, plan, split_at_offsets, Bad, Exec, ForceBuffers, PairConsts, PassInput, UniformMasses, NO_BAD};
use crate::team::with_team;
use crate::error::{Error, Instability, Result};
use crate::math::{min_image, rotate_z, Vec3};
use crate::neighbor::{BuildInput, NeighborList};
use crate::record::{Quantity, Recorder};
use crate::state::{ContactRecord, State};
use crate::validate::validate_state;

const NO_PAIR: u32 = u32::MAX;
/// Automatic skin: rebuilds closer than this many steps thicken it, farther than
/// [`SKIN_SLOW`] thin it, by [`SKIN_FACTOR`], within [`SKIN_MIN`], [`SKIN_MAX`] (units of d).
/// A choice: a build costs ~4 steps, so ~1 build per 100 steps keeps it under 5 %.
const SKIN_FAST: u64 = 50;
const SKIN_SLOW: u64 = 500;
const SKIN_FACTOR: f64 = 1.25;
const SKIN_MIN: f64 = 0.04;
const SKIN_MAX: f64 = 0.5;
/// Steps between re-plans of the force pass's shares from their measured times.
const REPLAN_EVERY: u64 = 200;

/// Steps over which a team's lateness is judged, and the share of its sections' time lost
/// waiting for threads that were not running above which it falls back (see [`Engine::steps`]).
const PROBE_STEPS: u64 = 100;
const LATE_FRACTION: f64 = 1.0 / 3.0;
/// Steps run on one thread after a team was found late: at first, and at most.
const BACKOFF_MIN: u64 = 1_000;
const BACKOFF_MAX: u64 = 64_000;

/// A body's coordinates and forces at the start of a step (energy books).
#[derive(Clone)]
struct BodyBooks {
    pos: Vec3,
    angle: f64,
    ext: Vec3,
    ext_tz: f64,
    fc: Vec3,
    tc: f64,
}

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
        if self.max_pair == NO_PAIR || ov > self.max_overlap || (ov == self.max_overlap && p < self.max_pair) {
            self.max_overlap = ov;
            self.max_pair = p;
        }
    }
}

/// Scratch and derived data: rebuilt from the state, never saved.
#[derive(Clone)]
struct Work {
    nl: NeighborList,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    /// 1/m for the contact's effective mass: grains 1/m, movable bodies 1/M, immobile bodies 0.
    inv_mass_contact: Vec<f64>,
    /// 1/(2 R) per sphere.
    inv_diam: Vec<f64>,
    /// Current Verlet skin (starts at `config.skin`, see `Engine::adapt_skin`) and the step of
    /// the last list build.
    skin: f64,
    last_build_step: u64,
    /// Steps since the shares of the force pass were last planned.
    steps_since_plan: u64,
    gg: ContactConsts,
    gb: ContactConsts,
    friction: bool,
    rotation: bool,
    forces: ForceBuffers,
    /// When all grains have one mass: (m_eff, dashpot) of grain–grain pairs, and of a grain with
    /// each body sphere (index j − n_grains). Saves a division and a square root per pair.
    uniform: Option<UniformMasses>,
    /// R when every sphere, grain or body sphere, has radius R (radii never change).
    uniform_radius: Option<f64>,
    stats: StepStats,
    /// First grain found non-finite (kind 0) or out of bounds (kind 1) by the final kick.
    bad_grain: Bad,
    /// Threads of `steps` (a spinning team; results do not depend on it).
    threads: usize,
    /// The pieces (body, first sphere, end) that the placement shares out (scratch).
    pieces: Vec<(usize, usize, usize)>,
    /// Positions and forces of the bodies before a step, for the work they exchange (scratch).
    books_before: Vec<BodyBooks>,
    /// Plans of the force pass's ranges so far (list builds, thread changes, re-plans).
    plans: u64,
    /// Steps run on the calling thread alone until this step, the next such stretch, and how
    /// often the team fell back to it (see `Engine::steps`).
    serial_until: u64,
    backoff: u64,
    fallbacks: u64,
    /// Consecutive probe windows in which the team lost too much time.
    late_windows: u32,
    /// The current probe window: team steps, the sections' wall time and the part of it lost
    /// waiting for threads that were not running (ns).
    probe: (u64, u64, u64),
}

pub struct Engine {
    state: State,
    work: Work,
    recorder: Option<Recorder>,
    /// A recent exact copy of the state to replay from when a step fails (at most
    /// [`CHECKPOINT_EVERY`] steps old; dropped whenever the state is changed from outside).
    checkpoint: Option<State>,
}

/// Steps between checkpoints: the replay after a failure costs at most this many steps, a
/// checkpoint costs about one (so short `steps` calls in a loop do not pay one each).
const CHECKPOINT_EVERY: u64 = 1000;

/// Largest thread count accepted (a sanity bound: a team spins one OS thread per count).
const MAX_THREADS: usize = 256;

fn check_threads(threads: usize) -> Result<usize> {
    if threads > MAX_THREADS {
        return Err(crate::error::invalid("threads", format!("{threads} is more than {MAX_THREADS}; use at most the cores you have")));
    }
    Ok(threads.max(1))
}

impl Clone for Engine {
    /// An exact copy: the state and the workspace copied as they are (a memory copy, about one
    /// step's cost). It continues bit for bit like the original, and like a snapshot restored
    /// into a fresh workspace (the determinism tests check all three). The recorder's settings
    /// are copied, its samples are not.
    fn clone(&self) -> Engine {
        Engine {
            state: self.state.clone(),
            work: self.work.clone(),
            recorder: self.recorder.as_ref().map(Recorder::settings),
            checkpoint: None,
        }
    }
}

impl Engine {
    /// Build an engine from a state (validated). Forces are evaluated if the state has none.
    pub fn new(state: State, threads: usize) -> Result<Engine> {
        validate_state(&state)?;
        let threads = check_threads(threads)?;
        Ok(Engine::from_valid_state(state, threads))
    }

    fn from_valid_state(mut state: State, threads: usize) -> Engine {
        let n = state.n_spheres();
        let cfg = &state.config;
        let friction = cfg.grain_grain.frictional() || cfg.grain_body.frictional();
        let rotation = friction && cfg.rotation;
        let mut inv_mass = vec![0.0; n];
        let mut inv_inertia = vec![0.0; n];
        let mut inv_mass_contact = vec![0.0; n];
        for i in 0..state.n_grains {
            inv_mass[i] = 1.0 / state.mass[i];
            inv_inertia[i] = 1.0 / state.inertia(i);
            inv_mass_contact[i] = inv_mass[i];
        }
        for b in &state.bodies {
            inv_mass_contact[b.first..b.first + b.count()].fill(b.inv_contact_mass());
        }
        let contacts = std::mem::take(&mut state.contacts);
        let work = Work {
            nl: NeighborList::default(),
            inv_mass,
            inv_inertia,
            inv_mass_contact,
            inv_diam: state.radius.iter().map(|r| 0.5 / r).collect(),
            skin: cfg.skin,
            last_build_step: state.step,
            steps_since_plan: 0,
            gg: ContactConsts::from(&cfg.grain_grain),
            gb: ContactConsts::from(&cfg.grain_body),
            friction,
            rotation,
            forces: ForceBuffers::default(),
            uniform: None,
            uniform_radius: state.radius.first().copied().filter(|&r| state.radius.iter().all(|&x| x.to_bits() == r.to_bits())),
            stats: StepStats::empty(),
            bad_grain: NO_BAD,
            threads,
            pieces: Vec::new(),
            books_before: Vec::new(),
            plans: 0,
            serial_until: 0,
            backoff: BACKOFF_MIN,
            fallbacks: 0,
            late_windows: 0,
            probe: (0, 0, 0),
        };
        let mut e = Engine {
            state,
            work,
            recorder: None,
            checkpoint: None,
        };
        e.work.uniform = e.uniform_tables();
        e.place_body_spheres(Exec::Serial);
        e.rebuild_list();
        if e.work.friction {
            for c in &contacts {
                if let Some(p) = e.work.nl.find(c.i as usize, c.j) {
                    e.work.nl.xi[p] = c.xi;
                }
            }
        }
        // One evaluation fills the pair buffers and counts; like LAMMPS's setup it never advances
        // the tangential history. A fresh state keeps the forces it gets; a restored state keeps
        // the forces it was saved with (they hold half-step dashpot terms that cannot be recomputed).
        let keep = e.state.forces_valid.then(|| {
            (
                e.state.force.clone(),
                e.state.torque.clone(),
                e.state
                    .bodies
                    .iter()
                    .map(|b| (b.contact_force, b.contact_torque_z))
                    .collect::<Vec<_>>(),
            )
        });
        let xi = e.work.nl.xi.clone();
        e.compute_forces();
        e.work.nl.xi = xi;
        if let Some((f, t, bodies)) = keep {
            e.state.force = f;
            e.state.torque = t;
            for (b, (fc, tc)) in e.state.bodies.iter_mut().zip(bodies) {
                b.contact_force = fc;
                b.contact_torque_z = tc;
            }
        }
        e.state.forces_valid = true;
        if e.state.config.track_energy && e.state.energy_start.is_nan() {
            e.state.energy_start = e.mechanical_energy();
        }
        e
    }

    /// (m_eff, dashpot) tables when every grain has the same mass (same expressions as the
    /// general path, so the bits do not depend on which path is taken).
    fn uniform_tables(&self) -> Option<UniformMasses> {
        let s = &self.state;
        let w = &self.work;
        let ng = s.n_grains;
        let m0 = *s.mass.first()?;
        if ng == 0 || s.mass[..ng].iter().any(|m| m.to_bits() != m0.to_bits()) {
            return None;
        }
        let inv = w.inv_mass[0];
        let pair = |c: &ContactConsts, inv_j: f64| {
            let meff = 1.0 / (inv + inv_j);
            (meff, c.damp * (c.kn * meff).sqrt())
        };
        let gg = pair(&w.gg, inv);
        let gb = w.inv_mass_contact[ng..]
            .iter()
            .map(|&ij| pair(&w.gb, ij))
            .collect();
        Some((gg, gb))
    }

    // ----- accessors -------------------------------------------------------------------

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Set the velocity of body `b` (its free degrees of freedom; e.g. to quench a preparation).
    pub fn set_body_velocity(&mut self, b: usize, vel: Vec3) -> Result<()> {
        self.checkpoint = None;
        let n = self.state.bodies.len();
        let body = self.state.bodies.get_mut(b).ok_or_else(|| crate::error::invalid("body", format!("no body {b} ({n} bodies)")))?;
        if !vel.is_finite() {
            return Err(crate::error::invalid("vel", "must be finite"));
        }
        for k in 0..3 {
            if body.dofs[k].is_free() {
                body.vel[k] = vel[k];
            }
        }
        Ok(())
    }

    /// Replace the law of one degree of freedom of body `b` (axis 0–2: x, y, z; 3: rotation),
    /// from the current time on. Checked like a new system (vibration resolution ...); the
    /// contact masses follow (a body that becomes free contributes its mass to m_eff).
    pub fn set_body_law(&mut self, b: usize, axis: usize, law: Dof) -> Result<()> {
        self.body_law(b, axis)?;
        self.checkpoint = None;
        // try the law in place (a replica's branch sets laws: no copy of the state), and put
        // the old one back if the system is not valid with it
        fn slot(s: &mut State, b: usize, axis: usize) -> &mut Dof {
            let body = &mut s.bodies[b];
            if axis < 3 {
                &mut body.dofs[axis]
            } else {
                &mut body.rot
            }
        }
        let was_movable = self.state.bodies[b].movable();
        let old = std::mem::replace(slot(&mut self.state, b, axis), law);
        // the rest of the system depends on a body's laws only through whether it moves (its
        // contacts' effective mass, so the time step's check: the whole system is checked again
        // then) and through the time step resolving its vibrations
        let moves = self.state.bodies[b].movable();
        let (s, body) = (&self.state, &self.state.bodies[b]);
        let valid = body.validate(b).and_then(|()| {
            if moves != was_movable {
                crate::validate::validate_config(&s.config, s)
            } else {
                crate::validate::validate_body_motion(&s.config, b, body)
            }
        });
        if let Err(e) = valid {
            *slot(&mut self.state, b, axis) = old;
            return Err(e);
        }
        if moves != was_movable {
            let body = &self.state.bodies[b];
            self.work.inv_mass_contact[body.first..body.first + body.count()].fill(body.inv_contact_mass());
            self.work.uniform = self.uniform_tables();
        }
        Ok(())
    }

    /// The law of one degree of freedom (`axis` 0–2 for x, y, z, 3 for the rotation).
    fn body_law(&self, b: usize, axis: usize) -> Result<&Dof> {
        let body = self.state.bodies.get(b).filter(|_| axis <= 3).ok_or_else(|| {
            crate::error::invalid("body", format!("no body {b} or axis {axis}"))
        })?;
        Ok(if axis < 3 { &body.dofs[axis] } else { &body.rot })
    }

    /// Change the drive velocity (length/time) of the spring on a free degree of freedom from
    /// now on; the spring's far end continues from where it is now. What a replica's branch
    /// does to stop the drive, without a round trip of the law through Python.
    pub fn set_spring_velocity(&mut self, b: usize, axis: usize, velocity: f64) -> Result<()> {
        let t = self.state.time;
        let mut law = self.body_law(b, axis)?.clone();
        let spring = match &mut law {
            Dof::Free(ForceLaw { spring: Some(s), .. }) => s,
            _ => {
                return Err(crate::error::invalid(
                    "velocity",
                    format!("body {b} axis {axis} has no drive spring: its law is not free with a spring"),
                ))
            }
        };
        spring.anchor = spring.anchor_at(t);
        spring.t_ref = t;
        spring.velocity = velocity;
        self.set_body_law(b, axis, law)
    }

    /// Add a force pulse to a free degree of freedom (the perturbation protocols' pulses).
    pub fn add_pulse(&mut self, b: usize, axis: usize, pulse: Pulse) -> Result<()> {
        let mut law = self.body_law(b, axis)?.clone();
        match &mut law {
            Dof::Free(f) => f.pulses.push(pulse),
            _ => {
                return Err(crate::error::invalid(
                    "pulse",
                    format!("body {b} axis {axis} is not free: a force pulse needs a free degree of freedom"),
                ))
            }
        }
        self.set_body_law(b, axis, law)
    }

    pub fn threads(&self) -> usize {
        self.work.threads
    }

    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        let threads = check_threads(threads)?;
        self.work.threads = threads;
        self.partition();
        Ok(())
    }

    pub fn stats(&self) -> StepStats {
        self.work.stats
    }

    /// The Verlet skin in use now (adapted at each list build, see `adapt_skin`).
    pub fn skin(&self) -> f64 {
        self.work.skin
    }

    pub fn neighbor_builds(&self) -> u64 {
        self.work.nl.builds
    }

    /// How often the force pass's thread ranges were planned: at every list build and thread
    /// change, and every 200 steps with more than one thread (from their measured times). A
    /// step between plans allocates nothing.
    pub fn plans(&self) -> u64 {
        self.work.plans
    }

    /// How often a team of threads found itself waiting for threads that were not running (a
    /// machine busy with other jobs) and continued on one thread (see [`Engine::steps`]).
    pub fn team_fallbacks(&self) -> u64 {
        self.work.fallbacks
    }

    pub fn n_pairs(&self) -> usize {
        self.work.nl.n_pairs()
    }

    pub fn has_history(&self) -> bool {
        self.work.friction
    }

    /// Bytes of tangential history currently allocated (0 for a frictionless system).
    pub fn history_bytes(&self) -> usize {
        self.work.nl.xi.capacity() * std::mem::size_of::<Vec3>()
    }

    /// Overwrite grain velocities and optionally spins (quench, thermalise).
    pub fn set_grain_velocities(&mut self, v: &[Vec3], omega: Option<&[Vec3]>) {
        self.checkpoint = None;
        let ng = self.state.n_grains;
        self.state.vel[..ng].copy_from_slice(&v[..ng]);
        if let Some(w) = omega {
            self.state.omega[..ng].copy_from_slice(&w[..ng]);
        }
    }

    /// Steps needed to reach absolute time `until` (whole steps, first t >= until).
    pub fn steps_until(&self, until: f64) -> u64 {
        ((until - self.state.time) / self.state.config.dt - 1e-6)
            .ceil()
            .max(0.0) as u64
    }

    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        self.checkpoint = None;
        let mut s = self.state.config.clone();
        s.dt = dt;
        crate::validate::validate_config(&s, &self.state)?;
        self.state.config.dt = dt;
        Ok(())
    }

    pub fn set_recorder(&mut self, rec: Option<Recorder>) {
        self.recorder = rec;
    }

    pub fn recorder(&self) -> Option<&Recorder> {
        self.recorder.as_ref()
    }

    pub fn recorder_mut(&mut self) -> Option<&mut Recorder> {
        self.recorder.as_mut()
    }

    /// The full state including the tangential history (sorted by (i, j)).
    pub fn export_state(&self) -> State {
        let mut s = self.state.clone();
        s.contacts = self.contact_records();
        s
    }

    /// Contacts with non-zero history (bitwise: −0.0 counts as non-zero so restores are exact).
    pub fn contact_records(&self) -> Vec<ContactRecord> {
        let nl = &self.work.nl;
        if !self.work.friction {
            return Vec::new();
        }
        nl.xi
            .iter()
            .enumerate()
            .filter(|(_, x)| x.to_array().iter().any(|c| c.to_bits() != 0))
            .map(|(p, x)| ContactRecord {
                i: nl.first[p],
                j: nl.nbr[p],
                xi: *x,
            })
            .collect()
    }

    /// Touching pairs: (i, j, overlap δ, force on i) of the last force evaluation. After a
    /// restore the forces of this list are re-evaluated with the restored (synchronised)
    /// velocities; the dynamics uses the saved forces and is unaffected.
    pub fn contacts(&self) -> Vec<(u32, u32, f64, Vec3)> {
        let nl = &self.work.nl;
        let s = &self.state;
        (0..nl.n_pairs())
            .filter_map(|p| {
                let (i, j) = (nl.first[p] as usize, nl.nbr[p] as usize);
                let d = self.separation(i, j);
                let rs = s.radius[i] + s.radius[j];
                // the force pass's own test: touching when |d|² < (R_i + R_j)²
                (d.length_squared() < rs * rs)
                    .then(|| (i as u32, j as u32, rs - d.length(), self.work.forces.pair_force[p]))
            })
            .collect()
    }

    // ----- stepping --------------------------------------------------------------------

    /// Advance `n` steps. On instability the engine is left at the last good step (it replays
    /// from the last checkpoint, which is exact) and the error says where and why.
    ///
    /// With more than one thread the steps run on a team of spinning threads. When the machine
    /// has more runnable threads than cores (other jobs), a team waits a time slice whenever
    /// one of its threads is not running, and runs slower than one thread. So the team watches
    /// its sections: when, in two windows of [`PROBE_STEPS`] steps in a row, more than a third
    /// of their time was spent waiting for a thread beyond what its share took, the steps
    /// continue on the calling thread alone, for
    /// [`BACKOFF_MIN`] steps at first and twice as long after each new fallback (at most
    /// [`BACKOFF_MAX`]), then the team is tried again. The results do not depend on it.
    pub fn steps(&mut self, n: u64) -> Result<()> {
        if self.work.threads == 1 {
            return self.run_steps(n, Exec::Serial);
        }
        // the rest of a fallback on this thread, then the team
        let alone = self.work.serial_until.saturating_sub(self.state.step).min(n);
        self.run_steps(alone, Exec::Serial)?;
        if alone == n {
            return Ok(());
        }
        with_team(self.work.threads, |team| self.run_steps(n - alone, Exec::Team(team)))
    }

    /// Like [`Engine::steps`] but on the calling thread alone, whatever `threads` says (used
    /// to run many replicas side by side; results do not depend on it).
    pub fn steps_serial(&mut self, n: u64) -> Result<()> {
        self.run_steps(n, Exec::Serial)
    }

    fn run_steps(&mut self, n: u64, mut exec: Exec) -> Result<()> {
        // Some(d²): the grains of this step were kicked and drifted by the last force pass
        let mut drifted = None;
        for k in 0..n {
            if self.work.probe.0 >= PROBE_STEPS {
                exec = self.watch_team(exec);
            }
            if self.checkpoint_due(self.state.step) {
                self.checkpoint = Some(self.export_state());
            }
            let before = self.state.step;
            // the next step's drift goes into this pass unless the state between them is read
            // (by a recorder sample, a checkpoint, or the caller after the last step)
            let after = before + 1;
            let sampled = self.recorder.as_ref().is_some_and(|r| after.is_multiple_of(r.interval));
            let fuse = k + 1 < n && !sampled && !self.checkpoint_due(after);
            match self.step_once(exec, drifted, fuse) {
                Ok(d2) => drifted = d2,
                Err(e) => {
                    let cp = self.checkpoint.take().expect("a checkpoint precedes every step");
                    let good = before - cp.step;
                    return Err(self.recover(cp, good, e));
                }
            }
            self.sample();
            if matches!(exec, Exec::Team(_)) {
                self.work.probe.0 += 1;
            }
        }
        // a probe window may span calls (a caller that steps in short chunks)
        if let Exec::Team(team) = exec {
            self.add_lost(team);
        }
        Ok(())
    }

    /// Add what the team lost since the last look to the probe window.
    fn add_lost(&mut self, team: &crate::team::Team) {
        let (section, late) = team.take_lost();
        let p = &mut self.work.probe;
        (p.1, p.2) = (p.1 + section, p.2 + late);
    }

    /// The team's lateness over the last [`PROBE_STEPS`] team steps decides whether the steps
    /// go on with it or on the calling thread alone (see [`Engine::steps`]).
    fn watch_team<'a>(&mut self, exec: Exec<'a>) -> Exec<'a> {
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

    /// Whether a checkpoint is taken before step `step` (none yet, or the last one is
    /// [`CHECKPOINT_EVERY`] steps old).
    fn checkpoint_due(&self, step: u64) -> bool {
        self.checkpoint.as_ref().is_none_or(|c| step - c.step >= CHECKPOINT_EVERY)
    }

    /// Restore the checkpoint and replay the `good` steps that succeeded since it (without
    /// sampling: their samples are in the recorder already).
    fn recover(&mut self, checkpoint: State, good: u64, err: Error) -> Error {
        let rec = self.recorder.take();
        let fresh = Engine::from_valid_state(checkpoint, self.work.threads);
        self.state = fresh.state;
        self.work = fresh.work;
        for _ in 0..good {
            // the same steps again: deterministic, so they succeed again
            let _ = self.step_once(Exec::Serial, None, false);
        }
        self.recorder = rec;
        match err {
            Error::Unstable {
                kind,
                step,
                time,
                particle,
                detail,
                ..
            } => Error::Unstable {
                kind,
                step,
                time,
                particle,
                detail,
                restored_step: self.state.step,
            },
            other => other,
        }
    }

    /// One step. `drifted`: the last pass already gave the grains this step's first half kick
    /// and drift (with their largest squared displacement); `fuse`: this pass gives them the
    /// next step's and returns their displacement (the state is then mid-step until the next
    /// call).
    fn step_once(&mut self, exec: Exec, drifted: Option<f64>, fuse: bool) -> Result<Option<f64>> {
        match (
            self.work.friction,
            self.work.rotation,
            self.state.config.track_energy,
        ) {
            (false, _, false) => self.step_generic::<false, false, false>(exec, drifted, fuse),
            (false, _, true) => self.step_generic::<false, false, true>(exec, drifted, fuse),
            (true, false, false) => self.step_generic::<true, false, false>(exec, drifted, fuse),
            (true, false, true) => self.step_generic::<true, false, true>(exec, drifted, fuse),
            (true, true, false) => self.step_generic::<true, true, false>(exec, drifted, fuse),
            (true, true, true) => self.step_generic::<true, true, true>(exec, drifted, fuse),
        }
    }

    fn step_generic<const F: bool, const R: bool, const E: bool>(&mut self, exec: Exec, drifted: Option<f64>, fuse: bool) -> Result<Option<f64>> {
        let dt = self.state.config.dt;
        let h = 0.5 * dt;
        let ng = self.state.n_grains;
        // kick + drift + wrap of the grains, and their largest displacement since the last list
        // build, in one pass (unless the last force pass did it)
        let grain_disp2 = if let Some(d2) = drifted {
            d2
        } else {
            let s = &mut self.state;
            let w = &self.work;
            let k = DriftConsts::new(&s.config, &w.inv_mass, &w.inv_inertia, &w.nl.ref_pos, s.pos.len(), None);
            // the force pass's row ranges: each thread drifts the grains it will sum (in cache)
            let whole = [(0, ng)];
            let cuts: &[(usize, usize)] = match exec {
                Exec::Team(_) if !w.forces.ranges.is_empty() => &w.forces.ranges,
                _ => &whole,
            };
            let mut xs = split_at_offsets(&mut s.pos[..ng], cuts.iter().copied());
            let mut vs = split_at_offsets(&mut s.vel[..ng], cuts.iter().copied());
            let mut os = split_at_offsets(&mut s.omega[..ng], cuts.iter().copied());
            let mut is = split_at_offsets(&mut s.image[..], cuts.iter().copied());
            let (force, torque) = (&s.force, &s.torque);
            let jobs = cuts.iter().map(|&(a, b)| DriftJob {
                base: a,
                x: xs.next().expect("range"),
                from: None,
                f: &force[a..b],
                t: &torque[a..b],
                v: vs.next().expect("range"),
                o: os.next().expect("range"),
                img: is.next().expect("range"),
            });
            exec.fold(jobs, |job| job.run::<R>(&k).0, 0.0, f64::max)
        };
        let t_new = self.state.time + dt;
        if E {
            self.keep_body_books();
        }
        self.move_bodies_first_half(h, dt, t_new);
        self.state.time = t_new;
        self.state.step += 1;
        let body_disp2 = self.place_body_spheres(exec);

        let skin = self.work.skin;
        if grain_disp2.max(body_disp2) > 0.25 * skin * skin {
            self.rebuild_list();
        }
        let next_disp2 = self.forces_generic::<F, R, E>(Some(h), fuse, exec);
        if self.work.threads > 1 && self.work.steps_since_plan >= REPLAN_EVERY {
            self.partition();
        }
        self.kick_bodies_second_half(h, fuse);
        if E {
            self.book_body_work();
        }
        self.guard().map(|()| fuse.then_some(next_disp2))
    }

    fn move_bodies_first_half(&mut self, h: f64, dt: f64, t_new: f64) {
        let t = self.state.time;
        let g = self.state.config.gravity;
        for b in self.state.bodies.iter_mut() {
            let ext = b.external_force(t);
            for k in 0..3 {
                match &b.dofs[k] {
                    Dof::Free(_) => {
                        let ftot = b.contact_force[k] + ext[k] + b.mass * g[k];
                        b.vel[k] += h * ftot / b.mass;
                        b.pos[k] += dt * b.vel[k];
                    }
                    Dof::Prescribed(m) => {
                        b.pos[k] = m.position(t_new);
                        b.vel[k] = m.velocity(t_new);
                    }
                    Dof::Fixed => b.vel[k] = 0.0,
                }
            }
            match &b.rot {
                Dof::Free(_) => {
                    let tq = b.contact_torque_z + b.external_torque_z(t);
                    b.omega_z += h * tq / b.inertia_z;
                    b.angle += dt * b.omega_z;
                }
                Dof::Prescribed(m) => {
                    b.angle = m.position(t_new);
                    b.omega_z = m.velocity(t_new);
                }
                Dof::Fixed => b.omega_z = 0.0,
            }
        }
    }

    /// The final half kick of the free body degrees of freedom (the grains get theirs in the
    /// force pass). Their spheres' velocities follow, unless the pass was `fused` with the next
    /// step's drift: then the next step places the spheres, velocities included, before
    /// anything reads them.
    fn kick_bodies_second_half(&mut self, h: f64, fused: bool) {
        let s = &mut self.state;
        let t = s.time;
        let g = s.config.gravity;
        for b in s.bodies.iter_mut() {
            let ext = b.external_force(t);
            for k in 0..3 {
                if b.dofs[k].is_free() {
                    b.vel[k] += h * (b.contact_force[k] + ext[k] + b.mass * g[k]) / b.mass;
                }
            }
            if b.rot.is_free() {
                b.omega_z += h * (b.contact_torque_z + b.external_torque_z(t)) / b.inertia_z;
            }
        }
        // body sphere velocities follow the (now synchronised) body velocity
        if !fused {
            self.body_sphere_velocities();
        }
    }

    /// Positions, velocities and spins of body spheres from their bodies; returns the largest
    /// squared displacement of a body sphere since the last list build. Immobile bodies are
    /// placed once (at construction) and skipped afterwards; `exec` shares the spheres out.
    fn place_body_spheres(&mut self, exec: Exec) -> f64 {
        let (lx, ly) = (self.state.config.lx, self.state.config.ly);
        let s = &mut self.state;
        let refp = &self.work.nl.ref_pos;
        let fresh = refp.len() == s.pos.len();
        let bodies = &s.bodies;
        // with a team, each moving body's spheres in as many pieces as it has threads: a
        // plate's spheres are rewritten every step, and their stores cost most where another
        // core holds the lines (3–8 µs of a ~130 µs 2-thread step of the small fault, serially)
        let parts = exec.threads();
        let pieces = &mut self.work.pieces;
        pieces.clear();
        pieces.extend(
            bodies
                .iter()
                .enumerate()
                .filter(|(_, b)| !(b.immobile() && fresh))
                .flat_map(|(bi, b)| {
                    let n = b.offsets.len();
                    (0..parts).map(move |k| (bi, b.first + n * k / parts, b.first + n * (k + 1) / parts))
                })
                .filter(|p| p.2 > p.1),
        );
        let pieces = &pieces[..];
        let cuts = || pieces.iter().map(|&(_, a, b)| (a, b));
        let mut xs = split_at_offsets(&mut s.pos[..], cuts());
        let mut vs = split_at_offsets(&mut s.vel[..], cuts());
        let mut os = split_at_offsets(&mut s.omega[..], cuts());
        let jobs = pieces.iter().map(|&(bi, first, _)| PlaceJob { body: &bodies[bi], first, x: xs.next().expect("piece"), v: vs.next().expect("piece"), o: os.next().expect("piece") });
        let refp = fresh.then_some(&refp[..]);
        exec.fold(jobs, |job| job.run(lx, ly, refp), 0.0, f64::max)
    }

    /// Velocities of the spheres of moving bodies after the final kick.
    fn body_sphere_velocities(&mut self) {
        let s = &mut self.state;
        for b in &s.bodies {
            if b.immobile() {
                continue;
            }
            let w = Vec3::new(0.0, 0.0, b.omega_z);
            for (k, off) in b.offsets.iter().enumerate() {
                let arm = if b.omega_z == 0.0 {
                    Vec3::ZERO
                } else {
                    rotate_z(*off, b.angle)
                };
                s.vel[b.first + k] = b.vel + w.cross(arm);
            }
        }
    }

    fn rebuild_list(&mut self) {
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
        nl.rebuild(&inp);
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
    fn partition(&mut self) {
        let ng = self.state.n_grains;
        let nl = &self.work.nl;
        // learn each row's relative cost from the times of the ranges: the rows of a range that
        // took longer than the mean get dearer. Damped (the square root of the ratio per plan),
        // so that the split settles instead of swinging: a range's cost per pair is not uniform.
        let f = &mut self.work.forces;
        f.row_cost.resize(ng, 1.0);
        if f.ranges.len() > 1 && f.range_seconds.len() == f.ranges.len() && f.range_seconds.iter().all(|&t| t > 0.0) {
            let mean = f.range_seconds.iter().sum::<f64>() / f.range_seconds.len() as f64;
            for (&(a, b), &t) in f.ranges.iter().zip(&f.range_seconds) {
                let step = (t / mean).sqrt();
                for c in &mut f.row_cost[a.min(ng)..b.min(ng)] {
                    *c = (*c * step).clamp(1.0 / 16.0, 16.0);
                }
            }
        }
        let (ranges, cuts, shares) = plan(&nl.start, &nl.nbr, ng, self.work.threads, &f.row_cost);
        f.foreign_at = crate::forces::foreign_offsets(&cuts);
        f.blocks = ranges.iter().map(|&r| crate::forces::blocks(&nl.start, r)).collect();
        f.foreign_to = crate::forces::foreign_ends(&nl.nbr, &cuts, &ranges);
        (f.ranges, f.cuts, f.foreign_rows) = (ranges, cuts, shares);
        f.range_seconds.clear();
        self.work.steps_since_plan = 0;
        self.work.plans += 1;
    }

    #[inline(always)]
    fn separation(&self, i: usize, j: usize) -> Vec3 {
        let (a, b) = (self.state.pos[i], self.state.pos[j]);
        Vec3::new(
            min_image(a.x - b.x, self.state.config.lx),
            min_image(a.y - b.y, self.state.config.ly),
            a.z - b.z,
        )
    }

    /// Evaluate forces and torques at the current positions (updates the tangential history).
    pub(crate) fn compute_forces(&mut self) {
        match (self.work.friction, self.work.rotation) {
            (false, _) => {
                self.forces_generic::<false, false, false>(None, false, Exec::Serial);
            }
            (true, false) => {
                self.forces_generic::<true, false, false>(None, false, Exec::Serial);
            }
            (true, true) => {
                self.forces_generic::<true, true, false>(None, false, Exec::Serial);
            }
        }
    }

    /// Contact forces at the current positions; with `kick = Some(dt/2)` the same pass also
    /// gives the grains their final half kick and screens them for the guard, and with `drift`
    /// the next step's first half kick and drift, returning the grains' largest squared
    /// displacement since the last list build (fewer parallel sections per step: what limits
    /// scaling on small systems is synchronisation).
    fn forces_generic<const F: bool, const R: bool, const E: bool>(&mut self, kick: Option<f64>, drift: bool, exec: Exec) -> f64 {
        let w = &mut self.work;
        let s = &mut self.state;
        // the fused drift reads the list's reference positions while the pass holds the list
        let ref_pos = std::mem::take(&mut w.nl.ref_pos);
        let z_bounds = s.z_bounds();
        let inp = PassInput {
            k: PairConsts {
                lx: s.config.lx,
                ly: s.config.ly,
                dt: s.config.dt,
                n_grains: s.n_grains,
                gg: w.gg,
                gb: w.gb,
                uniform: w.uniform.as_ref(),
                inv_m: &w.inv_mass_contact,
                inv_diam: &w.inv_diam,
                radius: w.uniform_radius,
            },
            inv_mass: &w.inv_mass,
            inv_inertia: &w.inv_inertia,
            kick,
            drift: (drift && kick.is_some()).then(|| DriftConsts::new(&s.config, &w.inv_mass, &w.inv_inertia, &ref_pos, s.pos.len(), Some(z_bounds))),
            z_bounds,
            gravity: s.config.gravity,
        };
        let out = force_pass::<F, R, E>(&inp, s, &mut w.nl, &mut w.forces, exec);
        w.nl.ref_pos = ref_pos;
        w.stats = out.stats;
        w.bad_grain = out.bad;
        w.steps_since_plan += 1;
        if E {
            s.dissipated += out.dissipated;
        }
        // body totals: fixed sphere order, sequential
        for b in s.bodies.iter_mut() {
            let mut fsum = Vec3::ZERO;
            let mut tz = 0.0;
            for (k, off) in b.offsets.iter().enumerate() {
                let i = b.first + k;
                let arm = rotate_z(*off, b.angle);
                fsum += s.force[i];
                tz += arm.cross(s.force[i]).z + s.torque[i].z;
            }
            b.contact_force = fsum;
            b.contact_torque_z = tz;
        }
        out.drift_disp2
    }

    /// Keep the positions and forces of the bodies before a step (for the work they exchange).
    fn keep_body_books(&mut self) {
        let t = self.state.time;
        let books = &mut self.work.books_before;
        books.clear();
        books.extend(self.state.bodies.iter().map(|b| BodyBooks {
            pos: b.pos,
            angle: b.angle,
            ext: b.external_force(t),
            ext_tz: b.external_torque_z(t),
            fc: b.contact_force,
            tc: b.contact_torque_z,
        }));
    }

    /// Work done on the system during the step (trapezoid rule): applied forces on free
    /// degrees of freedom, and prescribed motions pushing the grains (−contact force · Δq),
    /// from the books kept before it.
    fn book_body_work(&mut self) {
        let t = self.state.time;
        let mut w = 0.0;
        for (b, old) in self.state.bodies.iter().zip(&self.work.books_before) {
            let ext = b.external_force(t);
            for k in 0..3 {
                let dq = b.pos[k] - old.pos[k];
                match &b.dofs[k] {
                    Dof::Free(_) => w += 0.5 * (old.ext[k] + ext[k]) * dq,
                    Dof::Prescribed(_) => w -= 0.5 * (old.fc[k] + b.contact_force[k]) * dq,
                    Dof::Fixed => {}
                }
            }
            let da = b.angle - old.angle;
            match &b.rot {
                Dof::Free(_) => w += 0.5 * (old.ext_tz + b.external_torque_z(t)) * da,
                Dof::Prescribed(_) => w -= 0.5 * (old.tc + b.contact_torque_z) * da,
                Dof::Fixed => {}
            }
        }
        self.state.work_in += w;
    }

    /// Mechanical energy: kinetic (grains, free body dofs) + elastic + gravitational potential.
    pub fn mechanical_energy(&self) -> f64 {
        self.mechanical_energy_with(&mut EnergyMemo::default())
    }

    /// [`Engine::mechanical_energy`] reusing (and filling) the terms in `m`.
    fn mechanical_energy_with(&self, m: &mut EnergyMemo) -> f64 {
        let s = &self.state;
        let g = s.config.gravity;
        let mut e = m.kinetic_t(self) + m.kinetic_r(self) + m.elastic(self);
        for i in 0..s.n_grains {
            e -= s.mass[i] * g.dot(s.unwrapped(i));
        }
        for b in &s.bodies {
            for k in 0..3 {
                if b.dofs[k].is_free() {
                    e += 0.5 * b.mass * b.vel[k] * b.vel[k] - b.mass * g[k] * b.pos[k];
                }
            }
            if b.rot.is_free() {
                e += 0.5 * b.inertia_z * b.omega_z * b.omega_z;
            }
        }
        e
    }

    /// Energy balance residual E(t) − E(0) − W_in + D (0 for exact integration), or NaN when
    /// the books are off. The scale to compare it with is [`Engine::energy_scale`].
    pub fn energy_residual(&self) -> f64 {
        self.energy_residual_with(&mut EnergyMemo::default())
    }

    fn energy_residual_with(&self, m: &mut EnergyMemo) -> f64 {
        let s = &self.state;
        if !s.config.track_energy {
            return f64::NAN;
        }
        m.mechanical(self) - s.energy_start - s.work_in + s.dissipated
    }

    /// max(|W_in|, D, |E(0)|): what the residual is relative to.
    pub fn energy_scale(&self) -> f64 {
        let s = &self.state;
        s.work_in.abs().max(s.dissipated).max(s.energy_start.abs())
    }

    fn guard(&self) -> Result<()> {
        let s = &self.state;
        let unstable = |kind, particle: usize, detail: String| Error::Unstable {
            kind,
            step: s.step,
            time: s.time,
            particle,
            detail,
            restored_step: s.step,
        };
        let (first_bad, kind, z_bad) = self.work.bad_grain;
        let bad = (first_bad != usize::MAX && kind == 0).then_some(first_bad);
        if let Some(i) = bad {
            return Err(unstable(
                Instability::NonFinite,
                i,
                "position, velocity or force is not finite; reduce dt (let granfault choose it) or check \
                 stiffness, damping and applied forces"
                    .into(),
            ));
        }
        for (bi, b) in s.bodies.iter().enumerate() {
            if !(b.pos.is_finite() && b.vel.is_finite() && b.contact_force.is_finite()) {
                return Err(unstable(
                    Instability::NonFinite,
                    b.first,
                    format!("body {bi} has a non-finite position, velocity or force; reduce dt"),
                ));
            }
        }
        let st = &self.work.stats;
        if st.max_pair != NO_PAIR && st.max_overlap > s.config.max_overlap {
            let p = st.max_pair as usize;
            let (i, j) = (self.work.nl.first[p], self.work.nl.nbr[p]);
            return Err(unstable(
                Instability::Overlap,
                i as usize,
                format!(
                    "spheres {i} and {j} overlap by {:.3} of a diameter (limit {}); the load is too large \
                     for k_n or dt is too coarse: raise kn, lower the pressure/velocities, or reduce dt",
                    st.max_overlap, s.config.max_overlap
                ),
            ));
        }
        let (zlo, zhi) = s.z_bounds();
        {
            if first_bad != usize::MAX && kind == 1 {
                let i = first_bad;
                return Err(unstable(
                    Instability::Escaped,
                    i,
                    format!(
                        "grain {i} left the allowed range z in [{zlo}, {zhi}] (z = {:.4}); the plates \
                         have a gap it slipped through, or the run blew up: reduce dt or close the plates",
                        z_bad
                    ),
                ));
            }
        }
        Ok(())
    }

    // ----- observables -----------------------------------------------------------------

    /// Σ ½ m v² over grains.
    pub fn kinetic_translational(&self) -> f64 {
        let s = &self.state;
        (0..s.n_grains)
            .map(|i| 0.5 * s.mass[i] * s.vel[i].length_squared())
            .sum()
    }

    /// Σ ½ I ω² over grains.
    pub fn kinetic_rotational(&self) -> f64 {
        let s = &self.state;
        (0..s.n_grains)
            .map(|i| 0.5 * s.inertia(i) * s.omega[i].length_squared())
            .sum()
    }

    /// Σ ½ k_n δ² + ½ k_t |ξ|² over touching pairs.
    pub fn elastic_energy(&self) -> f64 {
        let nl = &self.work.nl;
        let ng = self.state.n_grains;
        let mut e = 0.0;
        for p in 0..nl.n_pairs() {
            let (i, j) = (nl.first[p] as usize, nl.nbr[p] as usize);
            let delta =
                self.state.radius[i] + self.state.radius[j] - self.separation(i, j).length();
            if delta > 0.0 {
                let c = if j < ng { &self.work.gg } else { &self.work.gb };
                e += 0.5 * c.kn * delta * delta;
                if self.work.friction {
                    e += 0.5 * c.kt * nl.xi[p].length_squared();
                }
            }
        }
        e
    }

    /// Total linear momentum of the grains.
    pub fn momentum(&self) -> Vec3 {
        let s = &self.state;
        (0..s.n_grains).fold(Vec3::ZERO, |acc, i| acc + s.vel[i] * s.mass[i])
    }

    /// Total angular momentum of the grains about the origin (unwrapped positions + spins).
    pub fn angular_momentum(&self) -> Vec3 {
        let s = &self.state;
        (0..s.n_grains).fold(Vec3::ZERO, |acc, i| {
            acc + s.unwrapped(i).cross(s.vel[i] * s.mass[i]) + s.omega[i] * s.inertia(i)
        })
    }

    fn quantity(&self, q: Quantity, memo: &mut EnergyMemo) -> f64 {
        let s = &self.state;
        match q {
            Quantity::Time => s.time,
            Quantity::Step => s.step as f64,
            Quantity::BodyPos(b, a) => s.bodies[b].pos[a],
            Quantity::BodyVel(b, a) => s.bodies[b].vel[a],
            Quantity::BodyContactForce(b, a) => s.bodies[b].contact_force[a],
            Quantity::BodyExternalForce(b, a) => s.bodies[b].external_force(s.time)[a],
            Quantity::BodySpringForce(b, a) => match &s.bodies[b].dofs[a] {
                Dof::Free(law) => law
                    .spring
                    .map_or(0.0, |sp| sp.force(s.time, s.bodies[b].pos[a])),
                _ => 0.0,
            },
            Quantity::BodyAngle(b) => s.bodies[b].angle,
            Quantity::BodyOmega(b) => s.bodies[b].omega_z,
            Quantity::KineticTranslational => memo.kinetic_t(self),
            Quantity::KineticRotational => memo.kinetic_r(self),
            Quantity::ContactsGrainGrain => self.work.stats.contacts_gg as f64,
            Quantity::ContactsGrainBody => self.work.stats.contacts_gb as f64,
            Quantity::Sliding => self.work.stats.sliding as f64,
            Quantity::MaxOverlap => self.work.stats.max_overlap,
            Quantity::ElasticEnergy => memo.elastic(self),
            Quantity::Builds => self.work.nl.builds as f64,
            Quantity::Energy => memo.mechanical(self),
            Quantity::WorkIn => self.state.work_in,
            Quantity::Dissipated => self.state.dissipated,
            Quantity::EnergyResidual => self.energy_residual_with(memo),
        }
    }

    fn sample(&mut self) {
        let Some(rec) = self.recorder.as_ref() else {
            return;
        };
        if !self.state.step.is_multiple_of(rec.interval) {
            return;
        }
        // the energies share their terms: each O(N) sum once per sample
        let mut memo = EnergyMemo::default();
        let values: Vec<f64> = rec.quantities.iter().map(|&q| self.quantity(q, &mut memo)).collect();
        let rec = self.recorder.as_mut().expect("recorder");
        for (c, v) in rec.columns.iter_mut().zip(values) {
            c.push(v);
        }
    }
}

/// Energy terms computed at most once per recorder sample.
#[derive(Default)]
struct EnergyMemo {
    kinetic_t: Option<f64>,
    kinetic_r: Option<f64>,
    elastic: Option<f64>,
    mechanical: Option<f64>,
}

impl EnergyMemo {
    fn kinetic_t(&mut self, e: &Engine) -> f64 {
        *self.kinetic_t.get_or_insert_with(|| e.kinetic_translational())
    }
    fn kinetic_r(&mut self, e: &Engine) -> f64 {
        *self.kinetic_r.get_or_insert_with(|| e.kinetic_rotational())
    }
    fn elastic(&mut self, e: &Engine) -> f64 {
        *self.elastic.get_or_insert_with(|| e.elastic_energy())
    }
    fn mechanical(&mut self, e: &Engine) -> f64 {
        if let Some(m) = self.mechanical {
            return m;
        }
        let m = e.mechanical_energy_with(self);
        self.mechanical = Some(m);
        m
    }
}
