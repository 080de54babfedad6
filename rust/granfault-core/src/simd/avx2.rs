//! AVX2 versions of the force pass's two lane-filling loops, four pairs at a time: screening a
//! span of listed pairs into the contact lanes, and gathering the touching pairs' velocities,
//! spins and springs. AVX2 has no compress-store and its gathers are slow on the AMD cores this
//! runs on, so each sphere's `Vec3` is loaded as one register (x, y, z, 0), four of them are
//! transposed into x, y and z registers, and the touching pairs are moved to the front of each
//! register by a permute looked up from the 4-bit mask, then stored whole (the lanes beyond
//! the count are scratch). The springs of non-touching pairs are cleared by bit masks, and
//! stored only where one was not zero yet.
//!
//! Same IEEE operations in the same order as the scalar loops of the force pass (minimum
//! image by selects, |d|² as (x² + y²) + z², m_eff as 1/(1/m_i + 1/m_j)), so the same bits: the
//! state fingerprints of `tests/isa.rs` compare every instruction set, and the unit test below
//! compares these loops with the scalar ones lane by lane.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::SpanInput;
use crate::contact::lanes::{Lanes, CAP};
use crate::kick_drift::{Bad, DriftConsts, DriftJob, NO_BAD};
use crate::math::Vec3;

// Whole 4-lane stores at a count n ≤ (pairs screened so far) stay inside arrays of CAP.
const _: () = assert!(CAP.is_multiple_of(4));

/// Per 4-bit mask: the 32-bit indices of a permute that moves the 64-bit elements of the set
/// bits to the front, in order (`.0`), and those that do it for 32-bit elements (`.1`).
const fn compress_tables() -> [([i32; 8], [i32; 8]); 16] {
    let mut t = [([0i32; 8], [0i32; 8]); 16];
    let mut m = 0;
    while m < 16 {
        let (mut k, mut b): (usize, i32) = (0, 0);
        while b < 4 {
            if m & (1 << b) != 0 {
                t[m].0[2 * k] = 2 * b;
                t[m].0[2 * k + 1] = 2 * b + 1;
                t[m].1[k] = b;
                k += 1;
            }
            b += 1;
        }
        m += 1;
    }
    t
}
static COMPRESS: [([i32; 8], [i32; 8]); 16] = compress_tables();

/// Per 4-bit mask of pairs: all ones in the doubles of their springs among the 12 doubles of
/// four consecutive springs (three registers).
const fn clear_table() -> [[i64; 12]; 16] {
    let mut t = [[0i64; 12]; 16];
    let mut m = 0;
    while m < 16 {
        let mut e = 0;
        while e < 12 {
            if m & (1 << (e / 3)) != 0 {
                t[m][e] = -1;
            }
            e += 1;
        }
        m += 1;
    }
    t
}
static CLEAR: [[i64; 12]; 16] = clear_table();

/// The `Vec3` at `p` as (x, y, z, 0) (a masked load: never reads past z).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn xyz(p: *const f64) -> __m256d {
    _mm256_maskload_pd(p, _mm256_setr_epi64x(-1, -1, -1, 0))
}

/// Four (x, y, z, ·) registers as the registers of their x, y and z.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn transpose(a: __m256d, b: __m256d, c: __m256d, d: __m256d) -> (__m256d, __m256d, __m256d) {
    let (ab_xz, ab_y) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
    let (cd_xz, cd_y) = (_mm256_unpacklo_pd(c, d), _mm256_unpackhi_pd(c, d));
    (
        _mm256_permute2f128_pd::<0x20>(ab_xz, cd_xz),
        _mm256_permute2f128_pd::<0x20>(ab_y, cd_y),
        _mm256_permute2f128_pd::<0x31>(ab_xz, cd_xz),
    )
}

/// The four `Vec3` at offsets `at` (in `Vec3`) from `b`, transposed.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn load4(b: *const f64, at: [i32; 4]) -> (__m256d, __m256d, __m256d) {
    let g = |k: usize| xyz(b.add(3 * at[k] as usize));
    transpose(g(0), g(1), g(2), g(3))
}

/// Minimum image as in [`crate::math::min_image`]: d − l where d > l/2, d + l where d < −l/2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn min_image(d: __m256d, l: __m256d) -> __m256d {
    let up = _mm256_cmp_pd::<_CMP_GT_OQ>(d, _mm256_mul_pd(_mm256_set1_pd(0.5), l));
    let down = _mm256_cmp_pd::<_CMP_LT_OQ>(d, _mm256_mul_pd(_mm256_set1_pd(-0.5), l));
    let r = _mm256_blendv_pd(d, _mm256_add_pd(d, l), down);
    _mm256_blendv_pd(r, _mm256_sub_pd(d, l), up)
}

/// The 32-bit lanes below `rem` (all four from 4 on) as a mask, and as bits.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn head(rem: usize) -> (__m128i, i32) {
    let r = rem.min(4);
    (
        _mm_cmpgt_epi32(_mm_set1_epi32(r as i32), _mm_setr_epi32(0, 1, 2, 3)),
        (1 << r) - 1,
    )
}

