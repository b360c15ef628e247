//! The domain split into a grid of bricks, one per process (LIGGGHTS `processors`): which
//! grid a rank count gets, which rank owns a point, and which ranks need a ghost copy of a
//! particle within the interaction range of their brick.
//!
//! The inner boundaries along each axis are even at first; [`Bricks::balanced`] moves them
//! so that each slab holds an equal share of a bed (`balance.rs`). Bricks are numbered x
//! fastest: brick `(i, j, k)` of a `px × py × pz` grid is rank
//! `i + px·(j + py·k)`. Along a non-periodic axis the outer bricks reach to infinity, as the
//! domain's edge cells do: a particle outside the box is owned by the brick at its edge.
//! Along a periodic axis a ghost is sent with its wrapped position and distances take the
//! minimum image, so a ghost needs no shift; this asks the period to be at least twice the
//! interaction range, as the minimum image does.

use glam::DVec3;

use crate::{Domain, SimError};

const NAMES: [&str; 3] = ["x", "y", "z"];

/// A grid of bricks over a domain.
#[derive(Clone, Debug, PartialEq)]
pub struct Bricks {
    /// Bricks along x, y and z.
    grid: [usize; 3],
    domain: Domain,
    /// Per axis, the `grid[a] - 1` inner boundaries in increasing order, m; empty: even.
    cuts: [Vec<f64>; 3],
}

impl Bricks {
    /// The grid for `ranks` processes chosen from the domain's shape: of every `px·py·pz =
    /// ranks`, the one whose inner faces have the least total area (the least to exchange,
    /// as LAMMPS chooses); of equal areas, the one that splits x least, then y.
    pub fn choose(domain: &Domain, ranks: usize) -> Result<Self, SimError> {
        if ranks == 0 {
            return Err(SimError::config("ranks", "there must be at least one rank"));
        }
        let l = domain.length();
        let area = |g: [usize; 3]| {
            (g[0] - 1) as f64 * l.y * l.z
                + (g[1] - 1) as f64 * l.x * l.z
                + (g[2] - 1) as f64 * l.x * l.y
        };
        let mut best: Option<([usize; 3], f64)> = None;
        for px in (1..=ranks).filter(|p| ranks.is_multiple_of(*p)) {
            for py in (1..=ranks / px).filter(|p| (ranks / px).is_multiple_of(*p)) {
                let g = [px, py, ranks / px / py];
                let a = area(g);
                if best.is_none_or(|(_, b)| a < b * (1.0 - 1e-12)) {
                    best = Some((g, a));
                }
            }
        }
        let (grid, _) = best.expect("1 × 1 × ranks is always a grid");
        Ok(Self {
            grid,
            domain: *domain,
            cuts: Default::default(),
        })
    }

    /// The grid `grid` for `ranks` processes; errors name `field` (a command's `--procs`) when
    /// a count is zero or the product is not `ranks`.
    pub fn with_grid(
        domain: &Domain,
        grid: [usize; 3],
        ranks: usize,
        field: &str,
    ) -> Result<Self, SimError> {
        if grid.contains(&0) || grid.iter().product::<usize>() != ranks {
            return Err(SimError::config(
                field,
                format!(
                    "a grid of {}x{}x{} bricks is not one brick per rank for {ranks} ranks",
                    grid[0], grid[1], grid[2]
                ),
            ));
        }
        Ok(Self {
            grid,
            domain: *domain,
            cuts: Default::default(),
        })
    }

    /// Reads a grid written `PXxPYxPZ` (`2x1x1`), each count a positive integer.
    pub fn parse_grid(text: &str) -> Result<[usize; 3], String> {
        let parts: Vec<&str> = text.split('x').collect();
        let counts: Option<Vec<usize>> = parts.iter().map(|p| p.trim().parse().ok()).collect();
        match counts.as_deref() {
            Some(&[a, b, c]) if a > 0 && b > 0 && c > 0 => Ok([a, b, c]),
            _ => Err(format!(
                "`{text}` is not a grid of bricks: write three positive counts as `2x1x1`"
            )),
        }
    }

    /// Bricks along x, y and z.
    pub fn grid(&self) -> [usize; 3] {
        self.grid
    }

    /// Number of bricks (ranks).
    pub fn len(&self) -> usize {
        self.grid.iter().product()
    }

    /// Whether there are no bricks (never: a grid has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rank of brick `b` (x fastest).
    pub fn rank_of(&self, b: [usize; 3]) -> usize {
        b[0] + self.grid[0] * (b[1] + self.grid[1] * b[2])
    }

    /// The brick of `rank`.
    pub fn brick_of(&self, rank: usize) -> [usize; 3] {
        let [px, py, _] = self.grid;
        [rank % px, (rank / px) % py, rank / (px * py)]
    }

