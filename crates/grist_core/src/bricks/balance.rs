//! Brick boundaries moved to balance a bed (LIGGGHTS `balance` and `fix balance` with `x`,
//! `y` and `z` cuts): along each split axis the inner boundaries go to the quantiles of the
//! particles' coordinates (from a histogram the processes sum exactly), so that each slab of
//! bricks holds an equal share of them, and then apart to at least the interaction range,
//! so that a ghost is still needed only next door.
//!
//! The boundaries are a tensor grid (one set per axis, as in LIGGGHTS), which evens the
//! bricks of a bed whose density varies along the axes (a drum's bed in its lower half, a
//! hopper's fill), not of every bed. The cuts depend on the positions alone, so every
//! process that holds the same positions chooses the same bricks; the physics does not
//! depend on the bricks at all (a run has the same bits on any grid).

use glam::DVec3;

use super::Bricks;

/// Bins per axis of the histograms that place the boundaries (a boundary lands within a
/// 1/1024 of the domain's length of its quantile).
pub const BINS: usize = 1024;

impl Bricks {
    /// Per split axis, how many of `points` (m; wrapped along periodic axes) lie in each of
    /// [`BINS`] even bins across the domain (empty for an axis of one brick): what
    /// [`Bricks::balanced`] places the boundaries by. Integer counts, so the processes'
    /// histograms add up exactly ([`crate::ranks::Ranks::sum_counts`]).
    pub fn histograms(&self, points: impl Iterator<Item = DVec3>) -> [Vec<u64>; 3] {
        let mut h: [Vec<u64>; 3] =
            [0, 1, 2].map(|a| vec![0; if self.grid[a] > 1 { BINS } else { 0 }]);
        for p in points {
            for (a, counts) in h.iter_mut().enumerate().filter(|(_, c)| !c.is_empty()) {
                let (lo, hi) = (self.domain.lo[a], self.domain.hi[a]);
                let k = ((p[a] - lo) / (hi - lo) * BINS as f64).clamp(0.0, (BINS - 1) as f64);
                counts[k as usize] += 1;
            }
        }
        h
    }

    /// These bricks with the inner boundaries of each split axis at the quantiles of
    /// `counts` (the [`Bricks::histograms`] of a bed, over every process), interpolated
    /// within a bin, and at least `range` (m) apart; an axis keeps even boundaries when its
    /// histogram is empty or when they cannot be `range` apart.
    pub fn balanced(mut self, counts: &[Vec<u64>; 3], range: f64) -> Self {
        for (a, h) in counts.iter().enumerate() {
            let n = self.grid[a];
            let total: u64 = h.iter().sum();
            if n < 2 || h.len() != BINS || total == 0 {
                self.cuts[a].clear();
                continue;
            }
            let (lo, hi) = (self.domain.lo[a], self.domain.hi[a]);
            let width = (hi - lo) / BINS as f64;
            let mut cuts = Vec::with_capacity(n - 1);
            let (mut below, mut bin) = (0u64, 0usize);
            for k in 1..n {
                let want = (total as f64) * k as f64 / n as f64;
                while bin + 1 < BINS && (below + h[bin]) as f64 <= want {
                    below += h[bin];
                    bin += 1;
                }
                let inside = ((want - below as f64) / h[bin].max(1) as f64).clamp(0.0, 1.0);
                cuts.push(lo + width * (bin as f64 + inside));
            }
            self.cuts[a] = spaced(cuts, lo, hi, range).unwrap_or_default();
        }
        self
    }

    /// The largest particle count of a process over the mean, from every process's count
    /// (1 for an even load, the process count when one process holds every particle).
    pub fn imbalance(counts: &[u64]) -> f64 {
        let total: u64 = counts.iter().sum();
        let max = counts.iter().copied().max().unwrap_or(0);
        match total {
            0 => 1.0,
            _ => max as f64 * counts.len() as f64 / total as f64,
        }
    }
}

