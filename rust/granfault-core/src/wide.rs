//! AVX-512 versions of the two loops that fill the lanes ([`crate::lanes`]) in the force pass:
//! screening a span of listed pairs (eight at a time: both members' positions and radii by
//! gathers, the touching pairs kept by compress-stores, the springs of the others cleared by a
//! masked store), and gathering the touching pairs' velocities, spins and springs.
//!
//! Every lane receives exactly what the scalar loops of [`crate::forces`] give it — the same
//! IEEE operations in the same order (minimum image by selects, |d|² as (x² + y²) + z², the
//! effective mass as 1/(1/m_i + 1/m_j)) — so the choice changes no bit (unit tests below, and
//! the state fingerprints of `tests/isa.rs`). Used when [`crate::isa::isa`] is AVX-512; the
//! indices must fit an `i32` times 3 (checked by [`fits`]).

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use crate::lanes::Lanes;
use crate::math::Vec3;

/// What a span screen reads: the half list and the spheres.
pub(crate) struct SpanInput<'a> {
    pub nbr: &'a [u32],
    pub first: &'a [u32],
    pub pos: &'a [Vec3],
    pub radius: &'a [f64],
    /// R when every sphere has it (read by the AVX2 screen only).
    pub uniform_radius: Option<f64>,
    pub lx: f64,
    pub ly: f64,
}

/// Whether sphere and pair indices stay within the gathers' 32-bit offsets (3 per `Vec3`).
pub(crate) fn fits(n_spheres: usize, n_pairs: usize) -> bool {
    n_spheres.max(n_pairs) < (i32::MAX as usize) / 3
}

/// Per 8-bit mask, the 24-bit mask with each bit repeated three times (the x, y, z of a `Vec3`).
const fn triple_table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut m = 0;
    while m < 256 {
        let mut k = 0;
        while k < 8 {
            if m & (1 << k) != 0 {
                t[m] |= 0b111 << (3 * k);
            }
            k += 1;
        }
        m += 1;
    }
    t
}
static TRIPLE: [u32; 256] = triple_table();

/// The mask of the first `rem` of 8 lanes.
#[inline(always)]
fn head_mask(rem: usize) -> u8 {
    if rem >= 8 {
        0xff
    } else {
        ((1u32 << rem) - 1) as u8
    }
}

/// 3 × the indices: the offsets (in doubles) of their `Vec3`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn times3(x: __m256i) -> __m256i {
    _mm256_add_epi32(_mm256_slli_epi32::<1>(x), x)
}

/// Minimum image as in [`crate::math::min_image`], with per-lane box lengths `l`: d − l where
/// d > l/2, d + l where d < −l/2 (∞ leaves a lane as it is).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn min_image(d: __m512d, l: __m512d) -> __m512d {
    let half = _mm512_mul_pd(_mm512_set1_pd(0.5), l);
    let up = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, half);
    let down = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d, _mm512_mul_pd(_mm512_set1_pd(-0.5), l));
    let r = _mm512_mask_add_pd(d, down, d, l);
    _mm512_mask_sub_pd(r, up, d, l)
}

