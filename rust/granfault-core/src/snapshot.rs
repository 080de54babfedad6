//! Exact bytes of a [`State`]: a versioned little-endian format with a checksum.
//!
//! Layout: magic `GRANFLT1` (8 bytes), format version (u32), payload length (u64), payload,
//! FNV-1a 64 checksum of the payload (u64). Every f64 is stored by its bits, so a restored state
//! continues bit for bit like the original.
//!
//! Format 2 adds to format 1 the contact law's tag (after the two contact classes), each class's
//! impact speed `v_ref` (after its five numbers), the grains' damping rate (after
//! `min_contact_steps`) and each body's own contact class (a tag, then its parameters, after the
//! body's contact torque). Format 3 adds the integration scheme's tag (after the damping rate).
//! Older snapshots are still read: format 1 as Hooke–Silbert, no damping, no body classes; both
//! as velocity Verlet (the only scheme there was).

use crate::body::{Body, Dof, ForceLaw, Motion, Pulse, PulseShape, Spring};
use crate::contact::{ContactParams, LawKind};
use crate::error::{Error, Result};
use crate::math::Vec3;
use crate::scheme::Scheme;
use crate::state::{Config, ContactRecord, State};

const MAGIC: &[u8; 8] = b"GRANFLT1";
pub const FORMAT_VERSION: u32 = 3;

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

#[derive(Default)]
struct W(Vec<u8>);

impl W {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn v3(&mut self, v: Vec3) {
        self.f64(v.x);
        self.f64(v.y);
        self.f64(v.z);
    }
    fn v3s(&mut self, v: &[Vec3]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.v3(*x));
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.f64(*x));
    }
    fn contact(&mut self, c: &ContactParams) {
        for v in [c.kn, c.kt, c.restitution, c.gamma_t, c.mu, c.v_ref] {
            self.f64(v);
        }
    }
    fn dof(&mut self, d: &Dof) {
        match d {
            Dof::Fixed => self.u8(0),
            Dof::Prescribed(m) => {
                self.u8(1);
                for v in [m.base, m.velocity, m.amplitude, m.frequency, m.phase] {
                    self.f64(v);
                }
            }
            Dof::Free(law) => {
                self.u8(2);
                self.f64(law.constant);
                match &law.spring {
                    None => self.u8(0),
                    Some(s) => {
                        self.u8(1);
                        for v in [s.k, s.anchor, s.velocity, s.t_ref] {
                            self.f64(v);
                        }
                    }
                }
                self.u64(law.pulses.len() as u64);
                for p in &law.pulses {
                    self.f64(p.amplitude);
                    match p.shape {
                        PulseShape::Square => self.u8(0),
                        PulseShape::Raised { omega } => {
                            self.u8(1);
                            self.f64(omega);
                        }
                    }
                    self.f64(p.t_start);
                    self.f64(p.duration);
                }
            }
        }
    }
}

struct R<'a> {
    b: &'a [u8],
    at: usize,
}

fn short() -> Error {
    Error::Snapshot("truncated payload".into())
}

