//! Standard normal deviates, two from each 64-bit draw of a [`CounterRng`]: the ziggurat of
//! Marsaglia and Tsang (2000, *J. Stat. Softw.* 5(8)) with 256 layers, on 32-bit halves.
//!
//! Each half of a draw gives one deviate: its low 8 bits choose the layer and its upper 24 bits
//! (signed) the point in it, so the layer and the value use different bits (Doornik 2005 showed
//! that the original's reuse of the layer bits in the value is detectable). About 98.6 % of
//! the deviates take the fast path, one comparison and one multiplication; the rest take the
//! wedge test or the tail (beyond `r = 3.6542`), which draw further words from the same
//! generator, so every deviate is still a pure function of the generator's key. Values are
//! exact draws from the normal distribution up to the 2⁻²³ resolution of the point in the
//! layer.

use std::sync::LazyLock;

use crate::CounterRng;

/// Number of layers.
const LAYERS: usize = 256;
/// Start of the tail, the rightmost layer's edge.
const R: f64 = 3.654_152_885_361_009;
/// Area of each layer (and of the base strip with the tail).
const AREA: f64 = 4.928_673_233_99e-3;
/// Scale of the signed 24-bit point in a layer.
const SCALE: f64 = (1u64 << 23) as f64;

/// The ziggurat's tables.
pub struct Ziggurat {
    /// Per layer: the bound on `|point|` below which a point lies inside the next layer's
    /// width, in units of the point.
    k: [u32; LAYERS],
    /// Per layer: the layer's right edge over [`SCALE`].
    w: [f64; LAYERS],
    /// Per layer: the density `e^{−x²/2}` at the layer's right edge.
    f: [f64; LAYERS],
}

impl Ziggurat {
    /// Builds the tables (Marsaglia and Tsang's `zigset`, for the 24-bit point).
    fn new() -> Self {
        let mut z = Self {
            k: [0; LAYERS],
            w: [0.0; LAYERS],
            f: [0.0; LAYERS],
        };
        let mut d = R;
        let mut t = d;
        let q = AREA / (-0.5 * d * d).exp();
        z.k[0] = (d / q * SCALE) as u32;
        z.k[1] = 0;
        z.w[0] = q / SCALE;
        z.w[LAYERS - 1] = d / SCALE;
        z.f[0] = 1.0;
        z.f[LAYERS - 1] = (-0.5 * d * d).exp();
        for i in (1..LAYERS - 1).rev() {
            d = (-2.0 * (AREA / d + (-0.5 * d * d).exp()).ln()).sqrt();
            z.k[i + 1] = (d / t * SCALE) as u32;
            t = d;
            z.f[i] = (-0.5 * d * d).exp();
            z.w[i] = d / SCALE;
        }
        z
    }

    /// One deviate from the 32-bit half `bits`, drawing from `rng` when it misses the fast
    /// path.
    #[inline(always)]
    fn deviate(&self, bits: u32, rng: &mut CounterRng) -> f64 {
        let layer = (bits & 0xff) as usize;
        let point = (bits as i32) >> 8;
        if point.unsigned_abs() < self.k[layer] {
            return f64::from(point) * self.w[layer];
        }
        self.slow(layer, point, rng)
    }

    /// The wedge and tail of the ziggurat (`nfix`), for a point that missed the fast path.
    #[cold]
    #[inline(never)]
    fn slow(&self, mut layer: usize, mut point: i32, rng: &mut CounterRng) -> f64 {
        loop {
            let x = f64::from(point) * self.w[layer];
            if layer == 0 {
                return self.tail(point < 0, rng);
            }
            let below = self.f[layer] + rng.uniform() * (self.f[layer - 1] - self.f[layer]);
            if self.under_curve(layer, x, below) {
                return x;
            }
            let bits = rng.next_bits() as u32;
            layer = (bits & 0xff) as usize;
            point = (bits as i32) >> 8;
            if point.unsigned_abs() < self.k[layer] {
                return f64::from(point) * self.w[layer];
            }
        }
    }

    /// Whether the point `(x, y)` of layer `i`'s wedge lies under the density, `y <
    /// e^{−x²/2}`: by [`Ziggurat::bounds_decide`] where it can, by the exponential where not.
    #[inline]
    fn under_curve(&self, i: usize, x: f64, y: f64) -> bool {
        self.bounds_decide(i, x, y)
            .unwrap_or_else(|| y < (-0.5 * x * x).exp())
    }

    /// Whether `(x, y)` of layer `i`'s wedge lies under the density, where cheap bounds tell.
    /// Between the wedge's edges `a < |x| < b` the density lies between its chord and its
    /// tangents at `a` and `b` (below the chord and above the tangents where it is convex,
    /// `|x| ≥ 1`; the other way round where it is concave): a point clearly below the lower
    /// bound or above the upper one is decided, the rest (the thin band between the bounds,
    /// and the wedge across `|x| = 1`) is `None`. The margin keeps every decision the
    /// exponential's, to the bit.
    #[inline]
    fn bounds_decide(&self, i: usize, x: f64, y: f64) -> Option<bool> {
        const MARGIN: f64 = 1e-9;
        let x = x.abs();
        let a = if i == 1 { 0.0 } else { self.w[i - 1] * SCALE };
        let b = self.w[i] * SCALE;
        if !(a < x && x < b && (a >= 1.0 || b <= 1.0)) {
            return None;
        }
        let (fa, fb) = (self.f[i - 1], self.f[i]);
        let chord = fa + (x - a) * (fb - fa) / (b - a);
        let (ta, tb) = (fa * (1.0 - a * (x - a)), fb * (1.0 - b * (x - b)));
        let (lower, upper) = match a >= 1.0 {
            true => (ta.max(tb), chord),
            false => (chord, ta.min(tb)),
        };
        if y < lower - MARGIN {
            Some(true)
        } else if y > upper + MARGIN {
            Some(false)
        } else {
            None
        }
    }