/// Screen the listed pairs `p0..p1` (whole rows): append the touching ones whose second member
/// is below `limit` (the range's own grains) to `out` — pair id, members, separation, |d|²,
/// radii — and clear the springs (`xi` from pair `base`; untouched without friction `F`) of
/// every pair of the span that does not touch.
///
/// # Safety
/// The CPU has AVX-512 F/VL/DQ; `out` has room for `p1 − p0` more lanes; every index is in
/// bounds and [`fits`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq")]
pub(crate) unsafe fn screen_span<const F: bool>(s: &SpanInput, (p0, p1): (usize, usize), limit: u32, xi: &mut [Vec3], base: usize, out: &mut Lanes) {
    debug_assert!(out.n + (p1 - p0) <= out.p.len());
    debug_assert!(!F || p1 - base <= xi.len());
    let zero = _mm512_setzero_pd();
    let pb = s.pos.as_ptr() as *const f64;
    let rb = s.radius.as_ptr();
    let lim = _mm256_set1_epi32(limit as i32);
    let (lx, ly) = (_mm512_set1_pd(s.lx), _mm512_set1_pd(s.ly));
    let step = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut n = out.n;
    let mut p = p0;
    while p < p1 {
        let m = head_mask(p1 - p);
        let jv = _mm256_maskz_loadu_epi32(m, s.nbr.as_ptr().add(p) as *const i32);
        let iv = _mm256_maskz_loadu_epi32(m, s.first.as_ptr().add(p) as *const i32);
        let (i3, j3) = (times3(iv), times3(jv));
        let g = |idx: __m256i, c: usize| _mm512_mask_i32gather_pd::<8>(zero, m, idx, pb.add(c));
        let dx = min_image(_mm512_sub_pd(g(i3, 0), g(j3, 0)), lx);
        let dy = min_image(_mm512_sub_pd(g(i3, 1), g(j3, 1)), ly);
        let dz = _mm512_sub_pd(g(i3, 2), g(j3, 2));
        let ri = _mm512_mask_i32gather_pd::<8>(zero, m, iv, rb);
        let rj = _mm512_mask_i32gather_pd::<8>(zero, m, jv, rb);
        let r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
        let rs = _mm512_add_pd(ri, rj);
        let touching = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, r2, _mm512_mul_pd(rs, rs));
        let keep = touching & _mm256_mask_cmplt_epu32_mask(m, jv, lim);
        let pv = _mm256_add_epi32(_mm256_set1_epi32(p as i32), step);
        _mm256_mask_compressstoreu_epi32(out.p.as_mut_ptr().add(n) as *mut i32, keep, pv);
        _mm256_mask_compressstoreu_epi32(out.i.as_mut_ptr().add(n) as *mut i32, keep, iv);
        _mm256_mask_compressstoreu_epi32(out.j.as_mut_ptr().add(n) as *mut i32, keep, jv);
        _mm512_mask_compressstoreu_pd(out.dx.as_mut_ptr().add(n), keep, dx);
        _mm512_mask_compressstoreu_pd(out.dy.as_mut_ptr().add(n), keep, dy);
        _mm512_mask_compressstoreu_pd(out.dz.as_mut_ptr().add(n), keep, dz);
        _mm512_mask_compressstoreu_pd(out.r2.as_mut_ptr().add(n), keep, r2);
        _mm512_mask_compressstoreu_pd(out.ri.as_mut_ptr().add(n), keep, ri);
        _mm512_mask_compressstoreu_pd(out.rj.as_mut_ptr().add(n), keep, rj);
        n += keep.count_ones() as usize;
        if F {
            let clear = TRIPLE[(m & !touching) as usize];
            if clear != 0 {
                let x = xi.as_mut_ptr().add(p - base) as *mut f64;
                _mm512_mask_storeu_pd(x, clear as u8, zero);
                _mm512_mask_storeu_pd(x.add(8), (clear >> 8) as u8, zero);
                _mm512_mask_storeu_pd(x.add(16), (clear >> 16) as u8, zero);
            }
        }
        p += 8;
    }
    out.n = n;
}

