//! Piecewise-analytic references for the work-precision study (model A).
//!
//! [`stick_slip_reference`]: no vibration, the tangential motion through the Coulomb resets.
//! [`bouncing_reference`]: the normal motion on the vibrating plate through contact on/off.
//!
//! With A = 0 and the block started at its static overlap mg/k_n with ż = 0, z stays put and the
//! normal force is N = mg. Between two Coulomb resets (anchor x_a = x at the last reset, F = x − x_a)
//! Eq. 3.3 is the linear ODE
//!
//!   m ẍ + γ_t ẋ + (k_d + k_t) x = k_d V_d t + k_t x_a,
//!
//! solved in closed form: x = p t + q + e^{−βτ}(C₁ cos ω_d τ + C₂ sin ω_d τ), p = k_d V_d/K,
//! q = (k_t x_a − γ_t p)/K, K = k_d + k_t, β = γ_t/2m, ω_d = sqrt(K/m − β²), τ = t − t_s. The next
//! reset is the first τ > 0 with |x − x_a| = μ_s m g / k_t, found by scanning at 1/400 of the
//! period and bisecting to machine precision. The only errors are those of the root and of
//! floating point (≈ 1e-13 here), so this is the exact solution for the work-precision table.
use super::error::{invalid, Result};
use super::params::{BlockParams, Model};

/// The reference at the requested times.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub f_shear: Vec<f64>,
    /// Times of all Coulomb resets up to the last requested time.
    pub reset_times: Vec<f64>,
}

/// One segment between resets.
struct Segment {
    ts: f64,
    xa: f64,
    p: f64,
    q: f64,
    u0: f64,
    c2: f64,
    beta: f64,
    wd: f64,
}

impl Segment {
    fn new(bp: &BlockParams, ts: f64, xs: f64, vs: f64) -> Segment {
        let k = bp.k_d + bp.k_t;
        let p = bp.k_d * bp.v_d / k;
        let q = (bp.k_t * xs - bp.gamma_t * p) / k;
        let beta = bp.gamma_t / (2.0 * bp.mass);
        let wd = (k / bp.mass - beta * beta).sqrt();
        let u0 = xs - (p * ts + q);
        let c2 = (vs - p + beta * u0) / wd;
        Segment {
            ts,
            xa: xs,
            p,
            q,
            u0,
            c2,
            beta,
            wd,
        }
    }

    /// (x, v) at absolute time t.
    fn eval(&self, t: f64) -> (f64, f64) {
        let tau = t - self.ts;
        let e = (-self.beta * tau).exp();
        let (s, c) = (self.wd * tau).sin_cos();
        let u = e * (self.u0 * c + self.c2 * s);
        let du = e
            * ((-self.beta * self.u0 + self.wd * self.c2) * c
                + (-self.beta * self.c2 - self.wd * self.u0) * s);
        (self.p * t + self.q + u, self.p + du)
    }

    /// Coulomb margin F_c − |x − x_a| (reset where it reaches 0).
    fn margin(&self, t: f64, f_c: f64) -> f64 {
        f_c - (self.eval(t).0 - self.xa).abs()
    }

