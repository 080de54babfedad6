//! Checks of a state before it runs: shapes, values, and the time-step limits.

use crate::body::Dof;
use crate::contact::{ContactParams, LawKind};
use crate::error::{invalid, Result};
use crate::state::{Config, State};

/// Fewest time steps per contact the engine accepts unless `Config::min_contact_steps` is lowered.
pub const MIN_CONTACT_STEPS: f64 = 5.0;
/// Below this many steps per contact the engine warns ("about 10": the review's dt = 5e-3
/// gives 9.9 steps per grain–grain contact and passes).
pub const WARN_CONTACT_STEPS: f64 = 9.5;
/// The automatic time step resolves the shortest contact with this many steps.
pub const AUTO_CONTACT_STEPS: f64 = 10.0;
/// Fewest time steps per period of a prescribed vibration.
pub const MIN_VIBRATION_STEPS: f64 = 10.0;

/// The stiffest contact of one class: its effective mass, duration and undamped frequency.
#[derive(Debug, Clone, Copy)]
pub struct ContactScale {
    pub class: &'static str,
    pub meff: f64,
    /// Contact duration t_c of a binary collision (docs/model.md §1).
    pub t_c: f64,
    /// Half-period of the undamped spring π·sqrt(m_eff/k_n) ≤ t_c: the stability scale.
    pub t_0: f64,
    /// γ_n (per unit mass).
    pub gamma_n: f64,
}

/// The reference pair of a contact class: its effective mass and effective radius
/// R_i R_j/(R_i + R_j) (the stiffest pair for the time-step checks; a Hertzian class derives
/// its γ_n for it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassRef {
    pub meff: f64,
    pub reff: f64,
}

/// The reference pairs of a state: grain–grain (the lightest and smallest grains), grain–body
/// over the bodies sharing `Config::grain_body`, and one per body (its own class or not), from
/// the lightest, smallest grain and the body's mass and smallest sphere. None where the class
/// has no pair (fewer than two grains; no such body).
pub fn class_refs(s: &State) -> (Option<ClassRef>, Option<ClassRef>, Vec<ClassRef>) {
    let ng = s.n_grains;
    let m_min = s.mass[..ng].iter().cloned().fold(f64::INFINITY, f64::min);
    let r_min = s.radius[..ng].iter().cloned().fold(f64::INFINITY, f64::min);
    let per_body: Vec<ClassRef> = s
        .bodies
        .iter()
        .map(|b| {
            let rb = s.radius[b.first..b.first + b.count()]
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min);
            ClassRef {
                meff: if b.movable() {
                    m_min * b.mass / (m_min + b.mass)
                } else {
                    m_min
                },
                reff: r_min * rb / (r_min + rb),
            }
        })
        .collect();
    let gg = (ng >= 2).then_some(ClassRef {
        meff: 0.5 * m_min,
        reff: 0.5 * r_min,
    });
    let shared = s
        .bodies
        .iter()
        .zip(&per_body)
        .filter(|(b, _)| b.contact.is_none());
    let gb = (ng >= 1)
        .then(|| {
            shared.map(|(_, r)| *r).reduce(|a, b| ClassRef {
                meff: a.meff.min(b.meff),
                reff: a.reff.min(b.reff),
            })
        })
        .flatten();
    (gg, gb, if ng >= 1 { per_body } else { Vec::new() })
}

/// Contact scales of the classes present in the state: grain–grain, grain–body (the bodies
/// without a class of their own) and `body` (the stiffest of the bodies with their own), each
/// at its reference pair ([`class_refs`]).
pub fn contact_scales(s: &State) -> Vec<ContactScale> {
    let law = LawKind::of(&s.config.grain_grain, &s.config.grain_body);
    let scale = |class, p: &ContactParams, r: ClassRef| {
        let sc = law.scales(p, r.meff, r.reff);
        ContactScale {
            class,
            meff: r.meff,
            t_c: sc.t_c,
            t_0: sc.t_0,
            gamma_n: sc.gamma_n,
        }
    };
    let (gg, gb, per_body) = class_refs(s);
    let mut out = Vec::new();
    if let Some(r) = gg {
        out.push(scale("grain_grain", &s.config.grain_grain, r));
    }
    if let Some(r) = gb {
        out.push(scale("grain_body", &s.config.grain_body, r));
    }
    let own = s
        .bodies
        .iter()
        .zip(&per_body)
        .filter_map(|(b, r)| b.contact.map(|p| scale("body", &p, *r)));
    if let Some(stiffest) = own.reduce(|a, b| if b.t_0 < a.t_0 { b } else { a }) {
        out.push(stiffest);
    }
    out
}

