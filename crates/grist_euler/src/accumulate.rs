//! Cell averaging of particle fields (SPEC section 2): particles are deposited into cells,
//! summed in (cell, particle id) order — so that the sums do not depend on the order the
//! particles are stored in, nor on the thread count — and turned into the requested
//! properties.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::{
    grid::EulerGrid,
    property::{Layout, Property},
};

/// How a particle is assigned to cells.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
pub enum Deposition {
    /// The whole particle goes to the cell holding its centre (LIGGGHTS).
    #[default]
    Center,
    /// The particle is spread over the 8 nearest cell centres with trilinear weights; weights
    /// that would fall outside the grid go to the nearest cell inside, so nothing is lost.
    Trilinear,
}

/// One particle as the averaging sees it (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// `ParticleId`.
    pub id: u64,
    /// Centre, m.
    pub x: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
    /// Angular velocity, rad/s.
    pub w: DVec3,
    /// Radius, m.
    pub r: f64,
    /// Mass, kg.
    pub m: f64,
}

/// Sums per cell: count, mass, volume, m·v (3), m·v⊙v (3), r, m·ω (3).
const SUMS: usize = 13;

/// Reusable buffers of the cell averaging.
#[derive(Clone, Debug, Default)]
pub struct Accumulator {
    /// `(cell, id, sample, weight)` of every deposit.
    rows: Vec<(u32, u64, u32, f64)>,
    sorted: Vec<(u32, u64, u32, f64)>,
    starts: Vec<u32>,
    sums: Vec<f64>,
}

impl Accumulator {
    /// Averages `samples` on `grid` into `out` (`grid.len()` rows of `layout.width`).
    /// `fraction[c]` is the part of cell `c` that counts as its volume (1 without a region
    /// correction).
    pub fn average(
        &mut self,
        grid: &EulerGrid,
        samples: &[Sample],
        deposition: Deposition,
        fraction: &[f64],
        layout: &Layout,
        out: &mut [f64],
    ) {
        let cells = grid.len();
        self.deposit(grid, samples, deposition);
        self.sort_by_cell(cells);
        self.sums.clear();
        self.sums.resize(cells * SUMS, 0.0);
        for &(c, _, k, wt) in &self.sorted {
            let p = &samples[k as usize];
            let s = &mut self.sums[c as usize * SUMS..(c as usize + 1) * SUMS];
            let m = wt * p.m;
            s[0] += wt;
            s[1] += m;
            s[2] += wt * 4.0 / 3.0 * std::f64::consts::PI * p.r * p.r * p.r;
            for a in 0..3 {
                s[3 + a] += m * p.v[a];
                s[6 + a] += m * p.v[a] * p.v[a];
                s[10 + a] += m * p.w[a];
            }
            s[9] += wt * p.r;
        }
        let volume = grid.cell_volume();
        for c in 0..cells {
            let s = &self.sums[c * SUMS..(c + 1) * SUMS];
            let row = &mut out[c * layout.width..(c + 1) * layout.width];
            let v = volume * fraction[c];
            let filled = s[1] > 0.0;
            for (p, &o) in layout.properties.iter().zip(&layout.offsets) {
                let per_mass = |a: usize| if filled { s[a] / s[1] } else { 0.0 };
                match p {
                    Property::Count => row[o] = s[0],
                    Property::Mass => row[o] = s[1],
                    Property::Vf => row[o] = if v > 0.0 { s[2] / v } else { 0.0 },
                    Property::BulkDensity => row[o] = if v > 0.0 { s[1] / v } else { 0.0 },
                    Property::Vel => (0..3).for_each(|a| row[o + a] = per_mass(3 + a)),
                    Property::VelMsq => (0..3).for_each(|a| row[o + a] = per_mass(6 + a)),
                    Property::Radius => row[o] = if s[0] > 0.0 { s[9] / s[0] } else { 0.0 },
                    Property::Omega => (0..3).for_each(|a| row[o + a] = per_mass(10 + a)),
                }
            }
        }
    }

    /// Mass of cell `c` in the last average, kg.
    pub fn mass(&self, c: usize) -> f64 {
        self.sums[c * SUMS + 1]
    }

    /// Deposition-weighted particle count of cell `c` in the last average.
    pub fn count(&self, c: usize) -> f64 {
        self.sums[c * SUMS]
    }

    fn deposit(&mut self, grid: &EulerGrid, samples: &[Sample], deposition: Deposition) {
        self.rows.clear();
        for (k, p) in samples.iter().enumerate() {
            let Some(home) = grid.cell_of(p.x) else {
                continue;
            };
            match deposition {
                Deposition::Center => self.rows.push((home as u32, p.id, k as u32, 1.0)),
                Deposition::Trilinear => {
                    let s = (p.x - grid.lo) / grid.h - 0.5;
                    let base = s.floor();
                    let f = s - base;
                    let n = grid.n.as_ivec3() - 1;
                    for corner in 0..8u32 {
                        let mut w = 1.0;
                        let mut c = [0u32; 3];
                        for a in 0..3 {
                            let up = (corner >> a) & 1 == 1;
                            w *= if up { f[a] } else { 1.0 - f[a] };
                            let i = base[a] as i32 + up as i32;
                            c[a] = i.clamp(0, n[a]) as u32;
                        }
                        if w > 0.0 {
                            let cell = grid.index(glam::UVec3::from_array(c));
                            self.rows.push((cell as u32, p.id, k as u32, w));
                        }
                    }
                }
            }
        }
    }

    /// Counting sort by cell, then by id within each cell (stable for equal ids: the corners
    /// of one particle that fold into one cell keep their corner order).
    fn sort_by_cell(&mut self, cells: usize) {
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        for r in &self.rows {
            self.starts[r.0 as usize + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.sorted.clear();
        self.sorted.resize(self.rows.len(), (0, 0, 0, 0.0));
        let mut next = self.starts.clone();
        for r in &self.rows {
            let slot = &mut next[r.0 as usize];
            self.sorted[*slot as usize] = *r;
            *slot += 1;
        }
        for c in 0..cells {
            let (a, b) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            self.sorted[a..b].sort_by_key(|r| r.1);
        }
    }
}