    /// First reset time after ts (the segment always ends: the drive keeps loading the spring).
    fn next_reset(&self, f_c: f64) -> f64 {
        let dtau = 2.0 * std::f64::consts::PI / self.wd / 400.0;
        let mut a = self.ts;
        loop {
            let b = a + dtau;
            if self.margin(b, f_c) <= 0.0 {
                let (mut lo, mut hi) = (a, b);
                while hi - lo > 4.0 * f64::EPSILON * hi.abs().max(1.0) {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if self.margin(mid, f_c) <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return hi;
            }
            a = b;
        }
    }
}

/// The exact solution of model A without vibration at the (ascending, ≥ 0) times `t`.
///
/// Requires model A, amp = 0, μ_s > 0 and an underdamped tangential oscillator
/// (γ_t < 2 sqrt(m (k_d + k_t))).
pub fn stick_slip_reference(bp: &BlockParams, t: &[f64]) -> Result<Reference> {
    bp.validate()?;
    if bp.model != Model::A {
        return Err(invalid(
            "model",
            bp.model.name(),
            "the analytic reference exists for model A only",
        ));
    }
    if bp.amp != 0.0 {
        return Err(invalid(
            "amp",
            bp.amp,
            "the analytic reference is for the unvibrated block: set amp = 0",
        ));
    }
    if bp.mu_s <= 0.0 {
        return Err(invalid(
            "mu_s",
            bp.mu_s,
            "the reference needs friction: use mu_s > 0",
        ));
    }
    let crit = 2.0 * (bp.mass * (bp.k_d + bp.k_t)).sqrt();
    if bp.gamma_t >= crit {
        return Err(invalid(
            "gamma_t",
            bp.gamma_t,
            format!("the reference needs gamma_t < {crit} (underdamped)"),
        ));
    }
    for (i, &ti) in t.iter().enumerate() {
        if !(ti.is_finite() && ti >= 0.0) || (i > 0 && ti < t[i - 1]) {
            return Err(invalid("t", ti, "times must be finite, >= 0 and ascending"));
        }
    }
    let f_c = bp.mu_s * bp.mass * bp.g / bp.k_t;
    let mut seg = Segment::new(bp, 0.0, 0.0, 0.0);
    let mut t_next = seg.next_reset(f_c);
    let mut out = Reference {
        t: t.to_vec(),
        x: Vec::with_capacity(t.len()),
        v: Vec::with_capacity(t.len()),
        f_shear: Vec::with_capacity(t.len()),
        reset_times: Vec::new(),
    };
    for &ti in t {
        while t_next <= ti {
            out.reset_times.push(t_next);
            let (x, v) = seg.eval(t_next);
            seg = Segment::new(bp, t_next, x, v);
            t_next = seg.next_reset(f_c);
        }
        let (x, v) = seg.eval(ti);
        out.x.push(x);
        out.v.push(v);
        out.f_shear.push(x - seg.xa);
    }
    Ok(out)
}

/// Normal motion of model A on the vibrating plate at the requested times.
#[derive(Clone, Debug, PartialEq)]
pub struct BouncingReference {
    pub t: Vec<f64>,
    pub z: Vec<f64>,
    pub w: Vec<f64>,
    /// Times of contact start (δ becomes > 0) and end (δ becomes ≤ 0).
    pub touchdown_times: Vec<f64>,
    pub liftoff_times: Vec<f64>,
}

/// One piece of the normal motion: in contact (linear oscillator driven by the plate) or in flight
/// (parabola).
enum Piece {
    Contact {
        t0: f64,
        c1: f64,
        c2: f64,
        beta: f64,
        wd: f64,
        b1: f64,
        b2: f64,
        zs: f64,
        omega: f64,
    },
    Flight {
        t0: f64,
        z0: f64,
        w0: f64,
        g: f64,
    },
}

impl Piece {
    /// In contact, m z̈ + γ_n ż + k_n z = k_n Z_p + γ_n Ż_p − m g with Z_p = A sin ωt:
    /// z = −mg/k_n + B₁ sin ωt + B₂ cos ωt + e^{−βτ}(C₁ cos ω_d τ + C₂ sin ω_d τ).
    fn contact(bp: &BlockParams, t0: f64, z0: f64, w0: f64) -> Piece {
        let omega = bp.omega();
        let (k, g, m) = (bp.k_n, bp.gamma_n, bp.mass);
        let a = k - m * omega * omega;
        let b = g * omega;
        let d = a * a + b * b;
        let (fa, fb) = (k * bp.amp, g * bp.amp * omega);
        let b1 = (a * fa + b * fb) / d;
        let b2 = (-b * fa + a * fb) / d;
        let zs = -m * bp.g / k;
        let beta = g / (2.0 * m);
        let wd = (k / m - beta * beta).sqrt();
        let (s, c) = (omega * t0).sin_cos();
        let zp0 = zs + b1 * s + b2 * c;
        let wp0 = omega * (b1 * c - b2 * s);
        let c1 = z0 - zp0;
        let c2 = (w0 - wp0 + beta * c1) / wd;
        Piece::Contact {
            t0,
            c1,
            c2,
            beta,
            wd,
            b1,
            b2,
            zs,
            omega,
        }
    }

