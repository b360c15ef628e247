//! A sum of `f64` values that is exact, so the same in any order and over any split (the
//! reductions of a decomposed run, issue 19): a fixed-point integer wide enough for every
//! finite double, rounded to the nearest `f64` only when read.
//!
//! Every finite double is an integer multiple of 2⁻¹⁰⁷⁴. The accumulator holds the positive
//! and the negative values' totals apart, each in units of 2⁻¹⁰⁷⁴ as an integer of
//! [`LIMBS`] 64-bit limbs: 2,098 bits for the largest double, plus headroom for 2⁷⁷
//! additions of it. Adding a value touches two limbs of one total, and a carry runs on only
//! while limbs overflow (rarely: the two totals never cross zero, so there are no long runs
//! of borrows). Reading the sum subtracts the two totals once. Two accumulators merge by
//! integer addition, so partial sums (per thread, per process) combine exactly.

/// Limbs of each total: 2,098 bits of range, a sign bit and 77 bits of headroom (2⁷⁷
/// additions of the largest double).
pub const LIMBS: usize = 34;

/// The exponent of the accumulator's lowest bit: 2⁻¹⁰⁷⁴, the smallest subnormal.
const LOW: i32 = -1074;

/// An exact sum of finite `f64` values (a non-finite value makes the sum NaN).
#[derive(Clone, Debug)]
pub struct ExactSum {
    /// The total of the positive values (or a merged signed total, two's complement), in
    /// units of 2⁻¹⁰⁷⁴, least significant limb first.
    plus: [u64; LIMBS],
    /// The total of the negative values' magnitudes, in the same units.
    minus: [u64; LIMBS],
    /// Whether a NaN or an infinity was added.
    non_finite: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self {
            plus: [0; LIMBS],
            minus: [0; LIMBS],
            non_finite: false,
        }
    }
}

/// Two sums are equal when their totals are (however they were split into parts).
impl PartialEq for ExactSum {
    fn eq(&self, other: &Self) -> bool {
        self.non_finite == other.non_finite && self.total() == other.total()
    }
}

impl Eq for ExactSum {}

impl ExactSum {
    /// Adds `v` exactly.
    #[inline]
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
        // |v| = mantissa · 2^(e), with e the exponent of the mantissa's lowest bit.
        let (mantissa, e) = if exponent == 0 {
            (fraction, LOW)
        } else {
            (fraction | (1 << 52), exponent - 1075)
        };
        let offset = (e - LOW) as usize;
        let (limb, shift) = (offset / 64, offset % 64);
        let wide = (mantissa as u128) << shift;
        let total = if v > 0.0 {
            &mut self.plus
        } else {
            &mut self.minus
        };
        add_at(total, limb, [wide as u64, (wide >> 64) as u64]);
    }

    /// The signed total, two's complement: the positive total minus the negative one.
    fn total(&self) -> [u64; LIMBS] {
        let mut out = self.plus;
        let mut borrow = false;
        for (limb, part) in out.iter_mut().zip(self.minus) {
            let (d, b1) = limb.overflowing_sub(part);
            let (d, b2) = d.overflowing_sub(u64::from(borrow));
            *limb = d;
            borrow = b1 || b2;
        }
        out
    }

    /// The accumulator as words (the signed total's limbs, then 1 if a non-finite value was
    /// added), to send to another process.
    pub fn to_words(&self) -> Vec<u64> {
        let mut w = self.total().to_vec();
        w.push(u64::from(self.non_finite));
        w
    }

    /// The accumulator [`ExactSum::to_words`] gave (missing words are zero).
    pub fn from_words(words: &[u64]) -> Self {
        let mut s = Self::default();
        for (limb, w) in s.plus.iter_mut().zip(words) {
            *limb = *w;
        }
        s.non_finite = words.get(LIMBS).is_some_and(|&w| w != 0);
        s
    }

    /// Adds the total of `other` (a partial sum of another thread or process).
    pub fn merge(&mut self, other: &ExactSum) {
        self.non_finite |= other.non_finite;
        add_limbs(&mut self.plus, &other.plus);
        add_limbs(&mut self.minus, &other.minus);
    }

    /// The total, rounded to the nearest `f64` (ties to even); NaN if a non-finite value was
    /// added, ±infinity beyond the largest double.
    pub fn value(&self) -> f64 {
        if self.non_finite {
            return f64::NAN;
        }
        let mut magnitude = self.total();
        let negative = magnitude[LIMBS - 1] >> 63 == 1;
        if negative {
            // Two's complement: invert and add one.
            let mut carry = true;
            for limb in &mut magnitude {
                let (s, c) = (!*limb).overflowing_add(u64::from(carry));
                *limb = s;
                carry = c;
            }
        }
        let value = round(&magnitude);
        if negative { -value } else { value }
    }
}

/// Adds the two limbs `parts` to `total` at limb `at`, carrying upwards.
#[inline]
fn add_at(total: &mut [u64; LIMBS], at: usize, parts: [u64; 2]) {
    let (s, c0) = total[at].overflowing_add(parts[0]);
    total[at] = s;
    let mut carry = c0;
    if at + 1 < LIMBS {
        let (s, c1) = total[at + 1].overflowing_add(parts[1]);
        let (s, c2) = s.overflowing_add(u64::from(carry));
        total[at + 1] = s;
        carry = c1 || c2;
    }
    let mut k = at + 2;
    while carry && k < LIMBS {
        let (s, c) = total[k].overflowing_add(1);
        total[k] = s;
        carry = c;
        k += 1;
    }
}

/// Adds `other` to `total`, limb by limb with the carry (two's complement wraps).
fn add_limbs(total: &mut [u64; LIMBS], other: &[u64; LIMBS]) {
    let mut carry = false;
    for (limb, part) in total.iter_mut().zip(other) {
        let (s, c1) = limb.overflowing_add(*part);
        let (s, c2) = s.overflowing_add(u64::from(carry));
        *limb = s;
        carry = c1 || c2;
    }
}

/// The bits `lo..lo + 64` of the integer `m` (zero beyond its top).
fn bits_from(m: &[u64; LIMBS], lo: usize) -> u64 {
    let (k, shift) = (lo / 64, lo % 64);
    let low = m.get(k).map_or(0, |w| w >> shift);
    let high = match shift {
        0 => 0,
        _ => m.get(k + 1).map_or(0, |w| w << (64 - shift)),
    };
    low | high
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
    // The 53 bits from `high` down, the rounding bit below them, and whether any bit below
    // that is set.
    let low = high - 53;
    let mut kept = bits_from(m, low + 1) & ((1 << 53) - 1);
    let half = bits_from(m, low) & 1 == 1;
    let (k, shift) = (low / 64, low % 64);
    let sticky = m[..k].iter().any(|&w| w != 0) || m[k] & ((1u64 << shift) - 1) != 0;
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
