//! The AVX2 path: four lanes of `__m256d`.

use std::arch::x86_64::*;

use super::{Lanes, compress_lanes};

/// For each mask of four lanes, the byte shuffle that moves the set lanes' `u32`s, in
/// order, to the front.
static COMPRESS: [[u8; 16]; 16] = compress_table();

/// [`COMPRESS`], built at compile time.
const fn compress_table() -> [[u8; 16]; 16] {
    let mut t = [[0x80u8; 16]; 16];
    let mut bits = 0;
    while bits < 16 {
        let (mut lane, mut n) = (0, 0);
        while lane < 4 {
            if bits >> lane & 1 == 1 {
                let mut b = 0;
                while b < 4 {
                    t[bits][4 * n + b] = (4 * lane + b) as u8;
                    b += 1;
                }
                n += 1;
            }
            lane += 1;
        }
        bits += 1;
    }
    t
}

/// The `u32`s of `v` whose lanes are set in `bits` (`< 16`), in order, written to the start
/// of `out` (four values written).
///
/// # Safety
/// `out` has room for four; the CPU has SSSE3.
#[inline(always)]
unsafe fn compress_into(v: __m128i, bits: u32, out: &mut [u32]) {
    // SAFETY: the caller's contract.
    unsafe {
        let c = _mm_shuffle_epi8(v, _mm_loadu_si128(COMPRESS[bits as usize].as_ptr().cast()));
        _mm_storeu_si128(out.as_mut_ptr().cast(), c);
    }
}

/// Four values from `p` (the fourth lane zero when `three`, and then not read).
///
/// # Safety
/// `p` points at four readable `f64` (three when `three`); the CPU has AVX.
#[inline(always)]
pub(super) unsafe fn row(p: *const f64, three: bool) -> __m256d {
    // SAFETY: the caller's contract; a masked load reads only the lanes it keeps.
    unsafe {
        if three {
            _mm256_maskload_pd(p, _mm256_set_epi64x(0, -1, -1, -1))
        } else {
            _mm256_loadu_pd(p)
        }
    }
}

/// Four `f64` lanes in an AVX register. Values of this type are only made inside
/// functions compiled with AVX2, which are entered after `is_x86_feature_detected!`.
#[derive(Clone, Copy)]
pub(crate) struct F64x4(__m256d);

// SAFETY (every `unsafe` block below): the instructions are AVX, and a value of this type
// only exists in code the dispatcher enters after detecting AVX2 (see the type's docs).
impl Lanes for F64x4 {
    const N: usize = 4;
    type Mask = __m256d;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self(unsafe { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        assert!(s.len() >= 4);
        Self(unsafe { _mm256_loadu_pd(s.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        assert!(s.len() >= 4);
        unsafe { _mm256_storeu_pd(s.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Self(unsafe { _mm256_add_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Self(unsafe { _mm256_sub_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Self(unsafe { _mm256_mul_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        Self(unsafe { _mm256_div_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn neg(self) -> Self {
        Self(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn gt(self, b: Self) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn ge(self, b: Self) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn bits(m: __m256d) -> u32 {
        unsafe { _mm256_movemask_pd(m) as u32 }
    }
    #[inline(always)]
    fn compress(bits: u32, src: &[u32], out: &mut [u32]) {
        assert!(out.len() >= 4 && bits < 16);
        if src.len() < 4 {
            return compress_lanes(bits, src, out);
        }
        // SAFETY: four values of `src` read and four of `out` written; SSSE3 is part of
        // AVX2.
        unsafe { compress_into(_mm_loadu_si128(src.as_ptr().cast()), bits, out) }
    }
    #[inline(always)]
    fn compress_range(bits: u32, start: u32, out: &mut [u32]) {
        assert!(out.len() >= 4 && bits < 16);
        // SAFETY: four values of `out` written; SSSE3 is part of AVX2.
        unsafe {
            let v = _mm_add_epi32(_mm_set1_epi32(start as i32), _mm_setr_epi32(0, 1, 2, 3));
            compress_into(v, bits, out);
        }
    }
    #[inline(always)]
    fn and(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_and_pd(a, b) }
    }
    #[inline(always)]
    fn select(mask: __m256d, a: Self, b: Self) -> Self {
        Self(unsafe { _mm256_blendv_pd(b.0, a.0, mask) })
    }
    #[inline(always)]
    unsafe fn columns(rows: &[*const f64], three: bool) -> [Self; 4] {
        debug_assert_eq!(rows.len(), 4);
        // SAFETY: the caller's contract; a masked load reads only the first three.
        unsafe {
            let (r0, r1) = (row(rows[0], three), row(rows[1], three));
            let (r2, r3) = (row(rows[2], three), row(rows[3], three));
            // [a0 b0 a2 b2], [a1 b1 a3 b3], ...: pairs of rows interleaved, then halves swapped.
            let t0 = _mm256_unpacklo_pd(r0, r1);
            let t1 = _mm256_unpackhi_pd(r0, r1);
            let t2 = _mm256_unpacklo_pd(r2, r3);
            let t3 = _mm256_unpackhi_pd(r2, r3);
            [
                Self(_mm256_permute2f128_pd::<0x20>(t0, t2)),
                Self(_mm256_permute2f128_pd::<0x20>(t1, t3)),
                Self(_mm256_permute2f128_pd::<0x31>(t0, t2)),
                Self(_mm256_permute2f128_pd::<0x31>(t1, t3)),
            ]
        }
    }
}
