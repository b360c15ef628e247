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

/// Sums per cell: count, mass, volume, m·v (3), m·v⊙v (3), r, m·ω (3), then, for the stress,
/// m·v⊗v (6, symmetric) and the virial (6).
const SUMS: usize = 25;

/// One deposit of one particle: its cell, weight and what the sums need.
#[derive(Clone, Copy, Debug, Default)]
struct Row {
    cell: u32,
    corner: u8,
    id: u64,
    w: f64,
    m: f64,
    r: f64,
    v: DVec3,
    om: DVec3,
}

/// Reusable buffers of the cell averaging.
///
/// The deposits are counting-sorted by cell, carrying what the sums need so that the sums run
/// over memory in order, then sorted by (particle id, corner) within each cell. The key is
/// unique, so the order — and every sum — does not depend on the order the particles came in.
/// Particles usually come in id order (the order they were created), so the sorts within
/// cells find sorted runs and cost little.
#[derive(Clone, Debug, Default)]
pub struct Accumulator {
    /// Per deposit (sample order): its cell (`u32::MAX` outside) and weight.
    home: Vec<u32>,
    weight: Vec<f64>,
    /// Deposits by cell.
    sorted: Vec<Row>,
    /// Their contact virials, when the stress is asked for.
    sorted_virial: Vec<[f64; 6]>,
    /// Reused for sorting a bucket together with its virials.
    scratch: Vec<(Row, [f64; 6])>,
    starts: Vec<u32>,
    next: Vec<u32>,
    sums: Vec<f64>,
}

/// The pressure tensor `P = (Σ m·v⊗v − M·u⊗u − Σ W) / V` of one cell's sums (xx, yy, zz,
/// xy, xz, yz), positive in compression; zero for an empty cell or a zero volume.
fn pressure_tensor(s: &[f64], volume: f64) -> [f64; 6] {
    if !(s[1] > 0.0 && volume > 0.0) {
        return [0.0; 6];
    }
    let u = [s[3] / s[1], s[4] / s[1], s[5] / s[1]];
    let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
    let mut p = [0.0; 6];
    for (c, (a, b)) in pairs.into_iter().enumerate() {
        p[c] = (s[13 + c] - s[1] * u[a] * u[b] - s[19 + c]) / volume;
    }
    p
}

