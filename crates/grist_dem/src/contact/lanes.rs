//! Vectors of `f64` lanes for the contact law: the operations the law uses, one type per
//! instruction set, so that the law is written once (in `kernel/lane_law.rs`) and compiled
//! for each.
//!
//! Every operation is an IEEE-754 operation on each lane (`+ − × ÷ √`, negation and absolute
//! value by the sign bit, ordered comparisons), with no fused multiply-add: a lane gives the
//! bits the scalar law gives for the same inputs in the same order. Written with `std::arch`
//! rather than a crate: the law needs a dozen operations and two transposes, and holding
//! them here keeps every instruction (and the absence of FMA) in view.
//!
//! The workspace denies `unsafe` code; this module, `kernel/blocks.rs` (the row loads) and the
//! AVX2 and AVX-512 entries in `kernel.rs` are the only places allowed it, each block with its
//! reason.
#![allow(unsafe_code)]

/// `N` `f64` lanes and the operations of the contact law on them.
pub(crate) trait Lanes: Copy {
    /// Lanes per vector.
    const N: usize;
    /// One truth value per lane.
    type Mask: Copy;
    /// All lanes `x`.
    fn splat(x: f64) -> Self;
    /// Lanes `s[0..N]`.
    fn load(s: &[f64]) -> Self;
    /// Writes the lanes to `s[0..N]`.
    fn store(self, s: &mut [f64]);
    /// Lane-wise `a + b`.
    fn add(self, b: Self) -> Self;
    /// Lane-wise `a − b`.
    fn sub(self, b: Self) -> Self;
    /// Lane-wise `a × b`.
    fn mul(self, b: Self) -> Self;
    /// Lane-wise `a ÷ b`.
    fn div(self, b: Self) -> Self;
    /// Lane-wise square root.
    fn sqrt(self) -> Self;
    /// Lane-wise `−a` (the sign bit flipped, as scalar negation).
    fn neg(self) -> Self;
    /// Lane-wise `|a|` (the sign bit cleared).
    fn abs(self) -> Self;
    /// Lanes where `a > b` (false where either is NaN).
    fn gt(self, b: Self) -> Self::Mask;
    /// Lanes where `a >= b` (false where either is NaN).
    fn ge(self, b: Self) -> Self::Mask;
    /// The mask as bits, lane `l` in bit `l`.
    fn bits(m: Self::Mask) -> u32;
    /// Writes `src[l]` for each lane `l` set in `bits` (`bits < 2^N`), in lane order, to the
    /// start of `out` (which has room for `N`; what lies past the written values is left
    /// undefined).
    #[inline(always)]
    fn compress(bits: u32, src: &[u32], out: &mut [u32]) {
        compress_lanes(bits, src, out);
    }
    /// As [`Self::compress`] with `src[l] = start + l`.
    #[inline(always)]
    fn compress_range(bits: u32, start: u32, out: &mut [u32]) {
        let mut n = 0;
        for l in 0..Self::N {
            out[n] = start + l as u32;
            n += (bits >> l & 1) as usize;
        }
    }
    /// Lanes true in both masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether any lane of the mask is true.
    fn any(m: Self::Mask) -> bool;
    /// Lanes of `a` where `mask` is true, else of `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// From `rows[l]`, four consecutive values per lane: the transpose of `N` rows of four.
    /// The last row may hold only three readable values when `three` (the fourth lane of the
    /// result is then zero).
    ///
    /// # Safety
    /// Each `rows[l]` points at four readable `f64` (three when `three`).
    unsafe fn columns(rows: &[*const f64], three: bool) -> [Self; 4];
}

/// [`Lanes::compress`] one lane at a time, without branching on the bits.
#[inline(always)]
fn compress_lanes(bits: u32, src: &[u32], out: &mut [u32]) {
    let mut n = 0;
    for (l, &v) in src.iter().enumerate() {
        out[n] = v;
        n += (bits >> l & 1) as usize;
    }
}

