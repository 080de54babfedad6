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
//! energy books), and over the contact [`Law`](crate::contact::Law). The force pass (with the
//! final kick fused in) is in [`crate::pass`]; with more than one thread, `steps` runs the
//! drift and the force pass on a spinning team ([`crate::parallel`]), one share per thread.
//! No result depends on the thread count, on the shares, or on the Verlet skin (which adapts
//! itself, see `adapt_skin`).
//!
//! Files by concern: this one holds the [`Engine`], its workspace, its construction and its
//! accessors; `step` the step pipeline; `bodies` the rigid bodies (laws, kicks, sphere
//! placement); `list` the neighbour list's upkeep and the pass's plan; `energy` the energy
//! books and observables; `sample` the recorder; `recovery` the guard and the replay from a
//! checkpoint; `fallback` the team's fallback to one thread.

mod bodies;
mod energy;
mod fallback;
mod isa_choice;
mod list;
mod recovery;
mod sample;
mod step;

use crate::contact::{ContactConsts, ContactParams, LawKind};
use crate::error::Result;
use crate::kick_drift::{Bad, NO_BAD};
use crate::math::{min_image, Vec3};
use crate::neighbor::NeighborList;
use crate::parallel::Exec;
pub use crate::pass::StepStats;
use crate::pass::{ForceBuffers, UniformMasses};
use crate::record::Recorder;
use crate::state::{ContactRecord, State};
use crate::validate::{validate_state, ClassRef};
use energy::BodyBooks;
use fallback::BACKOFF_MIN;
pub use isa_choice::{unknown_isa, IsaChoice, IsaHow, TRIAL_BLOCK, TRIAL_ROUNDS};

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
    /// The contact law (one per system) and its constants per contact class.
    law: LawKind,
    gg: ContactConsts,
    gb: ContactConsts,
    /// Per body sphere (index j − n_grains), when some body has its own contact class: the
    /// constants of its body's class (`gb` for the others). None when every body shares `gb`.
    body_k: Option<Vec<ContactConsts>>,
    friction: bool,
    rotation: bool,
    forces: ForceBuffers,
    /// When all grains have one mass: m_eff of grain–grain pairs, and of a grain with each body
    /// sphere (index j − n_grains). Saves a division per pair.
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
    /// The instruction set of the passes, and how it was chosen (the choice changes no bit).
    isa: IsaChoice,
}

pub struct Engine {
    state: State,
    work: Work,
    recorder: Option<Recorder>,
    /// A recent exact copy of the state to replay from when a step fails (at most
    /// [`CHECKPOINT_EVERY`] steps old; dropped whenever the state is changed from outside).
    checkpoint: Option<State>,
}

/// Largest thread count accepted (a sanity bound: a team spins one OS thread per count).
const MAX_THREADS: usize = 256;

fn check_threads(threads: usize) -> Result<usize> {
    if threads > MAX_THREADS {
        return Err(crate::error::invalid(
            "threads",
            format!("{threads} is more than {MAX_THREADS}; use at most the cores you have"),
        ));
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
    /// The instruction set is the one `GRANFAULT_ISA` names, else measured on the first steps
    /// ([`IsaChoice`]).
    pub fn new(state: State, threads: usize) -> Result<Engine> {
        validate_state(&state)?;
        let threads = check_threads(threads)?;
        Ok(Engine::from_valid_state(
            state,
            threads,
            IsaChoice::from_env()?,
        ))
    }

    fn from_valid_state(mut state: State, threads: usize, isa: IsaChoice) -> Engine {
        let n = state.n_spheres();
        let cfg = &state.config;
        let own = |b: &crate::body::Body| b.contact;
        let friction = cfg.grain_grain.frictional()
            || cfg.grain_body.frictional()
            || state.bodies.iter().filter_map(own).any(|p| p.frictional());
        // each class's constants for its reference pair (what a Hertzian γ_n is derived for)
        let (gg_ref, gb_ref, body_refs) = crate::validate::class_refs(&state);
        let consts = |p: &ContactParams, r: Option<ClassRef>| {
            let r = r.unwrap_or(ClassRef {
                meff: 0.5,
                reff: 0.25,
            });
            ContactConsts::new(p, r.meff, r.reff)
        };
        let gg = consts(&cfg.grain_grain, gg_ref);
        let gb = consts(&cfg.grain_body, gb_ref);
        let body_k = state.bodies.iter().any(|b| b.contact.is_some()).then(|| {
            let per_body = state.bodies.iter().zip(&body_refs).map(|(b, r)| {
                let k = b.contact.as_ref().map_or(gb, |p| consts(p, Some(*r)));
                std::iter::repeat_n(k, b.count())
            });
            per_body.flatten().collect()
        });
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
            law: LawKind::of(&cfg.grain_grain, &cfg.grain_body),
            gg,
            gb,
            body_k,
            friction,
            rotation,
            forces: ForceBuffers::default(),
            uniform: None,
            uniform_radius: state
                .radius
                .first()
                .copied()
                .filter(|&r| state.radius.iter().all(|&x| x.to_bits() == r.to_bits())),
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
            isa,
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

    /// m_eff tables when every grain has the same mass (the expression of the general path,
    /// [`crate::pass::PairConsts::meff`], so the bits do not depend on which path is taken).
    fn uniform_tables(&self) -> Option<UniformMasses> {
        let s = &self.state;
        let w = &self.work;
        let ng = s.n_grains;
        let m0 = *s.mass.first()?;
        if ng == 0 || s.mass[..ng].iter().any(|m| m.to_bits() != m0.to_bits()) {
            return None;
        }
        let inv = w.inv_mass[0];
        let pair = |inv_j: f64| 1.0 / (inv + inv_j);
        let gg = pair(inv);
        let gb = w.inv_mass_contact[ng..]
            .iter()
            .map(|&ij| pair(ij))
            .collect();
        Some((gg, gb))
    }

    pub fn state(&self) -> &State {
        &self.state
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
        self.change_config(|c| c.dt = dt)
    }

    /// Integrate the next steps with `scheme` (checked against the law; the state carries no
    /// scheme-specific data, so a switch is exact from the current step on).
    pub fn set_scheme(&mut self, scheme: crate::scheme::Scheme) -> Result<()> {
        self.change_config(|c| c.scheme = scheme)
    }

    /// Apply `change` to the configuration if the result is valid (else leave it as it is).
    fn change_config(&mut self, change: impl Fn(&mut crate::state::Config)) -> Result<()> {
        self.checkpoint = None;
        let mut c = self.state.config.clone();
        change(&mut c);
        crate::validate::validate_config(&c, &self.state)?;
        self.state.config = c;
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
                (d.length_squared() < rs * rs).then(|| {
                    (
                        i as u32,
                        j as u32,
                        rs - d.length(),
                        self.work.forces.pair_force[p],
                    )
                })
            })
            .collect()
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
}