/// The time step granfault picks: a tenth of the shortest undamped contact half-period.
pub fn auto_dt(s: &State) -> Option<f64> {
    contact_scales(s)
        .iter()
        .map(|c| c.t_0 / AUTO_CONTACT_STEPS)
        .reduce(f64::min)
}

/// Warnings (not errors) about the time step: fewer than ~10 steps per contact.
pub fn dt_warnings(s: &State) -> Vec<String> {
    contact_scales(s)
        .iter()
        .filter(|c| c.t_0 / s.config.dt < WARN_CONTACT_STEPS)
        .map(|c| {
            format!(
                "dt = {} resolves a {} contact (t_c = {:.4e}) with only {:.1} steps; results are \
                 accurate to a few percent at best (10 or more steps recommended)",
                s.config.dt,
                c.class,
                c.t_c,
                c.t_0 / s.config.dt
            )
        })
        .collect()
}

pub fn validate_config(c: &Config, s: &State) -> Result<()> {
    for (name, v) in [("lx", c.lx), ("ly", c.ly)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(
                name,
                format!("box length must be finite and > 0, got {v}"),
            ));
        }
    }
    if !c.gravity.is_finite() {
        return Err(invalid("gravity", "must be finite"));
    }
    c.grain_grain.validate("grain_grain")?;
    c.grain_body.validate("grain_body")?;
    for (k, b) in s.bodies.iter().enumerate() {
        if let Some(p) = &b.contact {
            p.validate(&format!("bodies[{k}].contact"))?;
        }
    }
    let law = c.grain_grain.law;
    let classes = std::iter::once(("grain_body".to_string(), c.grain_body.law)).chain(
        s.bodies
            .iter()
            .enumerate()
            .filter_map(|(k, b)| b.contact.map(|p| (format!("bodies[{k}].contact"), p.law))),
    );
    for (name, other) in classes {
        if other != law {
            return Err(invalid(
                &format!("{name}.law"),
                format!(
                    "is {} while grain_grain.law is {}: a system has one contact law; give every class the same",
                    other.name(),
                    law.name()
                ),
            ));
        }
    }
    if c.scheme == crate::scheme::Scheme::Onset && law != LawKind::HookeSilbert {
        return Err(invalid(
            "scheme",
            format!(
                "onset is defined for the linear law (hooke) only, not for {}: the Hertzian force \
                 and dashpot vanish at the onset of a contact (use scheme verlet)",
                law.name()
            ),
        ));
    }
    if !(c.damping.is_finite() && c.damping >= 0.0) {
        return Err(invalid(
            "damping",
            format!(
                "the grains' viscous damping rate η must be finite and >= 0 (0: none), got {}",
                c.damping
            ),
        ));
    }
    if !(c.dt.is_finite() && c.dt > 0.0) {
        return Err(invalid(
            "dt",
            format!("must be finite and > 0, got {}", c.dt),
        ));
    }
    if !(c.skin.is_finite() && c.skin > 0.0) {
        return Err(invalid("skin", format!("must be > 0, got {}", c.skin)));
    }
    if !(c.max_overlap > 0.0 && c.max_overlap <= 1.0) {
        return Err(invalid(
            "max_overlap",
            format!("must lie in (0, 1], got {}", c.max_overlap),
        ));
    }
    // NaN bounds fail too (every comparison with NaN is false)
    if c.z_min >= c.z_max || c.z_min.is_nan() || c.z_max.is_nan() {
        return Err(invalid(
            "z_bounds",
            format!("need z_min < z_max, got [{}, {}]", c.z_min, c.z_max),
        ));
    }
    if let Some((a, b)) = c.z_relative_to {
        if a >= s.bodies.len() || b >= s.bodies.len() {
            return Err(invalid(
                "z_relative_to",
                format!("bodies ({a}, {b}) do not exist ({} bodies)", s.bodies.len()),
            ));
        }
    }
    if !(c.min_contact_steps.is_finite() && c.min_contact_steps >= 1.0) {
        return Err(invalid("min_contact_steps", "must be >= 1"));
    }
    let rmax = s.radius.iter().cloned().fold(0.0, f64::max);
    let cut = 2.0 * rmax + c.skin;
    for (name, l) in [("lx", c.lx), ("ly", c.ly)] {
        if l < 2.0 * cut {
            return Err(invalid(
                name,
                format!("= {l} is too small: the periodic box must be at least 2·(2·R_max + skin) = {} long", 2.0 * cut),
            ));
        }
    }
    for sc in contact_scales(s) {
        let steps = sc.t_0 / c.dt;
        if steps < c.min_contact_steps {
            return Err(invalid(
                "dt",
                format!(
                    "= {} resolves the stiffest {} contact (π·sqrt(m_eff/k_n) = {:.4e}, t_c = {:.4e}) with {:.2} \
                     steps; at least {} are needed for a stable run: use dt <= {:.4e} (or dt=None to let \
                     granfault choose), or lower min_contact_steps deliberately",
                    c.dt,
                    sc.class,
                    sc.t_0,
                    sc.t_c,
                    steps,
                    c.min_contact_steps,
                    sc.t_0 / c.min_contact_steps
                ),
            ));
        }
        if sc.gamma_n * c.dt >= 2.0 {
            return Err(invalid(
                "dt",
                format!(
                    "the {} dashpot γ_n·dt = {:.3} >= 2 makes the explicit damping unstable; reduce dt below {:.4e}",
                    sc.class,
                    sc.gamma_n * c.dt,
                    2.0 / sc.gamma_n
                ),
            ));
        }
    }
    for (bi, b) in s.bodies.iter().enumerate() {
        validate_body_motion(c, bi, b)?;
    }
    Ok(())
}

