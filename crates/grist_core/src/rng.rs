//! Counter-based random numbers keyed by (seed, particle id, step, stream).
//!
//! Every draw is a pure function of its key and its position in the sequence, so results do not
//! depend on thread count, particle order or how a run was split across restarts.

use std::convert::Infallible;

use rand::TryRng;

/// Independent uses of randomness; each gets its own key space.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum RngStream {
    /// Initial insertion of particles (`Pack`, `Lattice`).
    Insertion = 1,
    /// Pouring during a run.
    Pour = 2,
    /// Steady-state random walk.
    RandomWalk = 3,
    /// The starting fluctuation of the correlated random walk.
    Fluctuation = 4,
    /// Anything a user plugin needs (tests, custom systems).
    User = 100,
}

/// The key of one step of one stream, mixed once per step: the generators of its particles
/// then cost one mix each ([`StepKey::particle`]) instead of four. Its streams differ from
/// [`CounterRng::new`]'s (the words are mixed in another order).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepKey(u64);

impl StepKey {
    /// The key of `step` in `stream` for the run's `seed`.
    pub fn new(seed: u64, step: u64, stream: RngStream) -> Self {
        let mut k = mix64(seed ^ GOLDEN);
        k = mix64(k ^ (stream as u64).wrapping_mul(0xA076_1D64_78BD_642F));
        k = mix64(k ^ step.wrapping_mul(0xCA5A_8263_9512_1157));
        Self(k)
    }

    /// The generator of particle `id` in this step.
    #[inline]
    pub fn particle(&self, id: u64) -> CounterRng {
        CounterRng::from_step(self, id)
    }
}

/// `SplitMix64` finaliser: a bijective 64-bit mixer with full avalanche.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// A random generator whose sequence is fully determined by `(seed, id, step, stream)`.
///
/// The n-th output is `mix64(key + (n+1)·φ)` (`SplitMix64` over a keyed counter), where the key is
/// a chained mix of the four key words. It implements [`rand::Rng`], so every `rand_distr`
/// distribution can draw from it.
#[derive(Clone, Debug)]
pub struct CounterRng {
    key: u64,
    counter: u64,
}

impl CounterRng {
    /// The generator for one particle (or object) `id` at `step` in `stream`.
    pub fn new(seed: u64, id: u64, step: u64, stream: RngStream) -> Self {
        let mut k = mix64(seed ^ GOLDEN);
        k = mix64(k ^ id.wrapping_mul(0xD6E8_FEB8_6659_FD93));
        k = mix64(k ^ step.wrapping_mul(0xCA5A_8263_9512_1157));
        k = mix64(k ^ (stream as u64).wrapping_mul(0xA076_1D64_78BD_642F));
        Self { key: k, counter: 0 }
    }

    /// The generator for particle `id` of a step whose key is `step` (see [`StepKey`]).
    #[inline]
    pub fn from_step(step: &StepKey, id: u64) -> Self {
        Self {
            key: mix64(step.0 ^ id.wrapping_mul(0xD6E8_FEB8_6659_FD93)),
            counter: 0,
        }
    }

    /// Next 64 random bits.
    #[inline]
    pub fn next_bits(&mut self) -> u64 {
        self.counter = self.counter.wrapping_add(1);
        mix64(self.key.wrapping_add(self.counter.wrapping_mul(GOLDEN)))
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_bits() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

impl TryRng for CounterRng {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.next_bits() >> 32) as u32)
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next_bits())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let bytes = self.next_bits().to_le_bytes();
            chunk.copy_from_slice(&bytes[..chunk.len()]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_key_same_sequence_different_key_different_sequence() {
        let a: Vec<u64> = {
            let mut r = CounterRng::new(7, 3, 10, RngStream::RandomWalk);
            (0..4).map(|_| r.next_bits()).collect()
        };
        let mut r = CounterRng::new(7, 3, 10, RngStream::RandomWalk);
        let b: Vec<u64> = (0..4).map(|_| r.next_bits()).collect();
        assert_eq!(a, b);
        let mut r = CounterRng::new(7, 4, 10, RngStream::RandomWalk);
        assert_ne!(a[0], r.next_bits());
    }

    #[test]
    fn uniform_mean_and_variance() {
        let mut r = CounterRng::new(1, 2, 3, RngStream::User);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            s += u;
            s2 += u * u;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // standard error of the mean is 0.29/sqrt(n) = 6.5e-4
        assert!((mean - 0.5).abs() < 4e-3, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "var {var}");
    }
}