/// The four 32-bit lanes of `x` as an array.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn lanes4(x: __m128i) -> [i32; 4] {
    let mut a = [0i32; 4];
    _mm_storeu_si128(a.as_mut_ptr() as *mut __m128i, x);
    a
}

/// Screen the listed pairs `p0..p1` (whole rows), four at a time: append the touching ones whose
/// second member is below `limit` (the range's own grains) to `out` — pair id, members,
/// separation, |d|², radii — with `body = (first body
/// sphere, lanes)` the touching pairs with a body sphere to those lanes, and clear the springs
/// (`xi` from pair `base`; untouched without friction `F`) of the pairs that do not touch.
///
/// # Safety
/// The CPU has AVX2; the `n` of `out` (and of the body lanes) plus `p1 − p0` rounded up to 4
/// is at most [`CAP`]; every index is in bounds and fits an `i32` times 3.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
// One function on purpose (~140 lines, formatted): a hand-vectorised loop whose registers live
// across its body; helpers are `#[inline(always)]` already.
pub(crate) unsafe fn screen_span<const F: bool, const ONE_R: bool>(
    s: &SpanInput,
    (p0, p1): (usize, usize),
    limit: u32,
    mut body: Option<(u32, &mut Lanes)>,
    xi: &mut [Vec3],
    base: usize,
    out: &mut Lanes,
) {
    debug_assert!(out.n + (p1 - p0).next_multiple_of(4) <= CAP);
    debug_assert!(!F || p1 - base <= xi.len());
    let (pb, rb) = (s.pos.as_ptr() as *const f64, s.radius.as_ptr());
    let (lx, ly) = (_mm256_set1_pd(s.lx), _mm256_set1_pd(s.ly));
    let lim = _mm_set1_epi32(limit as i32);
    debug_assert!(!ONE_R || s.uniform_radius.is_some());
    let uniform_r = _mm256_set1_pd(s.uniform_radius.unwrap_or(0.0));
    // one quad of listed pairs from `p`: lanes `on` (a mask; `bits` as bits) of the span
    macro_rules! quad {
        ($p:expr, $on:expr, $bits:expr) => {{
            let (p, on, bits) = ($p, $on, $bits);
            // lanes past the span read sphere 0 and are masked out below
            let jv = _mm_maskload_epi32(s.nbr.as_ptr().add(p) as *const i32, on);
            let iv = _mm_maskload_epi32(s.first.as_ptr().add(p) as *const i32, on);
            let (ia, ja) = (lanes4(iv), lanes4(jv));
            let (xi_, yi, zi) = load4(pb, ia);
            let (xj, yj, zj) = load4(pb, ja);
            let dx = min_image(_mm256_sub_pd(xi_, xj), lx);
            let dy = min_image(_mm256_sub_pd(yi, yj), ly);
            let dz = _mm256_sub_pd(zi, zj);
            let rad = |a: [i32; 4]| {
                _mm256_setr_pd(
                    *rb.add(a[0] as usize),
                    *rb.add(a[1] as usize),
                    *rb.add(a[2] as usize),
                    *rb.add(a[3] as usize),
                )
            };
            // `ONE_R`: one radius for all (`uniform_radius`), the same values without the loads
            let (ri, rj) = if ONE_R {
                (uniform_r, uniform_r)
            } else {
                (rad(ia), rad(ja))
            };
            let r2 = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                _mm256_mul_pd(dz, dz),
            );
            let rs = _mm256_add_pd(ri, rj);
            let touching =
                _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(rs, rs))) & bits;
            let keep =
                (touching & _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(lim, jv)))) as usize;
            let store = |out: &mut Lanes, keep: usize| {
                let n = out.n;
                let (c64, c32) = (&COMPRESS[keep].0, &COMPRESS[keep].1);
                let (c64, c32) = (
                    _mm256_loadu_si256(c64.as_ptr() as *const __m256i),
                    _mm256_loadu_si256(c32.as_ptr() as *const __m256i),
                );
                let put = |dst: *mut f64, x: __m256d| {
                    _mm256_storeu_pd(
                        dst,
                        _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(x), c64)),
                    )
                };
                let put32 = |dst: *mut u32, x: __m128i| {
                    _mm_storeu_si128(
                        dst as *mut __m128i,
                        _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                            _mm256_castsi128_si256(x),
                            c32,
                        )),
                    )
                };
                put32(
                    out.p.as_mut_ptr().add(n),
                    _mm_add_epi32(_mm_set1_epi32(p as i32), _mm_setr_epi32(0, 1, 2, 3)),
                );
                put32(out.i.as_mut_ptr().add(n), iv);
                put32(out.j.as_mut_ptr().add(n), jv);
                put(out.dx.as_mut_ptr().add(n), dx);
                put(out.dy.as_mut_ptr().add(n), dy);
                put(out.dz.as_mut_ptr().add(n), dz);
                put(out.r2.as_mut_ptr().add(n), r2);
                put(out.ri.as_mut_ptr().add(n), ri);
                put(out.rj.as_mut_ptr().add(n), rj);
                out.n = n + keep.count_ones() as usize;
            };
            store(out, keep);
            if let Some((first_body, bl)) = body.as_mut() {
                let with_body = _mm_cmpgt_epi32(jv, _mm_set1_epi32(*first_body as i32 - 1));
                let keep_body = (touching & _mm_movemask_ps(_mm_castsi128_ps(with_body))) as usize;
                if keep_body != 0 {
                    store(bl, keep_body);
                }
            }
            let clear = (bits & !touching) as usize;
            if F && clear != 0 {
                let x = xi.as_mut_ptr().add(p - base) as *mut f64;
                if bits == 0xf {
                    // Most of these springs are zero already (the pair did not touch last step
                    // either): store only where one is not, so those lines stay clean. A bitwise
                    // AND-NOT, not a blend: LLVM makes a blend of a loaded value stored back a
                    // masked store (vmaskmovpd), slow on AMD cores.
                    let m =
                        |r: usize| _mm256_loadu_pd(CLEAR[clear].as_ptr().add(4 * r) as *const f64);
                    let old = |r: usize| _mm256_loadu_pd(x.add(4 * r));
                    let (m0, m1, m2) = (m(0), m(1), m(2));
                    let (x0, x1, x2) = (old(0), old(1), old(2));
                    let cleared = _mm256_or_pd(
                        _mm256_or_pd(_mm256_and_pd(m0, x0), _mm256_and_pd(m1, x1)),
                        _mm256_and_pd(m2, x2),
                    );
                    let cleared = _mm256_castpd_si256(cleared);
                    if _mm256_testz_si256(cleared, cleared) == 0 {
                        _mm256_storeu_pd(x, _mm256_andnot_pd(m0, x0));
                        _mm256_storeu_pd(x.add(4), _mm256_andnot_pd(m1, x1));
                        _mm256_storeu_pd(x.add(8), _mm256_andnot_pd(m2, x2));
                    }
                } else {
                    // the span's last pairs: the springs after them are not the span's
                    for k in (0..4).filter(|k| clear & (1 << k) != 0) {
                        *(x as *mut Vec3).add(k) = Vec3::ZERO;
                    }
                }
            }
        }};
    }
    // whole quads with constant masks, then the span's last pairs
    let mut p = p0;
    while p + 4 <= p1 {
        quad!(p, _mm_set1_epi32(-1), 0xf);
        p += 4;
    }
    if p < p1 {
        let (on, bits) = head(p1 - p);
        quad!(p, on, bits);
    }
}

