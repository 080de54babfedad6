//! Recorders: a chosen list of scalar observables sampled every `interval` steps.
//! Only the quantities asked for are computed; a system without a recorder pays nothing.

use crate::error::{invalid, Result};

/// A recordable scalar. Axes are 0 = x, 1 = y, 2 = z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantity {
    Time,
    Step,
    /// Reference point of body b along an axis (unwrapped).
    BodyPos(usize, usize),
    BodyVel(usize, usize),
    /// Contact force exerted by the grains on body b.
    BodyContactForce(usize, usize),
    /// External (applied) force on body b: constant + spring + pulses.
    BodyExternalForce(usize, usize),
    /// The spring part of the external force on body b (0 without a spring).
    BodySpringForce(usize, usize),
    BodyAngle(usize),
    BodyOmega(usize),
    /// Σ ½ m v² over grains.
    KineticTranslational,
    /// Σ ½ I ω² over grains.
    KineticRotational,
    /// Number of touching grain–grain and grain–body pairs, sliding contacts.
    ContactsGrainGrain,
    ContactsGrainBody,
    Sliding,
    /// Largest overlap over the smaller diameter at the last force evaluation.
    MaxOverlap,
    /// Elastic energy Σ ½ k_n δ² + ½ k_t |ξ|² over touching pairs.
    ElasticEnergy,
    /// Neighbour-list builds so far (workspace diagnostics).
    Builds,
    /// Energy books (need `Config::track_energy`): mechanical energy, work in, dissipated,
    /// and the balance residual E − E(0) − W + D.
    Energy,
    WorkIn,
    Dissipated,
    EnergyResidual,
}

impl Quantity {
    /// Parse names like `time`, `body1.x`, `body0.vz`, `body1.fx` (contact force),
    /// `body1.ext_x`, `body1.spring_x`, `body2.angle`, `body2.omega`, `ke_trans`, `ke_rot`,
    /// `contacts_gg`, `contacts_gb`, `sliding`, `max_overlap`, `elastic`, `builds`, `energy`,
    /// `work_in`, `dissipated`, `energy_residual`.
    pub fn parse(name: &str, n_bodies: usize) -> Result<Quantity> {
        let bad = || {
            invalid(
                "record",
                format!("unknown quantity `{name}`; see Quantity::parse for the names"),
            )
        };
        let simple = match name {
            "time" => Some(Quantity::Time),
            "step" => Some(Quantity::Step),
            "ke_trans" => Some(Quantity::KineticTranslational),
            "ke_rot" => Some(Quantity::KineticRotational),
            "contacts_gg" => Some(Quantity::ContactsGrainGrain),
            "contacts_gb" => Some(Quantity::ContactsGrainBody),
            "sliding" => Some(Quantity::Sliding),
            "max_overlap" => Some(Quantity::MaxOverlap),
            "elastic" => Some(Quantity::ElasticEnergy),
            "builds" => Some(Quantity::Builds),
            "energy" => Some(Quantity::Energy),
            "work_in" => Some(Quantity::WorkIn),
            "dissipated" => Some(Quantity::Dissipated),
            "energy_residual" => Some(Quantity::EnergyResidual),
            _ => None,
        };
        if let Some(q) = simple {
            return Ok(q);
        }
        let rest = name.strip_prefix("body").ok_or_else(bad)?;
        let (num, field) = rest.split_once('.').ok_or_else(bad)?;
        let b: usize = num.parse().map_err(|_| bad())?;
        if b >= n_bodies {
            return Err(invalid(
                "record",
                format!("`{name}`: there are only {n_bodies} bodies"),
            ));
        }
        let axis = |s: &str| match s {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        };
        let q = if let Some(a) = axis(field) {
            Quantity::BodyPos(b, a)
        } else if let Some(a) = field.strip_prefix('v').and_then(axis) {
            Quantity::BodyVel(b, a)
        } else if let Some(a) = field.strip_prefix('f').and_then(axis) {
            Quantity::BodyContactForce(b, a)
        } else if let Some(a) = field.strip_prefix("ext_").and_then(axis) {
            Quantity::BodyExternalForce(b, a)
        } else if let Some(a) = field.strip_prefix("spring_").and_then(axis) {
            Quantity::BodySpringForce(b, a)
        } else if field == "angle" {
            Quantity::BodyAngle(b)
        } else if field == "omega" {
            Quantity::BodyOmega(b)
        } else {
            return Err(bad());
        };
        Ok(q)
    }
}

/// Sampled columns, one per quantity.
#[derive(Debug, Clone)]
pub struct Recorder {
    pub interval: u64,
    pub names: Vec<String>,
    pub quantities: Vec<Quantity>,
    pub columns: Vec<Vec<f64>>,
}

impl Recorder {
    pub fn new(interval: u64, names: &[String], n_bodies: usize) -> Result<Recorder> {
        if interval == 0 {
            return Err(invalid("interval", "must be >= 1 step"));
        }
        let quantities = names
            .iter()
            .map(|n| Quantity::parse(n, n_bodies))
            .collect::<Result<Vec<_>>>()?;
        Ok(Recorder {
            interval,
            names: names.to_vec(),
            columns: vec![Vec::new(); quantities.len()],
            quantities,
        })
    }

    /// A recorder with these settings and no samples (what an engine's clone records with:
    /// the samples are not copied, not even on the way).
    pub fn settings(&self) -> Recorder {
        Recorder {
            interval: self.interval,
            names: self.names.clone(),
            quantities: self.quantities.clone(),
            columns: vec![Vec::new(); self.columns.len()],
        }
    }

    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn clear(&mut self) {
        self.columns.iter_mut().for_each(Vec::clear);
    }
}
