//! AVX-512 versions of the two loops that fill the contact lanes ([`Lanes`]) in the force pass:
//! screening a span of listed pairs (eight at a time: both members' positions and radii by
//! gathers, the touching pairs kept by compress-stores, the springs of the others cleared by a
//! masked store), and gathering the touching pairs' velocities, spins and springs.
//!
//! Every lane receives exactly what the scalar loops of the force pass give it — the same
//! IEEE operations in the same order (minimum image by selects, |d|² as (x² + y²) + z², the
//! effective mass as 1/(1/m_i + 1/m_j)) — so the choice changes no bit (the state fingerprints of
//! `tests/isa.rs`, on a machine with AVX-512). The drift takes the AVX2 loop of [`super::avx2`].
//! Used when [`super::isa`] is AVX-512; the indices must fit an `i32` times 3 (checked by
//! [`super::fits`]).

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::SpanInput;
use crate::contact::lanes::Lanes;
use crate::math::Vec3;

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
/// bounds and [`super::fits`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq")]
pub(crate) unsafe fn screen_span<const F: bool>(
    s: &SpanInput,
    (p0, p1): (usize, usize),
    limit: u32,
    xi: &mut [Vec3],
    base: usize,
    out: &mut Lanes,
) {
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
        let r2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
            _mm512_mul_pd(dz, dz),
        );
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
/// `xi` from pair `base`) and effective masses, as the force pass's scalar gather sets them;
/// `v`, `o` hold the spheres from index `a`. `uniform`: the m_eff of every pair, else
/// 1/(1/m_i + 1/m_j) from `inv_m`.
///
/// # Safety
/// The CPU has AVX-512 F/VL/DQ; every index is in bounds and [`super::fits`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl,avx512dq")]
pub(crate) unsafe fn gather<const F: bool, const R: bool>(
    l: &mut Lanes,
    (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]),
    a: usize,
    base: usize,
    uniform: Option<f64>,
    inv_m: &[f64],
) {
    let zero = _mm512_setzero_pd();
    let (vb, ob, xb) = (
        v.as_ptr() as *const f64,
        o.as_ptr() as *const f64,
        xi.as_ptr() as *const f64,
    );
    let (av, bv) = (_mm256_set1_epi32(a as i32), _mm256_set1_epi32(base as i32));
    let mut q = 0;
    while q < l.n {
        let m = head_mask(l.n - q);
        let iv = _mm256_maskz_loadu_epi32(m, l.i.as_ptr().add(q) as *const i32);
        let jv = _mm256_maskz_loadu_epi32(m, l.j.as_ptr().add(q) as *const i32);
        let (ia, ja) = (
            times3(_mm256_sub_epi32(iv, av)),
            times3(_mm256_sub_epi32(jv, av)),
        );
        let g = |b: *const f64, idx: __m256i, c: usize| {
            _mm512_mask_i32gather_pd::<8>(zero, m, idx, b.add(c))
        };
        let st = |dst: &mut [f64; crate::contact::lanes::CAP], x: __m512d| {
            _mm512_mask_storeu_pd(dst.as_mut_ptr().add(q), m, x)
        };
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
        let meff = match uniform {
            Some(me) => _mm512_set1_pd(me),
            None => {
                let mi = _mm512_mask_i32gather_pd::<8>(zero, m, iv, inv_m.as_ptr());
                let mj = _mm512_mask_i32gather_pd::<8>(zero, m, jv, inv_m.as_ptr());
                _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_add_pd(mi, mj))
            }
        };
        st(&mut l.meff, meff);
        q += 8;
    }
}