/// Four lanes at a time, the lanes' velocities v_i − v_j, spins (with rotations `R`), springs
/// (with friction `F`, `xi` from pair `base`) and effective masses, as the force pass's scalar
/// gather sets them; `v`, `o` hold the spheres from index `a`. `uniform`: the m_eff of every
/// pair, else 1/(1/m_i + 1/m_j) from `inv_m`.
///
/// # Safety
/// The CPU has AVX2; every index of lanes 0..n is in bounds and fits an `i32` times 3.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn gather<const F: bool, const R: bool>(
    l: &mut Lanes,
    (v, o, xi): (&[Vec3], &[Vec3], &[Vec3]),
    a: usize,
    base: usize,
    uniform: Option<f64>,
    inv_m: &[f64],
) {
    let (vb, ob, xb) = (
        v.as_ptr() as *const f64,
        o.as_ptr() as *const f64,
        xi.as_ptr() as *const f64,
    );
    let (av, bv) = (_mm_set1_epi32(a as i32), _mm_set1_epi32(base as i32));
    // the lanes from `q`: those of mask `on`
    macro_rules! quad {
        ($q:expr, $on:expr) => {{
            let (q, on) = ($q, $on);
            // lanes past the count read the range's first sphere and pair (offset 0)
            let rel = |x: &[u32], from: __m128i| {
                lanes4(_mm_and_si128(
                    _mm_sub_epi32(
                        _mm_maskload_epi32(x.as_ptr().add(q) as *const i32, on),
                        from,
                    ),
                    on,
                ))
            };
            let (ia, ja) = (rel(&l.i, av), rel(&l.j, av));
            let st =
                |dst: &mut [f64; CAP], x: __m256d| _mm256_storeu_pd(dst.as_mut_ptr().add(q), x);
            let st3 = |(dx, dy, dz): (&mut [f64; CAP], &mut [f64; CAP], &mut [f64; CAP]),
                       (x, y, z)| {
                st(dx, x);
                st(dy, y);
                st(dz, z);
            };
            let (xi_, yi, zi) = load4(vb, ia);
            let (xj, yj, zj) = load4(vb, ja);
            st(&mut l.vx, _mm256_sub_pd(xi_, xj));
            st(&mut l.vy, _mm256_sub_pd(yi, yj));
            st(&mut l.vz, _mm256_sub_pd(zi, zj));
            if R {
                st3((&mut l.oix, &mut l.oiy, &mut l.oiz), load4(ob, ia));
                st3((&mut l.ojx, &mut l.ojy, &mut l.ojz), load4(ob, ja));
            }
            if F {
                st3((&mut l.sx, &mut l.sy, &mut l.sz), load4(xb, rel(&l.p, bv)));
            }
            let meff = match uniform {
                Some(me) => _mm256_set1_pd(me),
                None => {
                    let abs =
                        |x: &[u32]| lanes4(_mm_maskload_epi32(x.as_ptr().add(q) as *const i32, on));
                    let m = |s: [i32; 4]| {
                        _mm256_setr_pd(
                            inv_m[s[0] as usize],
                            inv_m[s[1] as usize],
                            inv_m[s[2] as usize],
                            inv_m[s[3] as usize],
                        )
                    };
                    _mm256_div_pd(
                        _mm256_set1_pd(1.0),
                        _mm256_add_pd(m(abs(&l.i)), m(abs(&l.j))),
                    )
                }
            };
            st(&mut l.meff, meff);
        }};
    }
    // whole quads with a constant mask, then the last lanes
    let mut q = 0;
    while q + 4 <= l.n {
        quad!(q, _mm_set1_epi32(-1));
        q += 4;
    }
    if q < l.n {
        quad!(q, head(l.n - q).0);
    }
}

