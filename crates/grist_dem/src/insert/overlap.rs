//! A spatial index of placed spheres for non-overlapping insertion (minimum image on periodic
//! axes), with a bitmap of the centre space already closed to new spheres.

use glam::DVec3;
use grist_core::Domain;

use super::covered::Covered;
use crate::grid::CellGrid;
use crate::huge_pages::huge_vec;
use crate::prefetch::prefetch;

/// No sphere: the end of a cell's chain.
const NONE: u32 = u32::MAX;

/// Cells per sphere the index may hold, at most (at solid fraction 0.35 a cell of edge one
/// diameter holds 0.67 spheres, so this keeps the cells that small up to far looser beds).
pub(super) const CELLS_PER_SPHERE: usize = 4;

/// Spheres binned into cells of edge at least the largest diameter, each cell a chain of the
/// spheres in it (newest first; a search only asks whether any overlaps, so the order of a
/// chain changes no answer).
pub(crate) struct OverlapIndex<'d> {
    domain: &'d Domain,
    grid: CellGrid,
    /// The newest sphere of each cell, or `NONE`.
    head: Vec<u32>,
    /// The sphere added to the same cell before each sphere, or `NONE`.
    next: Vec<u32>,
    /// Centre (m) and radius (m) of each sphere.
    spheres: Vec<(DVec3, f64)>,
    /// How many spheres the index was made for.
    count: usize,
    covered: Option<Covered>,
}

impl<'d> OverlapIndex<'d> {
    /// An empty index for about `count` spheres of radius at most `r_max` (m), placed with
    /// centres in or near `[lo, hi]` (a sphere elsewhere is found all the same, in an edge
    /// cell, only slower).
    pub fn new(domain: &'d Domain, (lo, hi): (DVec3, DVec3), r_max: f64, count: usize) -> Self {
        let cells = CELLS_PER_SPHERE.saturating_mul(count).max(64);
        let reach = DVec3::splat(2.0 * r_max);
        let grid = CellGrid::covering(domain, lo - reach, hi + reach, 2.0 * r_max, cells);
        Self {
            domain,
            head: huge_vec(grid.len(), NONE),
            grid,
            next: Vec::with_capacity(count),
            spheres: Vec::with_capacity(count),
            count,
            covered: None,
        }
    }

    /// Keeps a bitmap of the centres in `[lo, hi]` that no new sphere of radius at least
    /// `r_new`, m, can take; it refuses most draws near jamming with one lookup and never
    /// changes an answer. Call before adding spheres.
    pub fn with_cover(mut self, lo: DVec3, hi: DVec3, r_new: f64) -> Self {
        self.covered = Covered::new(self.domain, (lo, hi), r_new, self.count);
        self
    }

    /// Adds a sphere.
    pub fn add(&mut self, x: DVec3, r: f64) {
        let cell = self.grid.cell_of(x);
        self.next.push(self.head[cell]);
        self.head[cell] = self.spheres.len() as u32;
        self.spheres.push((x, r));
        if let Some(covered) = &mut self.covered {
            covered.add(x, r);
        }
    }

    /// Asks for what `overlaps(x, _)` reads first (the bitmap's words for `x`, or the chain
    /// of its cell), so that a batch of draws waits on memory once rather than once each.
    #[inline]
    pub fn prefetch(&self, x: DVec3) {
        match &self.covered {
            Some(covered) => covered.prefetch(x),
            None => prefetch(&self.head[self.grid.cell_of(x)]),
        }
    }

    /// Whether a sphere of radius `r` at `x` would overlap any indexed sphere.
    pub fn overlaps(&self, x: DVec3, r: f64) -> bool {
        if self.covered.as_ref().is_some_and(|c| c.covers(x)) {
            return true;
        }
        self.overlaps_any(x, r)
    }

