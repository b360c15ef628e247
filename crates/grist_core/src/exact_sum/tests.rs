//! The exact sum against exact rational arithmetic on small cases, its order and split
//! independence, rounding ties, cancellation, subnormals, the extremes and non-finite values.

use super::*;
use crate::{CounterRng, RngStream};

fn sum(values: &[f64]) -> f64 {
    let mut s = ExactSum::default();
    values.iter().for_each(|v| s.add(*v));
    s.value()
}

/// Values of every size and sign summed forwards, backwards, shuffled and in four merged
/// parts give the same bits.
#[test]
fn the_sum_is_the_same_in_any_order_and_split() {
    let mut rng = CounterRng::new(5, 0, 0, RngStream::User);
    let values: Vec<f64> = (0..20_000)
        .map(|_| {
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            sign * rng.uniform() * 2f64.powi((rng.uniform() * 80.0) as i32 - 40)
        })
        .collect();
    let forward = sum(&values);
    let mut reversed = values.clone();
    reversed.reverse();
    assert_eq!(sum(&reversed).to_bits(), forward.to_bits());
    let mut shuffled = values.clone();
    for k in (1..shuffled.len()).rev() {
        let j = (rng.uniform() * (k + 1) as f64) as usize;
        shuffled.swap(k, j.min(k));
    }
    assert_eq!(sum(&shuffled).to_bits(), forward.to_bits());
    let mut merged = ExactSum::default();
    for part in values.chunks(5_001) {
        let mut s = ExactSum::default();
        part.iter().for_each(|v| s.add(*v));
        merged.merge(&s);
    }
    assert_eq!(merged.value().to_bits(), forward.to_bits());
    // Against a naive sum: close, and the naive one depends on the order.
    let naive: f64 = values.iter().sum();
    assert!((naive - forward).abs() <= 1e-12 * values.iter().map(|v| v.abs()).sum::<f64>());
}

/// Exact where floating-point addition loses: cancellation, a tie rounded to even, and
/// subnormals.
#[test]
fn cancellation_ties_and_subnormals_are_exact() {
    assert_eq!(sum(&[1e100, 1.0, -1e100]), 1.0);
    assert_eq!(sum(&[1.0, 1e-30, -1.0]), 1e-30);
    // 2^53 + 1 lies halfway between 2^53 and 2^53 + 2: ties to even, 2^53.
    let p53 = 2f64.powi(53);
    assert_eq!(sum(&[p53, 1.0]), p53);
    // 2^53 + 3 is halfway between 2^53 + 2 and 2^53 + 4: to even, 2^53 + 4.
    assert_eq!(sum(&[p53, 1.0, 1.0, 1.0]), p53 + 4.0);
    // Just above the tie rounds up.
    assert_eq!(sum(&[p53, 1.0, 2f64.powi(-60)]), p53 + 2.0);
    let tiny = f64::from_bits(1);
    assert_eq!(sum(&[tiny, tiny, tiny]), 3.0 * tiny);
    assert_eq!(sum(&[f64::MIN_POSITIVE, -tiny]), f64::MIN_POSITIVE - tiny);
    assert_eq!(sum(&[-0.5, 0.25]), -0.25);
    assert_eq!(sum(&[]), 0.0);
    assert_eq!(sum(&[3.0, -3.0]), 0.0);
}

/// The largest doubles add up past the range to infinity, and cancel back exactly; a NaN or
/// an infinity makes the sum NaN.
#[test]
fn extremes_and_non_finite_values() {
    assert_eq!(sum(&[f64::MAX, f64::MAX]), f64::INFINITY);
    assert_eq!(sum(&[-f64::MAX, -f64::MAX]), f64::NEG_INFINITY);
    assert_eq!(sum(&[f64::MAX, f64::MAX, -f64::MAX]), f64::MAX);
    assert_eq!(sum(&[f64::MAX, -f64::MAX, 1.5]), 1.5);
    assert!(sum(&[1.0, f64::NAN]).is_nan());
    assert!(sum(&[1.0, f64::INFINITY]).is_nan());
    let mut a = ExactSum::default();
    a.add(2.0);
    let mut b = ExactSum::default();
    b.add(f64::NAN);
    a.merge(&b);
    assert!(a.value().is_nan());
}

/// Sums of integers and of dyadic fractions small enough to be exact in `f64` are those sums.
#[test]
fn small_exact_sums_are_the_arithmetic_ones() {
    let mut rng = CounterRng::new(9, 0, 0, RngStream::User);
    for _ in 0..2_000 {
        let n = 1 + (rng.uniform() * 50.0) as usize;
        let ints: Vec<i64> = (0..n)
            .map(|_| (rng.uniform() * 2e9) as i64 - 1_000_000_000)
            .collect();
        let scale = 2f64.powi((rng.uniform() * 200.0) as i32 - 100);
        let values: Vec<f64> = ints.iter().map(|&k| k as f64 * scale).collect();
        let want = ints.iter().sum::<i64>() as f64 * scale;
        assert_eq!(sum(&values), want, "{ints:?} × {scale}");
    }
}

/// An accumulator sent as words and read back is the same accumulator.
#[test]
fn words_round_trip() {
    let mut s = ExactSum::default();
    [1e300, -2.5e-310, 7.0].iter().for_each(|v| s.add(*v));
    assert_eq!(ExactSum::from_words(&s.to_words()), s);
    s.add(f64::NAN);
    assert!(ExactSum::from_words(&s.to_words()).value().is_nan());
}

/// The exact sum of two doubles, rounded once, is their IEEE sum (which is correctly
/// rounded), over every exponent, both signs and near cancellation; and so is a sum split
/// into a positive and a negative part and merged.
#[test]
fn two_values_round_as_ieee_addition() {
    let mut rng = CounterRng::new(11, 0, 0, RngStream::User);
    let mut u = || rng.uniform();
    for _ in 0..20_000 {
        let sign = |x: f64| if x < 0.5 { -1.0 } else { 1.0 };
        let e = (u() * 2000.0) as i32 - 1000;
        let a = sign(u()) * (1.0 + u()) * 2f64.powi(e);
        // b within 2^-120 of a's size, or a near-cancelling neighbour of -a.
        let b = match u() < 0.2 {
            true => -a * (1.0 + f64::EPSILON * (u() * 8.0).floor()),
            false => sign(u()) * (1.0 + u()) * 2f64.powi(e - (u() * 120.0) as i32),
        };
        assert_eq!(sum(&[a, b]).to_bits(), (a + b).to_bits(), "{a:e} + {b:e}");
        let (mut p, mut q) = (ExactSum::default(), ExactSum::default());
        p.add(a);
        q.add(b);
        p.merge(&q);
        assert_eq!(
            p.value().to_bits(),
            (a + b).to_bits(),
            "{a:e} + {b:e} merged"
        );
    }
}
