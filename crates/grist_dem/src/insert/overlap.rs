//! A spatial index of placed spheres for non-overlapping insertion (minimum image on periodic
//! axes).

use std::collections::HashMap;

use glam::DVec3;
use grist_core::Domain;

use crate::grid::CellGrid;

/// Spheres binned into cells of edge at least the largest diameter.
pub(crate) struct OverlapIndex<'d> {
    domain: &'d Domain,
    grid: CellGrid,
    cells: HashMap<usize, Vec<u32>>,
    x: Vec<DVec3>,
    r: Vec<f64>,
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
        }
    }

    /// Adds a sphere.
    pub fn add(&mut self, x: DVec3, r: f64) {
        let k = self.x.len() as u32;
        self.x.push(x);
        self.r.push(r);
        self.cells.entry(self.grid.cell_of(x)).or_default().push(k);
    }

    /// Whether a sphere of radius `r` at `x` would overlap any indexed sphere.
    pub fn overlaps(&self, x: DVec3, r: f64) -> bool {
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
