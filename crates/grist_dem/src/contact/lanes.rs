//! Vectors of `f64` lanes for the contact law: the operations the law uses, one type per
//! instruction set, so that the law is written once (in `kernel/lane_law.rs`) and compiled
//! for each.
//!
//! Every operation is an IEEE-754 operation on each lane (`+ − × ÷ √`, negation and absolute
//! value by the sign bit, ordered comparisons), with no fused multiply-add: a lane gives the
//! bits the scalar law gives for the same inputs in the same order. Holding the intrinsics here
//! keeps every instruction (and the absence of FMA) in view.
//!
//! Written with `std::arch` rather than a crate such as `pulp` or `multiversion`: the law needs
//! a dozen operations, two transposes and a compress, and the run-time choice is one `match`
//! on [`KernelPath`](super::KernelPath) around one `#[target_feature]` function per path.
//!
//! The workspace denies `unsafe` code. This module (with `lanes/avx2.rs` and
//! `lanes/avx512.rs`), `kernel/blocks.rs` (the row loads) and the AVX2 and AVX-512 entries in
//! `kernel.rs` are the only places allowed it, each block with its reason.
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
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        Self::bits(m) != 0
    }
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

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512;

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