    /// A deviate from the tail beyond `R` (Marsaglia 1964), negative when `negative`.
    fn tail(&self, negative: bool, rng: &mut CounterRng) -> f64 {
        loop {
            // 1 − u lies in (0, 1], so the logarithms are finite.
            let x = -(1.0 - rng.uniform()).ln() / R;
            let y = -(1.0 - rng.uniform()).ln();
            if 2.0 * y >= x * x {
                return if negative { -(R + x) } else { R + x };
            }
        }
    }
}

/// The tables, built on first use.
pub static ZIGGURAT: LazyLock<Ziggurat> = LazyLock::new(Ziggurat::new);

impl CounterRng {
    /// Two independent standard normal deviates from one 64-bit draw (more only in the ~1.4 %
    /// of cases that miss the ziggurat's fast path), with the tables `z` ([`ZIGGURAT`]).
    #[inline(always)]
    pub fn normal_pair(&mut self, z: &Ziggurat) -> (f64, f64) {
        let bits = self.next_bits();
        let a = z.deviate((bits >> 32) as u32, self);
        let b = z.deviate(bits as u32, self);
        (a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RngStream;

    /// The standard normal distribution function at `q` (values to 10 digits).
    const PHI: [(f64, f64); 9] = [
        (-3.0, 0.001_349_898_0),
        (-2.0, 0.022_750_131_9),
        (-1.0, 0.158_655_253_9),
        (-0.5, 0.308_537_538_7),
        (0.0, 0.5),
        (0.25, 0.598_706_325_7),
        (1.0, 0.841_344_746_1),
        (2.5, 0.993_790_334_7),
        (3.5, 0.999_767_370_9),
    ];

    /// 4·10⁶ deviates: mean, variance, kurtosis and the distribution function at nine points
    /// (two of them in the tail beyond `R`), each within five standard errors.
    #[test]
    fn deviates_follow_the_standard_normal_distribution() {
        let n = 2_000_000u64;
        let z = &*ZIGGURAT;
        let mut below = [0u64; PHI.len()];
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for id in 0..n {
            let (a, b) = CounterRng::new(3, id, 1, RngStream::User).normal_pair(z);
            for x in [a, b] {
                s1 += x;
                s2 += x * x;
                s4 += x * x * x * x;
                for (count, (q, _)) in below.iter_mut().zip(PHI) {
                    *count += u64::from(x < q);
                }
            }
        }
        let m = (2 * n) as f64;
        let (mean, var, kurt) = (s1 / m, s2 / m, s4 / m);
        assert!(mean.abs() < 5.0 / m.sqrt(), "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / m).sqrt(), "variance {var}");
        assert!(
            (kurt - 3.0).abs() < 5.0 * (96.0 / m).sqrt(),
            "fourth moment {kurt}"
        );
        for (count, (q, p)) in below.iter().zip(PHI) {
            let got = *count as f64 / m;
            let se = (p * (1.0 - p) / m).sqrt().max(1.0 / m);
            assert!((got - p).abs() < 5.0 * se, "P(x < {q}) = {got}, want {p}");
        }
    }

    /// The tables close: the layers' edges rise from the top layer's to `R`, and the top
    /// layer, `[0, x₁] × [f(x₁), 1]`, has the area of every other layer.
    /// The wedge test decides as the exponential does, for points all over every layer's
    /// wedge, and the bounds spare the exponential for most of them.
    #[test]
    fn the_wedge_test_is_the_exponentials() {
        let z = &*ZIGGURAT;
        let mut rng = CounterRng::new(5, 0, 0, RngStream::User);
        let (mut n, mut spared) = (0, 0);
        for i in 1..LAYERS {
            let a = if i == 1 { 0.0 } else { z.w[i - 1] * SCALE };
            let b = z.w[i] * SCALE;
            for _ in 0..2000 {
                let x = a + rng.uniform() * (b - a);
                let y = z.f[i] + rng.uniform() * (z.f[i - 1] - z.f[i]);
                let exact = y < (-0.5 * x * x).exp();
                for x in [x, -x] {
                    let decided = z.bounds_decide(i, x, y);
                    assert!(
                        decided.is_none_or(|d| d == exact),
                        "layer {i}, x = {x}, y = {y}"
                    );
                    assert_eq!(z.under_curve(i, x, y), exact);
                    n += 1;
                    spared += usize::from(decided.is_some());
                }
            }
        }
        assert!(spared as f64 > 0.95 * n as f64, "{spared} of {n}");
    }

    #[test]
    fn the_tables_close() {
        let z = &*ZIGGURAT;
        assert!((z.w[LAYERS - 1] * SCALE - R).abs() < 1e-12);
        assert!(z.w.windows(2).skip(1).all(|p| p[0] < p[1]));
        let top = z.w[1] * SCALE * (z.f[0] - z.f[1]);
        assert!((top / AREA - 1.0).abs() < 1e-6, "top layer area {top}");
    }
}