/// Per-grain values `x` (4 grains) spread to the 12 components of their interleaved `Vec3`
/// (three registers: x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn spread(x: __m256d) -> [__m256d; 3] {
    [
        _mm256_permute4x64_pd::<0b01_00_00_00>(x),
        _mm256_permute4x64_pd::<0b10_10_01_01>(x),
        _mm256_permute4x64_pd::<0b11_11_11_10>(x),
    ]
}

/// The x, y and z of 4 grains out of the three registers of their interleaved `Vec3`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn deinterleave([a, b, c]: [__m256d; 3]) -> (__m256d, __m256d, __m256d) {
    // x: a0 a3 b2 c1, y: a1 b0 b3 c2, z: a2 b1 c0 c3
    let x = _mm256_blend_pd::<0b0010>(_mm256_blend_pd::<0b0100>(a, b), c);
    let y = _mm256_blend_pd::<0b0100>(_mm256_blend_pd::<0b1001>(a, b), c);
    let z = _mm256_blend_pd::<0b1001>(_mm256_blend_pd::<0b0010>(a, b), c);
    (
        _mm256_permute4x64_pd::<0b01_10_11_00>(x),
        _mm256_permute4x64_pd::<0b10_11_00_01>(y),
        _mm256_permute4x64_pd::<0b11_00_01_10>(z),
    )
}

/// The lanes of `p` below `lo` or above `hi`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn outside(p: __m256d, (lo, hi): (__m256d, __m256d)) -> __m256d {
    _mm256_or_pd(
        _mm256_cmp_pd::<_CMP_LT_OQ>(p, lo),
        _mm256_cmp_pd::<_CMP_GT_OQ>(p, hi),
    )
}