impl Accumulator {
    /// Averages `samples` on `grid` into `out` (`grid.len()` rows of `layout.width`).
    /// `fraction[c]` is the part of cell `c` that counts as its volume (1 without a region
    /// correction). `virials[k]` is the contact virial `Σ_k b_k⊗f_k` of sample `k` (xx, yy,
    /// zz, xy, xz, yz; N·m), read only for the stress (empty: no contacts).
    pub fn average(
        &mut self,
        grid: &EulerGrid,
        samples: &[Sample],
        virials: &[[f64; 6]],
        deposition: Deposition,
        fraction: &[f64],
        layout: &Layout,
        out: &mut [f64],
    ) {
        let cells = grid.len();
        let stress = layout.needs_stress();
        self.deposit(grid, samples, deposition, stress.then_some(virials));
        self.sums.clear();
        self.sums.resize(cells * SUMS, 0.0);
        for (at, r) in self.sorted.iter().enumerate() {
            let s = &mut self.sums[r.cell as usize * SUMS..(r.cell as usize + 1) * SUMS];
            let m = r.w * r.m;
            s[0] += r.w;
            s[1] += m;
            s[2] += r.w * 4.0 / 3.0 * std::f64::consts::PI * r.r * r.r * r.r;
            for a in 0..3 {
                s[3 + a] += m * r.v[a];
                s[6 + a] += m * r.v[a] * r.v[a];
                s[10 + a] += m * r.om[a];
            }
            s[9] += r.w * r.r;
            if stress {
                let v = r.v;
                let kin = [
                    v.x * v.x,
                    v.y * v.y,
                    v.z * v.z,
                    v.x * v.y,
                    v.x * v.z,
                    v.y * v.z,
                ];
                for c in 0..6 {
                    s[13 + c] += m * kin[c];
                    s[19 + c] += r.w * self.sorted_virial[at][c];
                }
            }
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
                    Property::Stress => {
                        let p = pressure_tensor(s, v);
                        (0..6).for_each(|c| row[o + c] = -p[c]);
                    }
                    Property::Pressure => {
                        let p = pressure_tensor(s, v);
                        row[o] = (p[0] + p[1] + p[2]) / 3.0;
                    }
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

    /// Deposits every sample and sorts the deposits by (cell, id, corner): the cells are
    /// found in one pass, then the deposits are written straight into their cell's bucket.
    fn deposit(
        &mut self,
        grid: &EulerGrid,
        samples: &[Sample],
        deposition: Deposition,
        virials: Option<&[[f64; 6]]>,
    ) {
        let cells = grid.len();
        let corners = match deposition {
            Deposition::Center => 1,
            Deposition::Trilinear => 8,
        };
        // Pass 1: the cell (and weight) of every deposit; u32::MAX outside the grid.
        self.home.clear();
        self.weight.clear();
        let top = grid.n.as_ivec3() - 1;
        let finder = grid.finder();
        let inv_h = grid.h.recip();
        for p in samples {
            let home = finder.cell_of(p.x);
            match (deposition, home) {
                (_, None) => {
                    self.home.extend(std::iter::repeat_n(u32::MAX, corners));
                    self.weight.extend(std::iter::repeat_n(0.0, corners));
                }
                (Deposition::Center, Some(c)) => {
                    self.home.push(c as u32);
                    self.weight.push(1.0);
                }
                (Deposition::Trilinear, Some(_)) => {
                    // Shifted by one cell so that truncation is the floor (s ≥ -0.5).
                    let s = (p.x - grid.lo) * inv_h + 0.5;
                    let b = s.as_ivec3() - 1;
                    let f = s - (b + 1).as_dvec3();
                    for corner in 0..8usize {
                        let mut w = 1.0;
                        let mut c = [0u32; 3];
                        for a in 0..3 {
                            let up = (corner >> a) & 1 == 1;
                            w *= if up { f[a] } else { 1.0 - f[a] };
                            c[a] = (b[a] + up as i32).clamp(0, top[a]) as u32;
                        }
                        self.home
                            .push(grid.index(glam::UVec3::from_array(c)) as u32);
                        self.weight.push(w);
                    }
                }
            }
        }
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        for &c in &self.home {
            if c != u32::MAX {
                self.starts[c as usize + 1] += 1;
            }
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        // Pass 2: each deposit into its bucket.
        self.sorted.clear();
        self.sorted
            .resize(self.starts[cells] as usize, Row::default());
        self.sorted_virial.clear();
        if virials.is_some() {
            self.sorted_virial.resize(self.sorted.len(), [0.0; 6]);
        }
        self.next.clear();
        self.next.extend_from_slice(&self.starts[..cells]);
        for (k, p) in samples.iter().enumerate() {
            for corner in 0..corners {
                let d = k * corners + corner;
                let c = self.home[d];
                if c == u32::MAX {
                    continue;
                }
                let at = &mut self.next[c as usize];
                self.sorted[*at as usize] = Row {
                    cell: c,
                    corner: corner as u8,
                    id: p.id,
                    w: self.weight[d],
                    m: p.m,
                    r: p.r,
                    v: p.v,
                    om: p.w,
                };
                if let Some(v) = virials {
                    self.sorted_virial[*at as usize] = v.get(k).copied().unwrap_or_default();
                }
                *at += 1;
            }
        }
        for c in 0..cells {
            let (a, b) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            if self.sorted[a..b].is_sorted_by_key(|r| (r.id, r.corner)) {
                continue;
            }
            if self.sorted_virial.is_empty() {
                self.sorted[a..b].sort_unstable_by_key(|r| (r.id, r.corner));
            } else {
                self.scratch.clear();
                self.scratch.extend(
                    self.sorted[a..b]
                        .iter()
                        .copied()
                        .zip(self.sorted_virial[a..b].iter().copied()),
                );
                self.scratch.sort_unstable_by_key(|(r, _)| (r.id, r.corner));
                for (p, &(r, v)) in self.scratch.iter().enumerate() {
                    self.sorted[a + p] = r;
                    self.sorted_virial[a + p] = v;
                }
            }
        }
    }
}
