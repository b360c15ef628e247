//! A sum of `f64` values that is exact, so the same in any order and over any split (the
//! reductions of a decomposed run, issue 19): a fixed-point integer wide enough for every
//! finite double, rounded to the nearest `f64` only when read.
//!
//! Every finite double is an integer multiple of 2⁻¹⁰⁷⁴. The accumulator holds the total in
//! units of 2⁻¹⁰⁷⁴ as a two's-complement integer of [`LIMBS`] 64-bit limbs: 2,098 bits for
//! the largest double, plus headroom for 2⁷⁷ additions of it. Adding a value touches two or
//! three limbs, and a carry runs on only while limbs overflow. Two accumulators merge by
//! integer addition, so partial sums (per thread, per process) combine exactly.

/// Limbs of the accumulator: 2,098 bits of range, a sign bit and 77 bits of headroom (2⁷⁷
/// additions of the largest double).
pub const LIMBS: usize = 34;

/// The exponent of the accumulator's lowest bit: 2⁻¹⁰⁷⁴, the smallest subnormal.
const LOW: i32 = -1074;

/// An exact sum of finite `f64` values (a non-finite value makes the sum NaN).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExactSum {
    /// The total in units of 2⁻¹⁰⁷⁴, two's complement, least significant limb first.
    limbs: [u64; LIMBS],
    /// Whether a NaN or an infinity was added.
    non_finite: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self {
            limbs: [0; LIMBS],
            non_finite: false,
        }
    }
}

impl ExactSum {
    /// Adds `v` exactly.
    pub fn add(&mut self, v: f64) {
        if !v.is_finite() {
            self.non_finite = true;
            return;
        }
        if v == 0.0 {
            return;
        }
        let bits = v.to_bits();
        let exponent = ((bits >> 52) & 0x7ff) as i32;
        let fraction = bits & ((1 << 52) - 1);
        // v = ±mantissa · 2^(e), with e the exponent of the mantissa's lowest bit.
        let (mantissa, e) = if exponent == 0 {
            (fraction, LOW)
        } else {
            (fraction | (1 << 52), exponent - 1075)
        };
        let offset = (e - LOW) as usize;
        let (limb, shift) = (offset / 64, offset % 64);
        let wide = (mantissa as u128) << shift;
        let parts = [wide as u64, (wide >> 64) as u64];
        if v > 0.0 {
            self.add_at(limb, parts);
        } else {
            self.sub_at(limb, parts);
        }
    }

    /// Adds the two limbs `parts` at limb `at`, carrying upwards.
    fn add_at(&mut self, at: usize, parts: [u64; 2]) {
        let mut carry = false;
        for (k, limb) in self.limbs.iter_mut().enumerate().skip(at) {
            let part = parts.get(k - at).copied().unwrap_or(0);
            let (s, c1) = limb.overflowing_add(part);
            let (s, c2) = s.overflowing_add(u64::from(carry));
            *limb = s;
            carry = c1 || c2;
            if !carry && k > at {
                break;
            }
        }
    }

    /// Subtracts the two limbs `parts` at limb `at`, borrowing upwards.
    fn sub_at(&mut self, at: usize, parts: [u64; 2]) {
        let mut borrow = false;
        for (k, limb) in self.limbs.iter_mut().enumerate().skip(at) {
            let part = parts.get(k - at).copied().unwrap_or(0);
            let (s, b1) = limb.overflowing_sub(part);
            let (s, b2) = s.overflowing_sub(u64::from(borrow));
            *limb = s;
            borrow = b1 || b2;
            if !borrow && k > at {
                break;
            }
        }
    }

    /// The accumulator as words (the limbs, then 1 if a non-finite value was added), to send
    /// to another process.
    pub fn to_words(&self) -> Vec<u64> {
        let mut w = self.limbs.to_vec();
        w.push(u64::from(self.non_finite));
        w
    }

    /// The accumulator [`ExactSum::to_words`] gave (missing words are zero).
    pub fn from_words(words: &[u64]) -> Self {
        let mut s = Self::default();
        for (limb, w) in s.limbs.iter_mut().zip(words) {
            *limb = *w;
        }
        s.non_finite = words.get(LIMBS).is_some_and(|&w| w != 0);
        s
    }

    /// Adds the total of `other` (a partial sum of another thread or process).
    pub fn merge(&mut self, other: &ExactSum) {
        self.non_finite |= other.non_finite;
        let mut carry = false;
        for (limb, part) in self.limbs.iter_mut().zip(other.limbs) {
            let (s, c1) = limb.overflowing_add(part);
            let (s, c2) = s.overflowing_add(u64::from(carry));
            *limb = s;
            carry = c1 || c2;
        }
    }

    /// The total, rounded to the nearest `f64` (ties to even); NaN if a non-finite value was
    /// added, ±infinity beyond the largest double.
    pub fn value(&self) -> f64 {
        if self.non_finite {
            return f64::NAN;
        }
        let negative = self.limbs[LIMBS - 1] >> 63 == 1;
        let mut magnitude = self.limbs;
        if negative {
            // Two's complement: invert and add one.
            let mut carry = true;
            for limb in &mut magnitude {
                let (s, c) = (!*limb).overflowing_add(u64::from(carry));
                *limb = s;
                carry = c;
            }
        }
        let value = Self::round(&magnitude);
        if negative { -value } else { value }
    }

    /// The non-negative integer `m` (units of 2⁻¹⁰⁷⁴) rounded to the nearest `f64`.
    fn round(m: &[u64; LIMBS]) -> f64 {
        let Some(top) = (0..LIMBS).rev().find(|&k| m[k] != 0) else {
            return 0.0;
        };
        // The highest set bit's position, counted from bit 0 of limb 0.
        let high = 64 * top + 63 - m[top].leading_zeros() as usize;
        if high < 53 {
            // Below 2^53 units: a subnormal or small normal, exactly representable.
            return m[0] as f64 * f64::from_bits(1);
        }
        // The 54 bits from `high` down (53 kept and one rounding bit), and whether any bit
        // below them is set.
        let bit = |p: usize| (m[p / 64] >> (p % 64)) & 1;
        let low = high - 53;
        let mut kept: u64 = 0;
        for p in (low + 1..=high).rev() {
            kept = (kept << 1) | bit(p);
        }
        let half = bit(low) == 1;
        let sticky = (0..low).any(|p| bit(p) == 1);
        if half && (sticky || kept & 1 == 1) {
            kept += 1;
        }
        // kept · 2^(low + 1 + LOW), exact (kept ≤ 2^53) unless it overflows to infinity.
        let exponent = low as i32 + 1 + LOW;
        if exponent > 1023 {
            return f64::INFINITY;
        }
        kept as f64 * pow2(exponent)
    }
}

/// 2^`e` exactly, for `e` from −1074 to 1023.
fn pow2(e: i32) -> f64 {
    if e >= -1022 {
        f64::from_bits(((e + 1023) as u64) << 52)
    } else {
        f64::from_bits(1 << (e + 1074))
    }
}

#[cfg(test)]
mod tests;