/// The lanes' velocities v_i − v_j, spins (with rotations `R`), springs (with friction `F`,
/// `xi` from pair `base`) and effective masses, as `forces::gather` sets them; `v`, `o` hold
/// the spheres from index `a`. `uniform`: (m_eff, dashpot) of every pair, else from `inv_m`
/// with the dashpot `damp` · sqrt(k_n m_eff).
///
/// # Safety
/// The CPU has AVX-512 F/VL/DQ; every index is in bounds and [`fits`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq")]
pub(crate) unsafe fn gather<const F: bool, const R: bool>(
    l: &mut Lanes,
    (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]),
    a: usize,
    base: usize,
    uniform: Option<(f64, f64)>,
    (inv_m, damp, kn): (&[f64], f64, f64),
) {
    let zero = _mm512_setzero_pd();
    let (vb, ob, xb) = (v.as_ptr() as *const f64, o.as_ptr() as *const f64, xi.as_ptr() as *const f64);
    let (av, bv) = (_mm256_set1_epi32(a as i32), _mm256_set1_epi32(base as i32));
    let mut q = 0;
    while q < l.n {
        let m = head_mask(l.n - q);
        let iv = _mm256_maskz_loadu_epi32(m, l.i.as_ptr().add(q) as *const i32);
        let jv = _mm256_maskz_loadu_epi32(m, l.j.as_ptr().add(q) as *const i32);
        let (ia, ja) = (times3(_mm256_sub_epi32(iv, av)), times3(_mm256_sub_epi32(jv, av)));
        let g = |b: *const f64, idx: __m256i, c: usize| _mm512_mask_i32gather_pd::<8>(zero, m, idx, b.add(c));
        let st = |dst: &mut [f64; crate::lanes::CAP], x: __m512d| _mm512_mask_storeu_pd(dst.as_mut_ptr().add(q), m, x);
        st(&mut l.vx, _mm512_sub_pd(g(vb, ia, 0), g(vb, ja, 0)));
        st(&mut l.vy, _mm512_sub_pd(g(vb, ia, 1), g(vb, ja, 1)));
        st(&mut l.vz, _mm512_sub_pd(g(vb, ia, 2), g(vb, ja, 2)));
        if R {
            st(&mut l.oix, g(ob, ia, 0));
            st(&mut l.oiy, g(ob, ia, 1));
            st(&mut l.oiz, g(ob, ia, 2));
            st(&mut l.ojx, g(ob, ja, 0));
            st(&mut l.ojy, g(ob, ja, 1));
            st(&mut l.ojz, g(ob, ja, 2));
        }
        if F {
            let pv = _mm256_maskz_loadu_epi32(m, l.p.as_ptr().add(q) as *const i32);
            let pa = times3(_mm256_sub_epi32(pv, bv));
            st(&mut l.sx, g(xb, pa, 0));
            st(&mut l.sy, g(xb, pa, 1));
            st(&mut l.sz, g(xb, pa, 2));
        }
        let (meff, dash) = match uniform {
            Some((me, da)) => (_mm512_set1_pd(me), _mm512_set1_pd(da)),
            None => {
                let mi = _mm512_mask_i32gather_pd::<8>(zero, m, iv, inv_m.as_ptr());
                let mj = _mm512_mask_i32gather_pd::<8>(zero, m, jv, inv_m.as_ptr());
                let me = _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_add_pd(mi, mj));
                (me, _mm512_mul_pd(_mm512_set1_pd(damp), _mm512_sqrt_pd(_mm512_mul_pd(_mm512_set1_pd(kn), me))))
            }
        };
        st(&mut l.meff, meff);
        st(&mut l.dashpot, dash);
        q += 8;
    }
}

/// Lane `k` of register `r` of 8 consecutive `Vec3` (24 doubles, 3 registers): (the sphere,
/// its component 0 = x, 1 = y, 2 = z).
const fn lane(r: usize, k: usize) -> (usize, usize) {
    ((8 * r + k) / 3, (8 * r + k) % 3)
}