/// The AVX2 path: four lanes of `__m256d`.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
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
            unsafe {
                let v = _mm_loadu_si128(src.as_ptr().cast());
                let c =
                    _mm_shuffle_epi8(v, _mm_loadu_si128(COMPRESS[bits as usize].as_ptr().cast()));
                _mm_storeu_si128(out.as_mut_ptr().cast(), c);
            }
        }
        #[inline(always)]
        fn compress_range(bits: u32, start: u32, out: &mut [u32]) {
            assert!(out.len() >= 4 && bits < 16);
            // SAFETY: four values of `out` written; SSSE3 is part of AVX2.
            unsafe {
                let v = _mm_add_epi32(_mm_set1_epi32(start as i32), _mm_setr_epi32(0, 1, 2, 3));
                let c =
                    _mm_shuffle_epi8(v, _mm_loadu_si128(COMPRESS[bits as usize].as_ptr().cast()));
                _mm_storeu_si128(out.as_mut_ptr().cast(), c);
            }
        }
        #[inline(always)]
        fn and(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_and_pd(a, b) }
        }
        #[inline(always)]
        fn any(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) != 0 }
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
                let load = |p: *const f64| {
                    if three {
                        _mm256_maskload_pd(p, _mm256_set_epi64x(0, -1, -1, -1))
                    } else {
                        _mm256_loadu_pd(p)
                    }
                };
                let (r0, r1, r2, r3) = (load(rows[0]), load(rows[1]), load(rows[2]), load(rows[3]));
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
}

/// The AVX-512 path: eight lanes of `__m512d`, with masks in `k` registers.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use std::arch::x86_64::*;

    use super::Lanes;

    /// Eight `f64` lanes in an AVX-512 register. Values of this type are only made inside
    /// functions compiled with AVX-512F and VL, which are entered after
    /// `is_x86_feature_detected!`.
    #[derive(Clone, Copy)]
    pub(crate) struct F64x8(__m512d);

    /// Four values from `p` (the fourth lane zero when `three`, and then not read).
    ///
    /// # Safety
    /// `p` points at four readable `f64` (three when `three`); the CPU has AVX.
    #[inline(always)]
    unsafe fn row(p: *const f64, three: bool) -> __m256d {
        // SAFETY: the caller's contract; a masked load reads only the lanes it keeps.
        unsafe {
            if three {
                _mm256_maskload_pd(p, _mm256_set_epi64x(0, -1, -1, -1))
            } else {
                _mm256_loadu_pd(p)
            }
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
                let c = _mm256_maskz_compress_epi32(bits as __mmask8, v);
                _mm256_storeu_si256(out.as_mut_ptr().cast(), c);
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
                let c = _mm256_maskz_compress_epi32(bits as __mmask8, v);
                _mm256_storeu_si256(out.as_mut_ptr().cast(), c);
            }
        }
        #[inline(always)]
        fn and(a: __mmask8, b: __mmask8) -> __mmask8 {
            a & b
        }
        #[inline(always)]
        fn any(m: __mmask8) -> bool {
            m != 0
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
}

/// The reference path: `N` lanes as a plain array, each operation a loop of scalar
/// operations. Its bits are the scalar law's by construction; the tests check the vector
/// paths against it and against the law itself.
#[cfg(test)]
#[derive(Clone, Copy)]
pub(crate) struct Plain<const N: usize>(pub [f64; N]);

#[cfg(test)]
impl<const N: usize> Plain<N> {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }
    #[inline(always)]
    fn zip(self, b: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], b.0[l])))
    }
}

#[cfg(test)]
impl<const N: usize> Lanes for Plain<N> {
    const N: usize = N;
    type Mask = [bool; N];
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; N])
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        Self(std::array::from_fn(|l| s[l]))
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[..N].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self.zip(b, |x, y| x + y)
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        self.zip(b, |x, y| x - y)
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self.zip(b, |x, y| x * y)
    }
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        self.zip(b, |x, y| x / y)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|x| -x)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn gt(self, b: Self) -> [bool; N] {
        std::array::from_fn(|l| self.0[l] > b.0[l])
    }
    #[inline(always)]
    fn ge(self, b: Self) -> [bool; N] {
        std::array::from_fn(|l| self.0[l] >= b.0[l])
    }
    #[inline(always)]
    fn bits(m: [bool; N]) -> u32 {
        m.iter().rev().fold(0, |acc, &t| (acc << 1) | t as u32)
    }
    #[inline(always)]
    fn and(a: [bool; N], b: [bool; N]) -> [bool; N] {
        std::array::from_fn(|l| a[l] && b[l])
    }
    #[inline(always)]
    fn any(m: [bool; N]) -> bool {
        m.contains(&true)
    }
    #[inline(always)]
    fn select(mask: [bool; N], a: Self, b: Self) -> Self {
        Self(std::array::from_fn(
            |l| if mask[l] { a.0[l] } else { b.0[l] },
        ))
    }
    #[inline(always)]
    unsafe fn columns(rows: &[*const f64], three: bool) -> [Self; 4] {
        let width = if three { 3 } else { 4 };
        std::array::from_fn(|c| {
            Self(std::array::from_fn(|l| {
                // SAFETY: the caller's contract.
                if c < width {
                    unsafe { *rows[l].add(c) }
                } else {
                    0.0
                }
            }))
        })
    }
}
