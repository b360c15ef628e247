//! A spatial index of placed spheres for non-overlapping insertion (minimum image on periodic
//! axes), with a bitmap of the centre space already closed to new spheres.

use std::collections::HashMap;

use glam::DVec3;
use grist_core::Domain;

use super::covered::Covered;
use crate::grid::CellGrid;

/// Spheres binned into cells of edge at least the largest diameter.
pub(crate) struct OverlapIndex<'d> {
    domain: &'d Domain,
    grid: CellGrid,
    cells: HashMap<usize, Vec<u32>>,
    x: Vec<DVec3>,
    r: Vec<f64>,
    covered: Option<Covered>,
}

impl<'d> OverlapIndex<'d> {
    /// An empty index for spheres of radius at most `r_max`, m.
    pub fn new(domain: &'d Domain, r_max: f64) -> Self {
        Self {
            domain,
            grid: CellGrid::new(domain, 2.0 * r_max),
            cells: HashMap::new(),
            x: Vec::new(),
            r: Vec::new(),
            covered: None,
        }
    }

    /// Keeps a bitmap of the centres in `[lo, hi]` that no new sphere of radius at least
    /// `r_new`, m, can take; it refuses most draws near jamming with one lookup and never
    /// changes an answer. Call before adding spheres.
    pub fn with_cover(mut self, lo: DVec3, hi: DVec3, r_new: f64) -> Self {
        self.covered = Covered::new(self.domain, lo, hi, r_new);
        self
    }

    /// Adds a sphere.
    pub fn add(&mut self, x: DVec3, r: f64) {
        let k = self.x.len() as u32;
        self.x.push(x);
        self.r.push(r);
        self.cells.entry(self.grid.cell_of(x)).or_default().push(k);
        if let Some(covered) = &mut self.covered {
            covered.add(x, r);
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
        stencil[..n].iter().any(|c| {
            self.cells.get(c).is_some_and(|members| {
                members.iter().any(|&k| {
                    let rs = r + self.r[k as usize];
                    self.domain
                        .minimum_image(x - self.x[k as usize])
                        .length_squared()
                        < rs * rs
                })
            })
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
        let mut index = OverlapIndex::new(&domain, 5e-4);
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
        let mut index = OverlapIndex::new(&domain, 5e-4).with_cover(
            DVec3::ZERO,
            DVec3::new(4e-3, 4e-3, 6e-3),
            2e-4,
        );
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
        let mut index = OverlapIndex::new(&domain, 5e-4).with_cover(lo, hi, 2e-4);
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
