//! Structure-of-arrays lanes of touching pairs: what a law's lane form ([`super::Law::lanes`])
//! reads — pair geometry (separation, |d|², radii), relative velocity, spins, springs and the
//! effective mass, filled by the force pass's screens and gathers — and what it writes (forces,
//! torques, springs, the overlap statistic, the sliding flags). One straight loop over them
//! without branches is turned into SIMD by the compiler (4 pairs per instruction with AVX2).

use super::PairOut;
use crate::math::Vec3;

/// Lanes a block of foreign rows fills before it is evaluated.
pub(crate) const LANES: usize = 32;
/// Room of the arrays. A range's block takes whole rows while their listed pairs (all kinds)
/// add up to at most this, about 40 touching lanes on a dense packing (96 measured 6 % faster
/// than 64 on 1 thread, 10 % on 2; 128 no faster); a foreign block stops once [`LANES`] are
/// filled, taking a row only if its foreign pairs fit in what is left.
pub(crate) const CAP: usize = 96;
const _: () = assert!(
    CAP.is_multiple_of(8),
    "the law's loop runs over whole groups of 8 lanes"
);

/// Inputs and outputs of up to [`CAP`] touching pairs (pair order), and the rows they came from.
#[derive(Debug)]
pub(crate) struct Lanes {
    pub n: usize,
    /// Pair id, first and second sphere.
    pub p: [u32; CAP],
    pub i: [u32; CAP],
    pub j: [u32; CAP],
    // inputs: separation d = r_i − r_j (minimum image) and |d|²
    pub dx: [f64; CAP],
    pub dy: [f64; CAP],
    pub dz: [f64; CAP],
    pub r2: [f64; CAP],
    /// R_i, R_j.
    pub ri: [f64; CAP],
    pub rj: [f64; CAP],
    /// v_i − v_j.
    pub vx: [f64; CAP],
    pub vy: [f64; CAP],
    pub vz: [f64; CAP],
    /// ω_i, ω_j (not read without rotations).
    pub oix: [f64; CAP],
    pub oiy: [f64; CAP],
    pub oiz: [f64; CAP],
    pub ojx: [f64; CAP],
    pub ojy: [f64; CAP],
    pub ojz: [f64; CAP],
    /// m_eff.
    pub meff: [f64; CAP],
    /// The tangential spring before the step; after it, in place.
    pub sx: [f64; CAP],
    pub sy: [f64; CAP],
    pub sz: [f64; CAP],
    // outputs: force on i, −n × F_t, δ/2, energy dissipated
    pub fx: [f64; CAP],
    pub fy: [f64; CAP],
    pub fz: [f64; CAP],
    pub ax: [f64; CAP],
    pub ay: [f64; CAP],
    pub az: [f64; CAP],
    pub half_delta: [f64; CAP],
    pub dissipated: [f64; CAP],
    /// The torques on i and on j, (R − δ/2) (−n × F_t) for each (with friction).
    pub tix: [f64; CAP],
    pub tiy: [f64; CAP],
    pub tiz: [f64; CAP],
    pub tjx: [f64; CAP],
    pub tjy: [f64; CAP],
    pub tjz: [f64; CAP],
    /// δ / min(d_i, d_j), the overlap statistic, as δ · 0.5 / min(R_i, R_j).
    pub ov: [f64; CAP],
    /// 1 where the Coulomb cap is active, else 0 (a float, so that the loop vectorises).
    pub sliding: [f64; CAP],
    /// The last evaluation applied the cap itself (else sliding lanes await the scalar law).
    pub capped: bool,
}

impl Lanes {
    /// How many of the lanes slide.
    pub(crate) fn n_sliding(&self) -> usize {
        self.sliding[..self.n.min(CAP)]
            .iter()
            .filter(|&&x| x > 0.5)
            .count()
    }

    /// Lane k's output as the scalar law gives it.
    #[inline(always)]
    pub(crate) fn out(&self, k: usize) -> PairOut {
        PairOut {
            force: Vec3::new(self.fx[k], self.fy[k], self.fz[k]),
            torque_arm: Vec3::new(self.ax[k], self.ay[k], self.az[k]),
            half_delta: self.half_delta[k],
            dissipated: self.dissipated[k],
        }
    }

    pub(crate) fn new() -> Box<Lanes> {
        let z = [0.0; CAP];
        let u = [0u32; CAP];
        Box::new(Lanes {
            n: 0,
            p: u,
            i: u,
            j: u,
            dx: z,
            dy: z,
            dz: z,
            r2: z,
            ri: z,
            rj: z,
            vx: z,
            vy: z,
            vz: z,
            oix: z,
            oiy: z,
            oiz: z,
            ojx: z,
            ojy: z,
            ojz: z,
            meff: z,
            sx: z,
            sy: z,
            sz: z,
            fx: z,
            fy: z,
            fz: z,
            ax: z,
            ay: z,
            az: z,
            half_delta: z,
            dissipated: z,
            tix: z,
            tiy: z,
            tiz: z,
            tjx: z,
            tjy: z,
            tjz: z,
            ov: z,
            sliding: z,
            capped: false,
        })
    }
}

/// The width of the lane forms' vectors in the force pass: 4 f64, one AVX2 register.
pub(crate) const LANE_WIDTH: usize = 4;

/// The lanes a lane form evaluates for `n` touching pairs: up to a whole number of vectors of
/// `width` lanes ([`LANE_WIDTH`] in the force pass), so that the loop needs no scalar remainder (which
/// cost as much per lane as the vector body per four lanes: 15 % of the law). The lanes past
/// `n` hold what an earlier block left there (or zeros): they give junk that nothing reads.
#[inline(always)]
pub(crate) fn whole_vectors(n: usize, width: usize) -> usize {
    // CAP is a multiple of 8 and `width` 4 or 8, so this is a multiple of 4; the mask says so
    // to the compiler (no remainder loop)
    n.min(CAP).next_multiple_of(width).min(CAP) & !3
}