/// Body `bi`'s prescribed vibrations are resolved by the time step (the one check of
/// [`validate_config`] that reads a body's laws besides whether it moves).
pub fn validate_body_motion(c: &Config, bi: usize, b: &crate::body::Body) -> Result<()> {
    for (k, d) in b.dofs.iter().chain(std::iter::once(&b.rot)).enumerate() {
        if let Dof::Prescribed(m) = d {
            if m.frequency > 0.0 && m.amplitude > 0.0 {
                let steps = 1.0 / (m.frequency * c.dt);
                if steps < MIN_VIBRATION_STEPS {
                    let axis = ["x", "y", "z", "rotation"][k];
                    return Err(invalid(
                        &format!("bodies[{bi}].{axis}.frequency"),
                        format!(
                            "f = {} is resolved by {:.1} steps per period (dt = {}); at least {} are \
                             needed: lower f or dt",
                            m.frequency, steps, c.dt, MIN_VIBRATION_STEPS
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

pub fn validate_state(s: &State) -> Result<()> {
    let n = s.pos.len();
    let same = [
        s.vel.len(),
        s.omega.len(),
        s.force.len(),
        s.torque.len(),
        s.radius.len(),
        s.mass.len(),
    ];
    if same.iter().any(|&l| l != n) || s.image.len() != s.n_grains || s.n_grains > n {
        return Err(invalid("state", "arrays of different lengths"));
    }
    for i in 0..n {
        let who = if i < s.n_grains {
            "grain"
        } else {
            "body sphere"
        };
        if !(s.radius[i].is_finite() && s.radius[i] > 0.0) {
            return Err(invalid(
                "radii",
                format!("{who} {i} has radius {}; radii must be > 0", s.radius[i]),
            ));
        }
        if !(s.mass[i].is_finite() && s.mass[i] > 0.0) {
            return Err(invalid(
                "masses",
                format!("{who} {i} has mass {}; masses must be > 0", s.mass[i]),
            ));
        }
        if !(s.pos[i].is_finite() && s.vel[i].is_finite() && s.omega[i].is_finite()) {
            return Err(invalid(
                "positions",
                format!("{who} {i} has a non-finite position or velocity"),
            ));
        }
    }
    let mut next = s.n_grains;
    for (bi, b) in s.bodies.iter().enumerate() {
        b.validate(bi)?;
        if b.first != next {
            return Err(invalid(
                "bodies",
                "body spheres must follow the grains contiguously",
            ));
        }
        next += b.count();
    }
    if next != n {
        return Err(invalid(
            "bodies",
            "sphere count does not match grains + body spheres",
        ));
    }
    validate_config(&s.config, s)
}