    /// The `k`-th of the `grid[a] + 1` brick boundaries along axis `a`, m (the domain's edges
    /// at `0` and `grid[a]`).
    fn boundary(&self, a: usize, k: usize) -> f64 {
        let (lo, hi, n) = (self.domain.lo[a], self.domain.hi[a], self.grid[a]);
        match (k, self.cuts[a].get(k.wrapping_sub(1))) {
            (0, _) => lo,
            _ if k >= n => hi,
            (_, Some(&cut)) => cut,
            _ => lo + (hi - lo) * (k as f64 / n as f64),
        }
    }

    /// The box `[lo, hi)` of `rank`'s brick within the domain, m.
    pub fn bounds(&self, rank: usize) -> (DVec3, DVec3) {
        let b = self.brick_of(rank);
        let lo = DVec3::from_array([0, 1, 2].map(|a| self.boundary(a, b[a])));
        let hi = DVec3::from_array([0, 1, 2].map(|a| self.boundary(a, b[a] + 1)));
        (lo, hi)
    }

    /// The index along axis `a` of the brick holding coordinate `x` (m): the last whose lower
    /// boundary is at or below it, the edge bricks taking what lies beyond the domain.
    fn index(&self, a: usize, x: f64) -> usize {
        let n = self.grid[a];
        let (lo, hi) = (self.domain.lo[a], self.domain.hi[a]);
        let guess = ((x - lo) / (hi - lo) * n as f64).max(0.0) as usize;
        let mut k = guess.min(n - 1);
        // The guess from even boundaries can be off (by round-off, or by boundaries that were
        // moved); settle it against the boundaries themselves, so that `owner` and `bounds`
        // agree to the bit.
        while k > 0 && x < self.boundary(a, k) {
            k -= 1;
        }
        while k + 1 < n && x >= self.boundary(a, k + 1) {
            k += 1;
        }
        k
    }

    /// The rank that owns a particle centred at `x` (m; wrapped along periodic axes).
    pub fn owner(&self, x: DVec3) -> usize {
        self.rank_of([0, 1, 2].map(|a| self.index(a, x[a])))
    }

    /// Checks that every brick is at least `range` (m, the contact cut-off plus the skin)
    /// across, so that a ghost is needed only by the bricks next to its owner's; errors name
    /// `field` (`--procs`).
    pub fn check_range(&self, range: f64, field: &str) -> Result<(), SimError> {
        for a in (0..3).filter(|&a| self.grid[a] > 1) {
            let width = (0..self.grid[a])
                .map(|k| self.boundary(a, k + 1) - self.boundary(a, k))
                .fold(f64::INFINITY, f64::min);
            if width < range {
                return Err(SimError::config(
                    field,
                    format!(
                        "{} bricks along {} are {width:e} m wide, less than the interaction range of {range:e} m (the largest contact distance plus the skin): use fewer bricks along {}",
                        self.grid[a], NAMES[a], NAMES[a]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// How far (m) `x` lies outside `rank`'s brick along axis `a` (zero inside), the minimum
    /// image along a periodic axis; the edge bricks of a non-periodic axis reach to infinity.
    fn gap(&self, rank: usize, a: usize, x: f64) -> f64 {
        let b = self.brick_of(rank)[a];
        let n = self.grid[a];
        let (lo, hi) = (self.boundary(a, b), self.boundary(a, b + 1));
        if self.domain.periodic[a] {
            let l = self.domain.hi[a] - self.domain.lo[a];
            let mut d = x - 0.5 * (lo + hi);
            d -= l * (d / l).round();
            return (d.abs() - 0.5 * (hi - lo)).max(0.0);
        }
        let below = if b == 0 { 0.0 } else { lo - x };
        let above = if b + 1 == n { 0.0 } else { x - hi };
        below.max(above).max(0.0)
    }

    /// The ranks other than its owner's that need a ghost copy of a particle centred at `x`
    /// (m): those whose brick lies closer than `range` (m) along every axis, into `out`
    /// (cleared first) in increasing rank order. Along an axis of one brick no ghost is
    /// needed: the minimum image finds the particle's partners across a periodic boundary.
    pub fn ghost_ranks(&self, x: DVec3, range: f64, out: &mut Vec<usize>) {
        out.clear();
        let own = self.brick_of(self.owner(x));
        // Along each axis, the owner's brick and its neighbours (across a periodic boundary
        // too), each once.
        let near = |a: usize| -> Vec<usize> {
            let (n, k) = (self.grid[a] as isize, own[a] as isize);
            let mut ks = vec![own[a]];
            for m in [k - 1, k + 1] {
                let m = if self.domain.periodic[a] {
                    m.rem_euclid(n)
                } else {
                    m
                };
                if (0..n).contains(&m) && !ks.contains(&(m as usize)) {
                    ks.push(m as usize);
                }
            }
            ks
        };
        let [xs, ys, zs] = [near(0), near(1), near(2)];
        for &k in &zs {
            for &j in &ys {
                for &i in &xs {
                    let rank = self.rank_of([i, j, k]);
                    if [i, j, k] != own && (0..3).all(|a| self.gap(rank, a, x[a]) < range) {
                        out.push(rank);
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

mod balance;
pub use balance::BINS;

#[cfg(test)]
mod tests;