/// [`DriftConsts::grain`] four grains at a time on the
/// interleaved `Vec3` arrays (each operation is per component, so a register holds mixed
/// components: per-grain factors are spread by permutes, the wrap and the minimum image take
/// per-lane box lengths, ∞ for z), the last grains one by one. Returns the largest squared
/// displacement since the last list build (∞ without reference) and the first bad grain (with
/// `finish`), as the scalar loop.
///
/// # Safety
/// The CPU has AVX2; `k`'s arrays hold every grain of the share, whose slices (and `from`,
/// if any) have one entry per grain.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
// One function on purpose (~180 lines, formatted): a hand-vectorised loop whose registers (box
// lengths, bounds, accumulators) live across its body.
pub(crate) unsafe fn drift<const R: bool>(k: &DriftConsts, share: DriftJob) -> (f64, Bad) {
    let DriftJob {
        base,
        x,
        from,
        f: force,
        t: torque,
        v,
        o,
        img,
    } = share;
    let n = x.len();
    let xp = x.as_mut_ptr() as *mut f64;
    let src = from.map_or(xp as *const f64, |s| s.as_ptr() as *const f64);
    let inf = f64::INFINITY;
    let box_len = [
        _mm256_setr_pd(k.lx, k.ly, inf, k.lx),
        _mm256_setr_pd(k.ly, inf, k.lx, k.ly),
        _mm256_setr_pd(inf, k.lx, k.ly, inf),
    ];
    let (h, dt, zero) = (
        _mm256_set1_pd(k.h),
        _mm256_set1_pd(k.dt),
        _mm256_setzero_pd(),
    );
    // the x and y lanes (z is not periodic)
    let periodic = box_len.map(|l| _mm256_cmp_pd::<_CMP_NEQ_OQ>(l, _mm256_set1_pd(inf)));
    // the guard's z bounds per lane (none for x and y)
    let (zlo, zhi) = k.finish.unwrap_or((-inf, inf));
    let bound = |z: f64, xy: f64| {
        [
            _mm256_setr_pd(xy, xy, z, xy),
            _mm256_setr_pd(xy, z, xy, xy),
            _mm256_setr_pd(z, xy, xy, z),
        ]
    };
    let (lo, hi) = (bound(zlo, -inf), bound(zhi, inf));
    let bounded = zlo > -inf || zhi < inf;
    let (vp, op) = (v.as_mut_ptr() as *mut f64, o.as_mut_ptr() as *mut f64);
    let mut acc = zero;
    let mut bad = NO_BAD;
    let mut g = 0;
    while g + 4 <= n {
        let at = |s: *const Vec3, r: usize| (s.add(g) as *const f64).add(4 * r);
        let at_mut = |s: *mut f64, r: usize| s.add(3 * g + 4 * r);
        let im = spread(_mm256_mul_pd(
            h,
            _mm256_loadu_pd(k.inv_mass.as_ptr().add(base + g)),
        ));
        let ii = if R {
            spread(_mm256_mul_pd(
                h,
                _mm256_loadu_pd(k.inv_inertia.as_ptr().add(base + g)),
            ))
        } else {
            [zero; 3]
        };
        let (mut up, mut down) = (0i32, 0i32);
        // per register the positions before the drift (which may write over them) and the
        // sums p + v + f after the final kick; the lanes out of the z bounds
        let (mut before, mut sums, mut beyond) = ([zero; 3], [zero; 3], zero);
        let mut d2 = [zero; 3];
        for r in 0..3 {
            let (fr, pr) = (
                _mm256_loadu_pd(at(force.as_ptr(), r)),
                _mm256_loadu_pd(src.add(3 * g + 4 * r)),
            );
            before[r] = pr;
            let mut vr = _mm256_loadu_pd(at_mut(vp, r));
            let tr = if R {
                _mm256_loadu_pd(at(torque.as_ptr(), r))
            } else {
                zero
            };
            let mut or = if R {
                _mm256_loadu_pd(at_mut(op, r))
            } else {
                zero
            };
            if k.finish.is_some() {
                vr = _mm256_add_pd(vr, _mm256_mul_pd(fr, im[r]));
                if R {
                    or = _mm256_add_pd(or, _mm256_mul_pd(tr, ii[r]));
                }
                sums[r] = _mm256_add_pd(_mm256_add_pd(pr, vr), fr);
                if bounded {
                    beyond = _mm256_or_pd(beyond, outside(pr, (lo[r], hi[r])));
                }
            }
            let vr = _mm256_add_pd(vr, _mm256_mul_pd(fr, im[r]));
            _mm256_storeu_pd(at_mut(vp, r), vr);
            if R {
                _mm256_storeu_pd(at_mut(op, r), _mm256_add_pd(or, _mm256_mul_pd(tr, ii[r])));
            }
            let xr = _mm256_add_pd(pr, _mm256_mul_pd(vr, dt));
            // wrap: x − l where x ≥ l, else x + l where x < 0 (x and y lanes)
            let u = _mm256_and_pd(periodic[r], _mm256_cmp_pd::<_CMP_GE_OQ>(xr, box_len[r]));
            let dn = _mm256_andnot_pd(
                u,
                _mm256_and_pd(periodic[r], _mm256_cmp_pd::<_CMP_LT_OQ>(xr, zero)),
            );
            let xr = _mm256_blendv_pd(xr, _mm256_sub_pd(xr, box_len[r]), u);
            let xr = _mm256_blendv_pd(xr, _mm256_add_pd(xr, box_len[r]), dn);
            _mm256_storeu_pd(at_mut(xp, r), xr);
            up |= _mm256_movemask_pd(u) << (4 * r);
            down |= _mm256_movemask_pd(dn) << (4 * r);
            if let Some(refp) = k.ref_pos {
                let d = min_image(
                    _mm256_sub_pd(xr, _mm256_loadu_pd(at(refp.as_ptr().add(base), r))),
                    box_len[r],
                );
                d2[r] = _mm256_mul_pd(d, d);
            }
        }
        if up | down != 0 {
            for q in 0..4 {
                let bit = |mask: i32, c: usize| (mask >> (3 * q + c)) & 1;
                img[g + q][0] += bit(up, 0) - bit(down, 0);
                img[g + q][1] += bit(up, 1) - bit(down, 1);
            }
        }
        // the guard's screen, as `bad_kind`. A component is bad when (p + v + f)·0 ≠ 0 (NaN
        // compares unequal); the sum of the three registers' sums has a non-finite lane if any
        // of their lanes is (±∞ stays ±∞ or becomes NaN, NaN stays): one test for the four
        // grains, the components looked at only when it fails (or a finite sum overflowed)
        let any = _mm256_mul_pd(
            _mm256_add_pd(_mm256_add_pd(sums[0], sums[1]), sums[2]),
            zero,
        );
        let flagged = _mm256_or_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(any, zero), beyond);
        if k.finish.is_some() && _mm256_movemask_pd(flagged) != 0 && bad.0 == usize::MAX {
            // component masks, bit 4r + lane: the first grain of the four with a bad component
            // (bits 3q..3q + 3), else with its z out of bounds (bit 3q + 2)
            let bits = |m: &dyn Fn(usize) -> __m256d| {
                (0..3).fold(0, |acc, r| acc | _mm256_movemask_pd(m(r)) << (4 * r))
            };
            let odd = bits(&|r| _mm256_cmp_pd::<_CMP_NEQ_UQ>(_mm256_mul_pd(sums[r], zero), zero));
            let out = bits(&|r| outside(before[r], (lo[r], hi[r])));
            let kind = |q: usize| {
                if (odd >> (3 * q)) & 7 != 0 {
                    Some(0)
                } else {
                    ((out >> (3 * q + 2)) & 1 != 0).then_some(1)
                }
            };
            if let Some((q, kind)) = (0..4).find_map(|q| kind(q).map(|c| (q, c))) {
                let mut p = [0.0f64; 12];
                for (r, &x) in before.iter().enumerate() {
                    _mm256_storeu_pd(p.as_mut_ptr().add(4 * r), x);
                }
                bad = (base + g + q, kind, p[3 * q + 2]);
            }
        }
        if k.ref_pos.is_some() {
            let (sx, sy, sz) = deinterleave(d2);
            // max(s, acc) keeps acc where s is NaN, as f64::max
            acc = _mm256_max_pd(_mm256_add_pd(_mm256_add_pd(sx, sy), sz), acc);
        }
        g += 4;
    }
    let mut m = [0.0f64; 4];
    _mm256_storeu_pd(m.as_mut_ptr(), acc);
    let best = m.into_iter().fold(0.0f64, f64::max);
    let (rest, bad_rest) = DriftJob {
        base,
        x,
        from,
        f: force,
        t: torque,
        v,
        o,
        img,
    }
    .each::<R>(k, g);
    let d2 = if k.ref_pos.is_none() {
        f64::INFINITY
    } else {
        best.max(rest)
    };
    (d2, if bad.0 == usize::MAX { bad_rest } else { bad })
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The screen and the gather against their definitions, lane by lane, on spans of random
    /// half-list rows (periodic box, spheres of several radii, the last ones "body spheres"):
    /// which pairs enter which lanes in which order, their inputs, the springs cleared.
    #[test]
    fn screen_and_gather_fill_the_lanes_as_defined() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 here: not compared");
            return;
        }
        let (lx, ly, n, first_body, limit) = (6.0, 5.0, 64usize, 48u32, 32u32);
        let mut rng = 11;
        let mut u = |a: f64, b: f64| a + (b - a) * uniform(&mut rng);
        let pos: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(u(0.0, lx), u(0.0, ly), u(0.0, 1.5)))
            .collect();
        let radius: Vec<f64> = (0..n).map(|_| u(0.35, 0.6)).collect();
        let image = |a: f64, l: f64| crate::math::min_image(a, l);
        let sep = |i: usize, j: usize| {
            Vec3::new(
                image(pos[i].x - pos[j].x, lx),
                image(pos[i].y - pos[j].y, ly),
                pos[i].z - pos[j].z,
            )
        };
        // the half list: rows of the "grains" below the first body sphere, j ascending
        let (mut start, mut nbr, mut first) = (vec![0u32], vec![], vec![]);
        for i in 0..first_body as usize {
            for j in i + 1..n {
                if sep(i, j).length() < radius[i] + radius[j] + 0.4 {
                    nbr.push(j as u32);
                    first.push(i as u32);
                }
            }
            start.push(nbr.len() as u32);
        }
        let xi0: Vec<Vec3> = (0..nbr.len())
            .map(|_| Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)))
            .collect();
        let (v, o): (Vec<Vec3>, Vec<Vec3>) = (0..n)
            .map(|_| {
                (
                    Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)),
                    Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)),
                )
            })
            .unzip();
        let inv_m: Vec<f64> = (0..n).map(|_| u(0.5, 2.0)).collect();
        let span_input = SpanInput {
            nbr: &nbr,
            first: &first,
            pos: &pos,
            radius: &radius,
            uniform_radius: None,
            lx,
            ly,
        };
        let (mut tested, mut touching_seen, mut body_seen) = (0, 0, 0);
        let mut r0 = 0;
        while r0 < first_body as usize {
            // whole rows, at most CAP listed pairs (as the force pass's blocks)
            let mut r1 = r0 + 1;
            while r1 < first_body as usize && start[r1 + 1] - start[r0] <= CAP as u32 {
                r1 += 1;
            }
            let (p0, p1) = (start[r0] as usize, start[r1] as usize);
            let mut xi = xi0.clone();
            let (mut l, mut bl) = (Lanes::new(), Lanes::new());
            // SAFETY: AVX2 checked above; the span holds at most CAP pairs, indices in bounds
            unsafe {
                screen_span::<true, false>(
                    &span_input,
                    (p0, p1),
                    limit,
                    Some((first_body, &mut bl)),
                    &mut xi,
                    0,
                    &mut l,
                )
            };
            let (mut want, mut want_body) = (vec![], vec![]);
            for p in p0..p1 {
                let (i, j) = (first[p] as usize, nbr[p] as usize);
                let d = sep(i, j);
                let rs = radius[i] + radius[j];
                let touching = d.length_squared() < rs * rs;
                if touching && (j as u32) < limit {
                    want.push((p, i, j, d));
                }
                if touching && (j as u32) >= first_body {
                    want_body.push((p, i, j, d));
                }
                let expect = if touching { xi0[p] } else { Vec3::ZERO };
                assert_eq!(
                    xi[p].to_array().map(f64::to_bits),
                    expect.to_array().map(f64::to_bits),
                    "spring of pair {p}"
                );
            }
            for (lanes, want) in [(&l, &want), (&bl, &want_body)] {
                assert_eq!(lanes.n, want.len(), "rows {r0}..{r1}");
                for (k, &(p, i, j, d)) in want.iter().enumerate() {
                    assert_eq!(
                        (
                            lanes.p[k] as usize,
                            lanes.i[k] as usize,
                            lanes.j[k] as usize
                        ),
                        (p, i, j),
                        "lane {k}"
                    );
                    let got = [
                        lanes.dx[k],
                        lanes.dy[k],
                        lanes.dz[k],
                        lanes.r2[k],
                        lanes.ri[k],
                        lanes.rj[k],
                    ];
                    let exp = [d.x, d.y, d.z, d.length_squared(), radius[i], radius[j]];
                    assert_eq!(
                        got.map(f64::to_bits),
                        exp.map(f64::to_bits),
                        "lane {k} of rows {r0}..{r1}"
                    );
                }
            }
            // the gather of the grain–grain lanes (spheres and springs from 0)
            for uniform_masses in [Some(0.7), None] {
                let mut g = Lanes::new();
                (g.n, g.p, g.i, g.j) = (l.n, l.p, l.i, l.j);
                // SAFETY: as above
                unsafe {
                    gather::<true, true>(&mut g, (&v, &o, &xi), 0, 0, uniform_masses, &inv_m)
                };
                for k in 0..g.n {
                    let (i, j, p) = (g.i[k] as usize, g.j[k] as usize, g.p[k] as usize);
                    let (vr, oi, oj, s) = (v[i] - v[j], o[i], o[j], xi[p]);
                    let meff = uniform_masses.unwrap_or_else(|| 1.0 / (inv_m[i] + inv_m[j]));
                    let got = [
                        g.vx[k], g.vy[k], g.vz[k], g.oix[k], g.oiy[k], g.oiz[k], g.ojx[k],
                        g.ojy[k], g.ojz[k], g.sx[k], g.sy[k], g.sz[k], g.meff[k],
                    ];
                    let exp = [
                        vr.x, vr.y, vr.z, oi.x, oi.y, oi.z, oj.x, oj.y, oj.z, s.x, s.y, s.z, meff,
                    ];
                    assert_eq!(
                        got.map(f64::to_bits),
                        exp.map(f64::to_bits),
                        "gathered lane {k}"
                    );
                }
            }
            (tested, touching_seen, body_seen) = (
                tested + (p1 - p0),
                touching_seen + want.len(),
                body_seen + want_body.len(),
            );
            r0 = r1;
        }
        assert!(
            tested > 100 && touching_seen > 20 && body_seen > 5,
            "{tested} pairs, {touching_seen} touching, {body_seen} with a body sphere"
        );
    }

    /// The vector drift against the scalar per-grain update, bit for bit: grains that wrap
    /// either way along x and y (and none along z), shares whose length is not a multiple of 4,
    /// with and without rotations, reference positions and the final kick with the guard's
    /// screen (non-finite grains, grains beyond the z bounds: the first bad one found).
    #[test]
    fn drift_gives_the_bits_of_the_scalar_update() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 here: not compared");
            return;
        }
        let (lx, ly) = (7.0, 5.0);
        let (mut wrapped, mut found) = ([false; 2], [false; 2]);
        let cases = (0..64u64).map(|s| (s, [1usize, 7, 8, 13, 40][s as usize % 5]));
        for (seed, n) in cases {
            let mut rng = seed;
            let mut u = |a: f64, b: f64| a + (b - a) * uniform(&mut rng);
            let base = 3;
            let total = base + n;
            let mut vec3 = |lo: f64, hi: f64| {
                (0..total)
                    .map(|_| Vec3::new(u(lo, hi), u(lo, hi), u(lo, hi)))
                    .collect::<Vec<_>>()
            };
            // each coordinate near 0 or near the far face (3 for z), so that some cross them
            let far = vec3(0.0, 1.0);
            let mut x: Vec<Vec3> = vec3(-0.2, 0.2)
                .into_iter()
                .zip(far)
                .map(|(d, c)| {
                    d + Vec3::select(
                        c.cmpgt(Vec3::splat(0.5)),
                        Vec3::new(lx, ly, 3.0),
                        Vec3::ZERO,
                    )
                })
                .collect();
            let (mut v, o, mut f, t, refp) = (
                vec3(-30.0, 30.0),
                vec3(-1.0, 1.0),
                vec3(-50.0, 50.0),
                vec3(-1.0, 1.0),
                vec3(-0.3, 7.0),
            );
            // bad grains: a NaN position, an infinite force, a grain below the floor, a NaN
            // velocity after an out-of-bounds one (the first is reported)
            match seed % 4 {
                0 if n > 5 => x[base + 5].y = f64::NAN,
                1 if n > 9 => f[base + 9].x = f64::INFINITY,
                2 if n > 6 => x[base + 6].z = -0.5,
                3 if n > 12 => {
                    x[base + 2].z = 3.5;
                    v[base + 11].z = f64::NAN;
                }
                _ => {}
            }
            let inv_mass: Vec<f64> = (0..total).map(|_| u(0.5, 2.0)).collect();
            let inv_inertia: Vec<f64> = (0..total).map(|_| u(5.0, 20.0)).collect();
            let img0: Vec<[i32; 2]> = (0..total).map(|i| [i as i32, -(i as i32)]).collect();
            let (bounds, open) = ((-0.3, 3.3), (f64::NEG_INFINITY, f64::INFINITY));
            for (with_ref, finish) in [
                (true, None),
                (false, None),
                (true, Some(bounds)),
                (false, Some(bounds)),
                (true, Some(open)),
            ] {
                let k = DriftConsts {
                    h: 0.005,
                    dt: 0.01,
                    lx,
                    ly,
                    inv_mass: &inv_mass,
                    inv_inertia: &inv_inertia,
                    ref_pos: with_ref.then_some(&refp[..]),
                    finish,
                };
                let run = |vector: bool, rot: bool, out_of_place: bool| {
                    let (mut x, mut v, mut o, mut img) = (
                        x[base..].to_vec(),
                        v[base..].to_vec(),
                        o[base..].to_vec(),
                        img0[base..].to_vec(),
                    );
                    let src = x.clone();
                    if out_of_place {
                        x.iter_mut().for_each(|p| *p = Vec3::splat(f64::NAN));
                    }
                    let (f, t) = (&f[base..], &t[base..]);
                    let from = out_of_place.then_some(&src[..]);
                    let share = DriftJob {
                        base,
                        x: &mut x,
                        from,
                        f,
                        t,
                        v: &mut v,
                        o: &mut o,
                        img: &mut img,
                    };
                    // SAFETY: AVX2 checked above; one entry per grain of the share
                    let (d2, bad) = match (vector, rot) {
                        (true, true) => unsafe { drift::<true>(&k, share) },
                        (true, false) => unsafe { drift::<false>(&k, share) },
                        (false, true) => share.each::<true>(&k, 0),
                        (false, false) => share.each::<false>(&k, 0),
                    };
                    let bits = |s: &[Vec3]| {
                        s.iter()
                            .flat_map(|p| p.to_array())
                            .map(f64::to_bits)
                            .collect::<Vec<_>>()
                    };
                    (
                        d2.to_bits(),
                        (bad.0, bad.1, bad.2.to_bits()),
                        bits(&x),
                        bits(&v),
                        bits(&o),
                        img,
                    )
                };
                for rot in [true, false] {
                    let b = run(false, rot, false);
                    assert_eq!(run(true, rot, false), b, "seed {seed}, {n} grains, reference {with_ref}, finish {finish:?}, rotation {rot}");
                    assert_eq!(run(true, rot, true), b, "seed {seed}, {n} grains, reference {with_ref}, finish {finish:?}, rotation {rot}, from other positions");
                    for (p, q) in b.5.iter().zip(&img0[base..]) {
                        wrapped[0] |= p[0] > q[0] || p[1] > q[1];
                        wrapped[1] |= p[0] < q[0] || p[1] < q[1];
                    }
                    let bad = b.1;
                    // what was planted, in the grains there are (the z bounds only when bounded)
                    let want = match (seed % 4, finish == Some(bounds)) {
                        (0, _) if n > 5 => Some((5, 0)),
                        (1, _) if n > 9 => Some((9, 0)),
                        (2, true) if n > 6 => Some((6, 1)),
                        (3, true) if n > 12 => Some((2, 1)),
                        (3, false) if n > 12 => Some((11, 0)),
                        _ => None,
                    };
                    if finish.is_none() {
                        assert_eq!(bad.0, usize::MAX, "no screen without the final kick");
                    } else {
                        assert_eq!(
                            (bad.0 != usize::MAX).then(|| (bad.0 - base, bad.1)),
                            want,
                            "seed {seed}, {n} grains, finish {finish:?}"
                        );
                        found[bad.1 as usize] |= bad.0 != usize::MAX;
                    }
                }
            }
        }
        assert!(wrapped[0] && wrapped[1], "the test should wrap both ways");
        assert!(
            found[0] && found[1],
            "the test should find both kinds of bad grain"
        );
    }
}