    /// Whether a sphere of radius `r` at `x` would overlap any indexed sphere, by search.
    fn overlaps_any(&self, x: DVec3, r: f64) -> bool {
        let mut stencil = [0usize; 27];
        let n = self.grid.stencil(self.grid.coords(x), &mut stencil);
        stencil[..n].iter().any(|&c| {
            let mut k = self.head[c];
            while k != NONE {
                let (y, ry) = self.spheres[k as usize];
                let rs = r + ry;
                if self.domain.minimum_image(x - y).length_squared() < rs * rs {
                    return true;
                }
                k = self.next[k as usize];
            }
            false
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grist_core::{CounterRng, RngStream};

    /// A periodic box of 4 × 4 × 6 mm packed by random sequential addition of spheres of
    /// 0.2–0.5 mm until `draws` draws are spent; returns the domain and the spheres.
    fn packed(draws: usize) -> (Domain, Vec<(DVec3, f64)>) {
        let domain = Domain::new(
            DVec3::ZERO,
            DVec3::new(4e-3, 4e-3, 6e-3),
            [true, true, false],
        );
        let mut index = OverlapIndex::new(
            &domain,
            (DVec3::ZERO, DVec3::new(4e-3, 4e-3, 6e-3)),
            5e-4,
            1000,
        );
        let mut rng = CounterRng::new(7, 0, 0, RngStream::Insertion);
        let mut placed = Vec::new();
        for _ in 0..draws {
            let r = 2e-4 + 3e-4 * rng.uniform();
            let u = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let x = DVec3::new(4e-3, 4e-3, 6e-3 - 2.0 * r) * u + DVec3::new(0.0, 0.0, r);
            if !index.overlaps(x, r) {
                index.add(x, r);
                placed.push((x, r));
            }
        }
        (domain, placed)
    }

    /// The cover only refuses centres the search refuses too (for the smallest radius, so for
    /// every radius): 200,000 random centres in and around a packing that crosses the periodic
    /// faces.
    #[test]
    fn the_cover_never_refuses_a_free_centre() {
        let (domain, placed) = packed(20_000);
        let mut index = OverlapIndex::new(
            &domain,
            (DVec3::ZERO, DVec3::new(4e-3, 4e-3, 6e-3)),
            5e-4,
            1000,
        )
        .with_cover(DVec3::ZERO, DVec3::new(4e-3, 4e-3, 6e-3), 2e-4);
        for &(x, r) in &placed {
            index.add(x, r);
        }
        let cover = index.covered.as_ref().expect("a cover");
        let mut rng = CounterRng::new(8, 0, 0, RngStream::Insertion);
        let (mut covered, mut free) = (0, 0);
        for _ in 0..200_000 {
            let u = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let x = DVec3::new(4.2e-3, 4.2e-3, 6.2e-3) * u - DVec3::splat(1e-4);
            let found = index.overlaps_any(x, 2e-4);
            if cover.covers(x) {
                assert!(found, "covered but free at {x}");
                covered += 1;
            }
            free += usize::from(!found);
        }
        assert!(covered > 0 && free > 0, "covered {covered}, free {free}");
    }

    /// Near jamming most of the centre space is closed and the cover says so: of the draws the
    /// search refuses, the cover takes more than 80 % (93 % measured; the rest fall in voxels cut by an
    /// exclusion surface).
    #[test]
    fn the_cover_takes_most_refused_draws_near_jamming() {
        let domain = Domain::new(
            DVec3::ZERO,
            DVec3::new(4e-3, 4e-3, 6e-3),
            [true, true, false],
        );
        let (lo, hi) = (DVec3::ZERO, DVec3::new(4e-3, 4e-3, 6e-3));
        let mut index = OverlapIndex::new(&domain, (lo, hi), 5e-4, 1000).with_cover(lo, hi, 2e-4);
        for (x, r) in packed(50_000).1 {
            index.add(x, r);
        }
        let cover = index.covered.as_ref().expect("a cover");
        let mut rng = CounterRng::new(9, 0, 0, RngStream::Insertion);
        let (mut refused, mut covered) = (0, 0);
        for _ in 0..100_000 {
            let x = hi * DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            if index.overlaps_any(x, 2e-4) {
                refused += 1;
                covered += usize::from(cover.covers(x));
            }
        }
        let share = covered as f64 / refused as f64;
        assert!(
            share > 0.8,
            "the cover took {share:.3} of the refused draws"
        );
        println!(
            "cover fraction {:.3}, share of refusals {share:.3}",
            cover.fraction()
        );
    }
}