impl<'a> R<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self.at.checked_add(n).ok_or_else(short)?;
        let s = self.b.get(self.at..end).ok_or_else(short)?;
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn v3(&mut self) -> Result<Vec3> {
        Ok(Vec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn len(&mut self, item: usize) -> Result<usize> {
        let n = self.u64()? as usize;
        if n.checked_mul(item)
            .is_none_or(|b| b > self.b.len() - self.at)
        {
            return Err(short());
        }
        Ok(n)
    }
    fn v3s(&mut self) -> Result<Vec<Vec3>> {
        let n = self.len(24)?;
        (0..n).map(|_| self.v3()).collect()
    }
    fn f64s(&mut self) -> Result<Vec<f64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    /// A contact class; format 1 has no `v_ref` (default) and the law is set by the caller.
    fn contact(&mut self, v2: bool) -> Result<ContactParams> {
        Ok(ContactParams {
            kn: self.f64()?,
            kt: self.f64()?,
            restitution: self.f64()?,
            gamma_t: self.f64()?,
            mu: self.f64()?,
            v_ref: if v2 { self.f64()? } else { 1.0 },
            law: LawKind::HookeSilbert,
        })
    }
    fn dof(&mut self) -> Result<Dof> {
        Ok(match self.u8()? {
            0 => Dof::Fixed,
            1 => Dof::Prescribed(Motion {
                base: self.f64()?,
                velocity: self.f64()?,
                amplitude: self.f64()?,
                frequency: self.f64()?,
                phase: self.f64()?,
            }),
            2 => {
                let constant = self.f64()?;
                let spring = match self.u8()? {
                    0 => None,
                    1 => Some(Spring {
                        k: self.f64()?,
                        anchor: self.f64()?,
                        velocity: self.f64()?,
                        t_ref: self.f64()?,
                    }),
                    t => return Err(Error::Snapshot(format!("unknown spring tag {t}"))),
                };
                let n = self.len(25)?;
                let mut pulses = Vec::with_capacity(n);
                for _ in 0..n {
                    let amplitude = self.f64()?;
                    let shape = match self.u8()? {
                        0 => PulseShape::Square,
                        1 => PulseShape::Raised { omega: self.f64()? },
                        t => return Err(Error::Snapshot(format!("unknown pulse tag {t}"))),
                    };
                    pulses.push(Pulse {
                        amplitude,
                        shape,
                        t_start: self.f64()?,
                        duration: self.f64()?,
                    });
                }
                Dof::Free(ForceLaw {
                    constant,
                    spring,
                    pulses,
                })
            }
            t => {
                return Err(Error::Snapshot(format!(
                    "unknown degree-of-freedom tag {t}"
                )))
            }
        })
    }
}

/// Serialise a state (use `Engine::export_state` so that the contact history is included).
pub fn to_bytes(s: &State) -> Vec<u8> {
    let mut w = W::default();
    let c = &s.config;
    for v in [c.lx, c.ly] {
        w.f64(v);
    }
    w.v3(c.gravity);
    w.contact(&c.grain_grain);
    w.contact(&c.grain_body);
    w.u8(LawKind::of(&c.grain_grain, &c.grain_body).tag());
    for v in [c.dt, c.skin] {
        w.f64(v);
    }
    w.u8(c.rotation as u8);
    w.u8(c.track_energy as u8);
    for v in [
        c.z_min,
        c.z_max,
        c.max_overlap,
        c.min_contact_steps,
        c.damping,
    ] {
        w.f64(v);
    }
    w.u8(c.scheme.tag());
    match c.z_relative_to {
        None => w.u8(0),
        Some((a, b)) => {
            w.u8(1);
            w.u64(a as u64);
            w.u64(b as u64);
        }
    }
    w.u64(c.seed);
    w.u64(s.n_grains as u64);
    for v in [&s.pos, &s.vel, &s.omega, &s.force, &s.torque] {
        w.v3s(v);
    }
    w.f64s(&s.radius);
    w.f64s(&s.mass);
    w.u64(s.image.len() as u64);
    for [a, b] in &s.image {
        w.u32(*a as u32);
        w.u32(*b as u32);
    }
    w.u64(s.bodies.len() as u64);
    for b in &s.bodies {
        w.u64(b.first as u64);
        w.v3s(&b.offsets);
        for v in [b.mass, b.inertia_z] {
            w.f64(v);
        }
        w.v3(b.pos);
        w.v3(b.vel);
        for v in [b.angle, b.omega_z] {
            w.f64(v);
        }
        b.dofs.iter().for_each(|d| w.dof(d));
        w.dof(&b.rot);
        w.v3(b.contact_force);
        w.f64(b.contact_torque_z);
        match &b.contact {
            None => w.u8(0),
            Some(p) => {
                w.u8(1);
                w.contact(p);
            }
        }
    }
    w.u64(s.contacts.len() as u64);
    for c in &s.contacts {
        w.u32(c.i);
        w.u32(c.j);
        w.v3(c.xi);
    }
    w.f64(s.time);
    w.u64(s.step);
    w.f64(s.work_in);
    w.f64(s.dissipated);
    w.f64(s.energy_start);
    w.u8(s.forces_valid as u8);

    let payload = w.0;
    let mut out = Vec::with_capacity(payload.len() + 28);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
    out
}

/// Read a state written by [`to_bytes`]; corrupted, truncated or foreign bytes give an error.
// One function (~155 lines, formatted): it reads the fields in the order `to_bytes` writes
// them, so that the two can be compared line by line.
pub fn from_bytes(bytes: &[u8]) -> Result<State> {
    if bytes.len() < 28 || &bytes[..8] != MAGIC {
        return Err(Error::Snapshot(
            "not a granfault snapshot (bad magic or too short)".into(),
        ));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if !(1..=FORMAT_VERSION).contains(&version) {
        return Err(Error::Snapshot(format!(
            "format version {version}, this granfault reads versions 1 to {FORMAT_VERSION}"
        )));
    }
    let v2 = version >= 2;
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    if bytes.len() != 20 + len + 8 {
        return Err(Error::Snapshot(format!(
            "truncated or padded: header says {} payload bytes, file has {}",
            len,
            bytes.len().saturating_sub(28)
        )));
    }
    let payload = &bytes[20..20 + len];
    let sum = u64::from_le_bytes(bytes[20 + len..].try_into().unwrap());
    if fnv1a(payload) != sum {
        return Err(Error::Snapshot(
            "checksum mismatch: the snapshot is corrupted".into(),
        ));
    }
    let mut r = R { b: payload, at: 0 };
    let lx = r.f64()?;
    let ly = r.f64()?;
    let gravity = r.v3()?;
    let mut grain_grain = r.contact(v2)?;
    let mut grain_body = r.contact(v2)?;
    let law = if v2 {
        let tag = r.u8()?;
        LawKind::from_tag(tag).ok_or_else(|| {
            Error::Snapshot(format!(
                "unknown contact law tag {tag}: this granfault knows Hooke–Silbert (0) and \
                 Hertz–Mindlin (1); read it with the granfault that wrote it"
            ))
        })?
    } else {
        LawKind::HookeSilbert
    };
    (grain_grain.law, grain_body.law) = (law, law);
    let dt = r.f64()?;
    let skin = r.f64()?;
    let rotation = r.u8()? != 0;
    let track_energy = r.u8()? != 0;
    let z_min = r.f64()?;
    let z_max = r.f64()?;
    let max_overlap = r.f64()?;
    let min_contact_steps = r.f64()?;
    let damping = if v2 { r.f64()? } else { 0.0 };
    let scheme = if version >= 3 {
        let tag = r.u8()?;
        Scheme::from_tag(tag).ok_or_else(|| {
            Error::Snapshot(format!(
                "unknown integration scheme tag {tag}: this granfault knows verlet (0) and \
                 onset (1); read it with the granfault that wrote it"
            ))
        })?
    } else {
        Scheme::Verlet
    };
    let z_relative_to = match r.u8()? {
        0 => None,
        1 => Some((r.u64()? as usize, r.u64()? as usize)),
        t => return Err(Error::Snapshot(format!("unknown bounds tag {t}"))),
    };
    let seed = r.u64()?;
    let config = Config {
        lx,
        ly,
        gravity,
        grain_grain,
        grain_body,
        dt,
        skin,
        rotation,
        track_energy,
        z_min,
        z_max,
        z_relative_to,
        max_overlap,
        min_contact_steps,
        damping,
        seed,
        scheme,
    };
    let n_grains = r.u64()? as usize;
    let pos = r.v3s()?;
    let vel = r.v3s()?;
    let omega = r.v3s()?;
    let force = r.v3s()?;
    let torque = r.v3s()?;
    let radius = r.f64s()?;
    let mass = r.f64s()?;
    let ni = r.len(8)?;
    let image = (0..ni)
        .map(|_| Ok([r.u32()? as i32, r.u32()? as i32]))
        .collect::<Result<Vec<_>>>()?;
    let nb = r.len(8)?;
    let mut bodies = Vec::with_capacity(nb);
    for _ in 0..nb {
        let first = r.u64()? as usize;
        let offsets = r.v3s()?;
        let mass = r.f64()?;
        let inertia_z = r.f64()?;
        let pos = r.v3()?;
        let vel = r.v3()?;
        let angle = r.f64()?;
        let omega_z = r.f64()?;
        let dofs = [r.dof()?, r.dof()?, r.dof()?];
        let rot = r.dof()?;
        let contact_force = r.v3()?;
        let contact_torque_z = r.f64()?;
        let contact = match if v2 { r.u8()? } else { 0 } {
            0 => None,
            1 => Some(ContactParams {
                law,
                ..r.contact(v2)?
            }),
            t => return Err(Error::Snapshot(format!("unknown body contact tag {t}"))),
        };
        bodies.push(Body {
            first,
            offsets,
            mass,
            inertia_z,
            pos,
            vel,
            angle,
            omega_z,
            dofs,
            rot,
            contact_force,
            contact_torque_z,
            contact,
        });
    }
    let nc = r.len(32)?;
    let contacts = (0..nc)
        .map(|_| {
            Ok(ContactRecord {
                i: r.u32()?,
                j: r.u32()?,
                xi: r.v3()?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let time = r.f64()?;
    let step = r.u64()?;
    let work_in = r.f64()?;
    let dissipated = r.f64()?;
    let energy_start = r.f64()?;
    let forces_valid = r.u8()? != 0;
    if r.at != payload.len() {
        return Err(Error::Snapshot("trailing bytes in payload".into()));
    }
    let s = State {
        config,
        n_grains,
        pos,
        vel,
        omega,
        force,
        torque,
        radius,
        mass,
        image,
        bodies,
        contacts,
        time,
        step,
        work_in,
        dissipated,
        energy_start,
        forces_valid,
    };
    crate::validate::validate_state(&s)
        .map_err(|e| Error::Snapshot(format!("decoded state is invalid: {e}")))?;
    if s.contacts
        .iter()
        .any(|c| c.i >= c.j || c.j as usize >= s.n_spheres())
    {
        return Err(Error::Snapshot(
            "contact history names spheres that do not exist".into(),
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builder::Builder;

    /// A small state with the onset scheme (its books opened, so that it equals itself: no NaN).
    fn state() -> State {
        let mut cfg = Config::new(4.0, 4.0);
        cfg.dt = 1e-3;
        cfg.scheme = Scheme::Onset;
        let mut b = Builder::new(cfg);
        b.grain(Vec3::new(1.0, 1.0, 1.0), Vec3::new(0.1, 0.0, 0.0), 0.5, 1.0);
        b.grain(Vec3::new(2.2, 1.0, 1.0), Vec3::ZERO, 0.5, 1.0);
        let mut s = b.build().unwrap();
        s.energy_start = 0.0;
        s
    }

    /// Format 3 keeps the scheme; a format 2 snapshot (the same payload without the scheme's
    /// tag) reads as velocity Verlet and otherwise the same state; an unknown tag is refused.
    #[test]
    fn the_scheme_is_kept_and_older_formats_read_as_verlet() {
        let s = state();
        let bytes = to_bytes(&s);
        assert_eq!(from_bytes(&bytes).unwrap(), s);
        // the tag's offset in the payload: lx, ly, gravity, two classes of six numbers, the law's
        // tag, dt, skin, two flags, five numbers
        let at = 8 * 2 + 24 + 2 * 48 + 1 + 16 + 2 + 40;
        let payload = &bytes[20..bytes.len() - 8];
        assert_eq!(payload[at], Scheme::Onset.tag());
        let with = |version: u32, payload: &[u8]| {
            let mut out = MAGIC.to_vec();
            out.extend_from_slice(&version.to_le_bytes());
            out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
            out.extend_from_slice(payload);
            out.extend_from_slice(&fnv1a(payload).to_le_bytes());
            out
        };
        let mut v2 = payload.to_vec();
        v2.remove(at);
        let old = from_bytes(&with(2, &v2)).unwrap();
        assert_eq!(old.config.scheme, Scheme::Verlet);
        let mut back = old.clone();
        back.config.scheme = Scheme::Onset;
        assert_eq!(back, s);
        let mut unknown = payload.to_vec();
        unknown[at] = 9;
        let err = from_bytes(&with(3, &unknown)).unwrap_err().to_string();
        assert!(err.contains("scheme tag 9"), "{err}");
    }
}
