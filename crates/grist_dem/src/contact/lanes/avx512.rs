//! The AVX-512 path: eight lanes of `__m512d`, with masks in `k` registers.

use std::arch::x86_64::*;

use super::Lanes;
use super::avx2::row;

/// Eight `f64` lanes in an AVX-512 register. Values of this type are only made inside
/// functions compiled with AVX-512F and VL, which are entered after
/// `is_x86_feature_detected!`.
#[derive(Clone, Copy)]
pub(crate) struct F64x8(__m512d);

/// The `u32`s of `v` whose lanes are set in `bits`, in order, written to the start of `out`
/// (eight values written).
///
/// # Safety
/// `out` has room for eight; the CPU has AVX-512F and VL.
#[inline(always)]
unsafe fn compress_into(v: __m256i, bits: u32, out: &mut [u32]) {
    // SAFETY: the caller's contract.
    unsafe {
        let c = _mm256_maskz_compress_epi32(bits as __mmask8, v);
        _mm256_storeu_si256(out.as_mut_ptr().cast(), c);
    }
}

/// Rows `a` and `b` as the low and high halves of one register.
///
/// # Safety
/// As [`row`], for both; the CPU has AVX-512F.
#[inline(always)]
unsafe fn halves(a: *const f64, b: *const f64, three: bool) -> __m512d {
    // SAFETY: the caller's contract.
    unsafe { _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(a, three)), row(b, three)) }
}

// SAFETY (every `unsafe` block below): the instructions are AVX-512F (and AVX), and a
// value of this type only exists in code the dispatcher enters after detecting AVX-512F
// and VL.
impl Lanes for F64x8 {
    const N: usize = 8;
    type Mask = __mmask8;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        assert!(s.len() >= 8);
        Self(unsafe { _mm512_loadu_pd(s.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        assert!(s.len() >= 8);
        unsafe { _mm512_storeu_pd(s.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Self(unsafe { _mm512_add_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Self(unsafe { _mm512_sub_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Self(unsafe { _mm512_mul_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        Self(unsafe { _mm512_div_pd(self.0, b.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn neg(self) -> Self {
        // The sign bit flipped as an integer: `_mm512_xor_pd` would need AVX-512DQ.
        Self(unsafe {
            let sign = _mm512_set1_epi64(i64::MIN);
            _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(self.0), sign))
        })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(unsafe { _mm512_abs_pd(self.0) })
    }
    #[inline(always)]
    fn gt(self, b: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn ge(self, b: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn bits(m: __mmask8) -> u32 {
        m as u32
    }
    #[inline(always)]
    fn compress(bits: u32, src: &[u32], out: &mut [u32]) {
        assert!(out.len() >= 8 && (bits >> src.len().min(8)) == 0);
        // SAFETY: the masked load reads only the lanes set in `bits`, inside `src`; the
        // store writes 8 values of `out`. The instructions are AVX-512F and VL.
        unsafe {
            let v = _mm256_maskz_loadu_epi32(bits as __mmask8, src.as_ptr().cast());
            compress_into(v, bits, out);
        }
    }
    #[inline(always)]
    fn compress_range(bits: u32, start: u32, out: &mut [u32]) {
        assert!(out.len() >= 8);
        // SAFETY: the store writes 8 values of `out`. The instructions are AVX-512F, VL.
        unsafe {
            let v = _mm256_add_epi32(
                _mm256_set1_epi32(start as i32),
                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            );
            compress_into(v, bits, out);
        }
    }
    #[inline(always)]
    fn and(a: __mmask8, b: __mmask8) -> __mmask8 {
        a & b
    }
    #[inline(always)]
    fn select(mask: __mmask8, a: Self, b: Self) -> Self {
        // `blend(k, x, y)` takes `y` where `k` is set.
        Self(unsafe { _mm512_mask_blend_pd(mask, b.0, a.0) })
    }
    #[inline(always)]
    unsafe fn columns(rows: &[*const f64], three: bool) -> [Self; 4] {
        debug_assert_eq!(rows.len(), 8);
        // SAFETY: the caller's contract.
        unsafe {
            // Rows 0|2, 1|3, 4|6, 5|7 in the halves; interleaved within 128-bit lanes,
            // `[r0a r1a | r0c r1c | r2a r3a | r2c r3c]` and so on; then the 128-bit lanes
            // 0 and 2 (a, b) or 1 and 3 (c, d) of two of those make a column.
            let z0 = halves(rows[0], rows[2], three);
            let z1 = halves(rows[1], rows[3], three);
            let z2 = halves(rows[4], rows[6], three);
            let z3 = halves(rows[5], rows[7], three);
            let t0 = _mm512_unpacklo_pd(z0, z1);
            let t1 = _mm512_unpackhi_pd(z0, z1);
            let t2 = _mm512_unpacklo_pd(z2, z3);
            let t3 = _mm512_unpackhi_pd(z2, z3);
            [
                Self(_mm512_shuffle_f64x2::<0x88>(t0, t2)),
                Self(_mm512_shuffle_f64x2::<0x88>(t1, t3)),
                Self(_mm512_shuffle_f64x2::<0xDD>(t0, t2)),
                Self(_mm512_shuffle_f64x2::<0xDD>(t1, t3)),
            ]
        }
    }
}