/// [`DriftConsts::grain`](crate::drift::DriftConsts::grain) over 8 grains at a time, the
/// `Vec3` arrays kept interleaved (each step is per component, so a register of 8 doubles
/// holds mixed components): per-grain factors are spread to their three components by
/// permutes, the wrap and the minimum image use per-lane box lengths (∞ for z: never
/// wrapped), |d|² takes the x, y and z of each grain out by permutes, in the scalar order
/// (x² + y²) + z². Returns the largest squared displacement since the last list build (∞
/// without `ref_pos`), as the scalar loop.
///
/// # Safety
/// The CPU has AVX-512 F/VL/DQ; `k`'s arrays hold every grain of the share, whose slices (and
/// `from`, if any) have one entry per grain.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq")]
pub(crate) unsafe fn drift<const R: bool>(k: &crate::drift::DriftConsts, share: crate::drift::DriftJob) -> f64 {
    let crate::drift::DriftJob { base, x, from, f: force, t: torque, v, o, img } = share;
    let n = x.len();
    let xp = x.as_mut_ptr() as *mut f64;
    let src = from.map_or(xp as *const f64, |s| s.as_ptr() as *const f64);
    // per register: each lane's box length (∞ for z), the lanes of x and y (z is not periodic),
    // the grain of each lane (to spread per-grain factors)
    let (mut box_len, mut periodic, mut spread) = ([_mm512_setzero_pd(); 3], [0u8; 3], [_mm512_setzero_si512(); 3]);
    for r in 0..3 {
        let (mut len, mut grain) = ([0.0f64; 8], [0i64; 8]);
        for q in 0..8 {
            let (g, c) = lane(r, q);
            len[q] = [k.lx, k.ly, f64::INFINITY][c];
            grain[q] = g as i64;
            periodic[r] |= ((c < 2) as u8) << q;
        }
        (box_len[r], spread[r]) = (_mm512_loadu_pd(len.as_ptr()), _mm512_loadu_epi64(grain.as_ptr()));
    }
    // component c of grains 0..8 out of the three registers: element 3q + c, from the first two
    // below 16 (two-source permute), else from the third
    let picks: [(__m512i, __m512i, u8); 3] = std::array::from_fn(|c| {
        let (mut lo, mut hi, mut third) = ([0i64; 8], [0i64; 8], 0u8);
        for q in 0..8 {
            let e = 3 * q + c;
            if e < 16 {
                lo[q] = e as i64;
            } else {
                hi[q] = (e - 16) as i64;
                third |= 1 << q;
            }
        }
        (_mm512_loadu_epi64(lo.as_ptr()), _mm512_loadu_epi64(hi.as_ptr()), third)
    });
    let (h, dt) = (_mm512_set1_pd(k.h), _mm512_set1_pd(k.dt));
    let zero = _mm512_setzero_pd();
    let mut acc = zero;
    let mut g = 0;
    while g < n {
        let m = head_mask(n - g);
        let lanes = TRIPLE[m as usize];
        let mr = [lanes as u8, (lanes >> 8) as u8, (lanes >> 16) as u8];
        let at = |s: &[Vec3], r: usize| (s.as_ptr().add(g) as *const f64).add(8 * r);
        let at_mut = |s: &mut [Vec3], r: usize| (s.as_mut_ptr().add(g) as *mut f64).add(8 * r);
        let im = _mm512_mul_pd(h, _mm512_maskz_loadu_pd(m, k.inv_mass.as_ptr().add(base + g)));
        let ii = if R { _mm512_mul_pd(h, _mm512_maskz_loadu_pd(m, k.inv_inertia.as_ptr().add(base + g))) } else { zero };
        let (mut up, mut down) = (0u32, 0u32);
        let mut d2 = [zero; 3];
        for r in 0..3 {
            let vr = _mm512_maskz_loadu_pd(mr[r], at(v, r));
            let fr = _mm512_maskz_loadu_pd(mr[r], at(force, r));
            let vr = _mm512_add_pd(vr, _mm512_mul_pd(fr, _mm512_permutexvar_pd(spread[r], im)));
            _mm512_mask_storeu_pd(at_mut(v, r), mr[r], vr);
            if R {
                let or = _mm512_maskz_loadu_pd(mr[r], at(o, r));
                let tr = _mm512_maskz_loadu_pd(mr[r], at(torque, r));
                let or = _mm512_add_pd(or, _mm512_mul_pd(tr, _mm512_permutexvar_pd(spread[r], ii)));
                _mm512_mask_storeu_pd(at_mut(o, r), mr[r], or);
            }
            let xr = _mm512_add_pd(_mm512_maskz_loadu_pd(mr[r], src.add(3 * g + 8 * r)), _mm512_mul_pd(vr, dt));
            // wrap: x − l where x ≥ l, else x + l where x < 0 (x and y lanes)
            let u = _mm512_mask_cmp_pd_mask::<_CMP_GE_OQ>(mr[r] & periodic[r], xr, box_len[r]);
            let dn = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(mr[r] & periodic[r] & !u, xr, zero);
            let xr = _mm512_mask_sub_pd(xr, u, xr, box_len[r]);
            let xr = _mm512_mask_add_pd(xr, dn, xr, box_len[r]);
            _mm512_mask_storeu_pd(xp.add(3 * g + 8 * r), mr[r], xr);
            up |= (u as u32) << (8 * r);
            down |= (dn as u32) << (8 * r);
            if let Some(refp) = k.ref_pos {
                let d = _mm512_sub_pd(xr, _mm512_maskz_loadu_pd(mr[r], (refp.as_ptr().add(base + g) as *const f64).add(8 * r)));
                let d = min_image(d, box_len[r]);
                d2[r] = _mm512_mul_pd(d, d);
            }
        }
        if up | down != 0 {
            for q in 0..8usize.min(n - g) {
                let bit = |mask: u32, c: usize| ((mask >> (3 * q + c)) & 1) as i32;
                img[g + q][0] += bit(up, 0) - bit(down, 0);
                img[g + q][1] += bit(up, 1) - bit(down, 1);
            }
        }
        if k.ref_pos.is_some() {
            // x², y², z² of grains 0..8 out of the interleaved squares
            let pick = |c: usize| {
                let (lo, hi, third) = picks[c];
                _mm512_mask_blend_pd(third, _mm512_permutex2var_pd(d2[0], lo, d2[1]), _mm512_permutexvar_pd(hi, d2[2]))
            };
            let s = _mm512_add_pd(_mm512_add_pd(pick(0), pick(1)), pick(2));
            // max(s, acc) keeps acc where s is NaN, as f64::max
            acc = _mm512_mask_max_pd(acc, m, s, acc);
        }
        g += 8;
    }
    if k.ref_pos.is_none() {
        return f64::INFINITY;
    }
    _mm512_reduce_max_pd(acc)
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::drift::DriftConsts;

    fn uniform(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn avx512() -> bool {
        is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl") && is_x86_feature_detected!("avx512dq")
    }

    /// The vector drifts (AVX-512 here, AVX2 in `wide4`) against the scalar per-grain update,
    /// bit for bit: grains that wrap either way along x and y (and none along z), shares whose
    /// length is not a multiple of 8 or 4, with and without rotations and reference positions,
    /// a NaN grain.
    #[test]
    fn drift_gives_the_bits_of_the_scalar_update() {
        let mut versions = vec![];
        if avx512() {
            versions.push(1);
        } else {
            eprintln!("no AVX-512 here: its drift not compared");
        }
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            versions.push(2);
        }
        let (lx, ly) = (7.0, 5.0);
        let mut wrapped = [false; 2];
        let cases = (0..64u64).map(|s| (s, [1usize, 7, 8, 13, 40][s as usize % 5]));
        for (seed, n) in cases {
            let mut rng = seed;
            let mut u = |a: f64, b: f64| a + (b - a) * uniform(&mut rng);
            let base = 3;
            let total = base + n;
            let mut vec3 = |lo: f64, hi: f64| (0..total).map(|_| Vec3::new(u(lo, hi), u(lo, hi), u(lo, hi))).collect::<Vec<_>>();
            // positions near the box faces, so that some cross them; velocities large enough
            // each coordinate near 0 or near the far face (3 for z)
            let far = vec3(0.0, 1.0);
            let mut x: Vec<Vec3> = vec3(-0.2, 0.2).into_iter().zip(far).map(|(d, c)| d + Vec3::select(c.cmpgt(Vec3::splat(0.5)), Vec3::new(lx, ly, 3.0), Vec3::ZERO)).collect();
            if n > 5 {
                x[base + 5].y = f64::NAN;
            }
            let (v, o, f, t, refp) = (vec3(-30.0, 30.0), vec3(-1.0, 1.0), vec3(-50.0, 50.0), vec3(-1.0, 1.0), vec3(-0.3, 7.0));
            let inv_mass: Vec<f64> = (0..total).map(|_| u(0.5, 2.0)).collect();
            let inv_inertia: Vec<f64> = (0..total).map(|_| u(5.0, 20.0)).collect();
            let img0: Vec<[i32; 2]> = (0..total).map(|i| [i as i32, -(i as i32)]).collect();
            for with_ref in [true, false] {
                let k = DriftConsts { h: 0.005, dt: 0.01, lx, ly, inv_mass: &inv_mass, inv_inertia: &inv_inertia, ref_pos: with_ref.then_some(&refp[..]) };
                // version 0: scalar, 1: AVX-512, 2: AVX2
                let run = |version: u8, rot: bool, out_of_place: bool| {
                    let (mut x, mut v, mut o, mut img) = (x[base..].to_vec(), v[base..].to_vec(), o[base..].to_vec(), img0[base..].to_vec());
                    let src = x.clone();
                    if out_of_place {
                        x.iter_mut().for_each(|p| *p = Vec3::splat(f64::NAN));
                    }
                    let d2 = if version > 0 {
                        // SAFETY: the instructions checked above; one entry per grain of the share
                        let (f, t) = (&f[base..], &t[base..]);
                        let from = out_of_place.then_some(&src[..]);
                        let share = crate::drift::DriftJob { base, x: &mut x, from, f, t, v: &mut v, o: &mut o, img: &mut img };
                        unsafe {
                            match (version, rot) {
                                (1, true) => drift::<true>(&k, share),
                                (1, false) => drift::<false>(&k, share),
                                (_, true) => crate::wide4::drift::<true>(&k, share),
                                (_, false) => crate::wide4::drift::<false>(&k, share),
                            }
                        }
                    } else {
                        let mut acc = 0.0f64;
                        for q in 0..n {
                            let i = base + q;
                            let d = if rot {
                                k.grain::<true>(i, (f[i], t[i]), &mut x[q], &mut v[q], &mut o[q], &mut img[q])
                            } else {
                                k.grain::<false>(i, (f[i], t[i]), &mut x[q], &mut v[q], &mut o[q], &mut img[q])
                            };
                            acc = acc.max(d);
                        }
                        acc
                    };
                    let bits = |s: &[Vec3]| s.iter().flat_map(|p| p.to_array()).map(f64::to_bits).collect::<Vec<_>>();
                    (d2.to_bits(), bits(&x), bits(&v), bits(&o), img)
                };
                for rot in [true, false] {
                    let b = run(0, rot, false);
                    for &w in &versions {
                        assert_eq!(run(w, rot, false), b, "version {w}, seed {seed}, {n} grains, reference {with_ref}, rotation {rot}");
                        assert_eq!(run(w, rot, true), b, "version {w}, seed {seed}, {n} grains, reference {with_ref}, rotation {rot}, from other positions");
                    }
                    for (p, q) in b.4.iter().zip(&img0[base..]) {
                        wrapped[0] |= p[0] > q[0] || p[1] > q[1];
                        wrapped[1] |= p[0] < q[0] || p[1] < q[1];
                    }
                }
            }
        }
        assert!(wrapped[0] && wrapped[1], "the test should wrap both ways");
    }
}