    fn eval(&self, t: f64) -> (f64, f64) {
        match *self {
            Piece::Contact {
                t0,
                c1,
                c2,
                beta,
                wd,
                b1,
                b2,
                zs,
                omega,
            } => {
                let tau = t - t0;
                let e = (-beta * tau).exp();
                let (sd, cd) = (wd * tau).sin_cos();
                let (s, c) = (omega * t).sin_cos();
                let z = zs + b1 * s + b2 * c + e * (c1 * cd + c2 * sd);
                let w = omega * (b1 * c - b2 * s)
                    + e * ((-beta * c1 + wd * c2) * cd + (-beta * c2 - wd * c1) * sd);
                (z, w)
            }
            Piece::Flight { t0, z0, w0, g } => {
                let tau = t - t0;
                (z0 + w0 * tau - 0.5 * g * tau * tau, w0 - g * tau)
            }
        }
    }
}

/// The exact normal motion z(t) of model A (any V_d: z does not depend on x) started at rest on
/// the plate (static overlap, moving with it, as [`super::model::Rhs::initial_state`]), at the
/// ascending times `t`. Contact is Θ(δ), δ = A sin ωt − z; its starts and ends are found by
/// scanning at 1/400 of the shorter of the contact and vibration periods and bisecting to
/// machine precision. Requires an underdamped contact (γ_n < 2 sqrt(m k_n)).
// One function (~100 lines, formatted): the scan for contact starts and ends and the
// bisections share the state of the integration between them.
pub fn bouncing_reference(bp: &BlockParams, t: &[f64]) -> Result<BouncingReference> {
    bp.validate()?;
    if bp.model != Model::A {
        return Err(invalid(
            "model",
            bp.model.name(),
            "the bouncing reference exists for model A only",
        ));
    }
    let crit = 2.0 * (bp.mass * bp.k_n).sqrt();
    if bp.gamma_n >= crit {
        return Err(invalid(
            "gamma_n",
            bp.gamma_n,
            format!("the reference needs gamma_n < {crit} (underdamped)"),
        ));
    }
    for (i, &ti) in t.iter().enumerate() {
        if !(ti.is_finite() && ti >= 0.0) || (i > 0 && ti < t[i - 1]) {
            return Err(invalid("t", ti, "times must be finite, >= 0 and ascending"));
        }
    }
    let omega = bp.omega();
    let plate = |tt: f64| bp.amp * (omega * tt).sin();
    let dtau = (2.0 * std::f64::consts::PI / omega)
        .min(2.0 * std::f64::consts::PI * (bp.mass / bp.k_n).sqrt())
        / 400.0;
    let mut out = BouncingReference {
        t: t.to_vec(),
        z: Vec::with_capacity(t.len()),
        w: Vec::with_capacity(t.len()),
        touchdown_times: Vec::new(),
        liftoff_times: Vec::new(),
    };
    let t_last = t.last().copied().unwrap_or(0.0);
    // Build the pieces up to the last requested time.
    let mut pieces: Vec<(f64, Piece)> = vec![(
        0.0,
        Piece::contact(bp, 0.0, -bp.mass * bp.g / bp.k_n, bp.amp * omega),
    )];
    let mut in_contact = true;
    loop {
        let (start, piece) = pieces.last().unwrap();
        let start = *start;
        // Event function, "stay while ≥ 0": δ in contact, −δ in flight.
        let gfun = |tt: f64| {
            let d = plate(tt) - piece.eval(tt).0;
            if in_contact {
                d
            } else {
                -d
            }
        };
        let mut a = start;
        let mut end = None;
        while a < t_last {
            let b = a + dtau;
            if gfun(b) < 0.0 {
                let (mut lo, mut hi) = (a, b);
                loop {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if gfun(mid) < 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                end = Some(hi);
                break;
            }
            a = b;
        }
        let Some(te) = end else { break };
        let (z, w) = piece.eval(te);
        let next = if in_contact {
            out.liftoff_times.push(te);
            Piece::Flight {
                t0: te,
                z0: z,
                w0: w,
                g: bp.g,
            }
        } else {
            out.touchdown_times.push(te);
            Piece::contact(bp, te, z, w)
        };
        in_contact = !in_contact;
        pieces.push((te, next));
    }
    let mut k = 0;
    for &ti in t {
        while k + 1 < pieces.len() && pieces[k + 1].0 <= ti {
            k += 1;
        }
        let (z, w) = pieces[k].1.eval(ti);
        out.z.push(z);
        out.w.push(w);
    }
    Ok(out)
}