/// The increasing boundaries `cuts` inside `(lo, hi)` moved the least way to be at least
/// `range` apart and from `lo` and `hi` (by a hair more, so that round-off in the widths
/// cannot make one short): pushed up from below, then down from above; `None` when `hi - lo`
/// cannot hold them.
fn spaced(mut cuts: Vec<f64>, lo: f64, hi: f64, range: f64) -> Option<Vec<f64>> {
    let gap = range * (1.0 + 1e-9);
    let mut below = lo;
    for c in &mut cuts {
        *c = c.max(below + gap);
        below = *c;
    }
    let mut above = hi;
    for c in cuts.iter_mut().rev() {
        *c = c.min(above - gap);
        above = *c;
    }
    let mut edges = std::iter::once(lo).chain(cuts.iter().copied()).chain([hi]);
    let first = edges.next()?;
    let apart = edges
        .try_fold(first, |prev, e| (e - prev >= range).then_some(e))
        .is_some();
    apart.then_some(cuts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Domain;

    fn bed_in_lower_quarter(n: usize) -> Vec<DVec3> {
        (0..n)
            .map(|k| {
                let u = (k as f64 + 0.5) / n as f64;
                DVec3::new(0.5, 0.5, 0.25 * u)
            })
            .collect()
    }

    /// A bed in the lower quarter of a tall box on 4 bricks along z: each brick owns a
    /// quarter of it (even bricks would give the lowest all of it), the boundaries are at
    /// least the range apart, and a point on a boundary belongs to the brick above it.
    #[test]
    fn the_boundaries_share_the_bed_out_evenly() {
        let d = Domain::new(DVec3::ZERO, DVec3::ONE, [false; 3]);
        let even = Bricks::with_grid(&d, [1, 1, 4], 4, "--procs").unwrap();
        let bed = bed_in_lower_quarter(4000);
        let count = |b: &Bricks| {
            let mut n = [0; 4];
            bed.iter().for_each(|p| n[b.owner(*p)] += 1);
            n
        };
        assert_eq!(count(&even), [4000, 0, 0, 0]);
        let h = even.histograms(bed.iter().copied());
        let balanced = even.clone().balanced(&h, 0.01);
        for n in count(&balanced) {
            assert!((n as i64 - 1000).abs() <= 4, "{:?}", count(&balanced));
        }
        assert!(balanced.check_range(0.01, "--procs").is_ok());
        let (lo, _) = balanced.bounds(2);
        assert_eq!(balanced.owner(DVec3::new(0.5, 0.5, lo.z)), 2);
        // The range keeps the boundaries apart: 0.1 m bricks, the lowest three at the range.
        let wide = even.clone().balanced(&h, 0.1);
        let lows: Vec<f64> = (0..4).map(|r| wide.bounds(r).0.z).collect();
        assert_eq!(lows.len(), 4);
        for w in lows.windows(2) {
            assert!(w[1] - w[0] >= 0.1 - 1e-15, "{lows:?}");
        }
        assert!(wide.check_range(0.1, "--procs").is_ok());
        // Too wide a range for 4 bricks, or no points: even boundaries.
        assert_eq!(even.clone().balanced(&h, 0.3), even);
        let none = even.histograms(std::iter::empty());
        assert_eq!(even.clone().balanced(&none, 0.01), even);
        assert_eq!(Bricks::imbalance(&count(&even)), 4.0);
        assert!(Bricks::imbalance(&count(&balanced)) < 1.01);
    }

    /// Boundaries too close are pushed apart the least way, those far enough apart stay.
    #[test]
    fn spacing_moves_the_boundaries_the_least_way() {
        let got = spaced(vec![0.1, 0.1, 0.9], 0.0, 1.0, 0.2).unwrap();
        for (g, want) in got.iter().zip([0.2, 0.4, 0.8]) {
            assert!((g - want).abs() < 1e-8, "{got:?}");
        }
        assert_eq!(spaced(vec![0.5], 0.0, 1.0, 0.2), Some(vec![0.5]));
        assert_eq!(spaced(vec![0.5, 0.5], 0.0, 1.0, 0.4), None);
    }
}
