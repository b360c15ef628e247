//! Cell averaging of particle fields (SPEC section 2): particles are deposited into cells and
//! summed in ascending particle id, so that the sums do not depend on the order the particles
//! are stored in nor on the thread count, and turned into the requested properties. Samples
//! are streamed in: when they come in id order (the usual order of the particle table) each
//! is added where it lands, in one pass with no buffer; otherwise they are sorted first.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::{
    grid::{CellFinder, EulerGrid},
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
/// Sums per cell: count, mass, particle volume, momentum (3), Σm·v² per component (3),
/// Σradius, Σm·ω (3); with the stress also Σm·v⊗v (6) and Σvirial (6).
const SUMS: usize = 25;

/// Sums per cell without the stress.
const SUMS_NO_STRESS: usize = 13;

/// `4/3·π`: a sphere's volume over its radius cubed.
const SPHERE_VOLUME: f64 = 4.0 / 3.0 * std::f64::consts::PI;

/// The running sums of one evaluation.
#[derive(Clone, Debug, Default)]
pub struct Accumulator {
    sums: Vec<f64>,
    stride: usize,
    last_id: Option<u64>,
    order: Vec<usize>,
}

/// A sample came with an id not above the previous one: the sums so far are not in id order,
/// and the evaluation must be redone from sorted samples ([`Accumulator::average`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutOfOrder;

/// The pressure tensor `(Σm·v⊗v − M·u⊗u − Σvirial)/V` of one cell's sums (xx yy zz xy xz
/// yz), Pa; zero for an empty cell.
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

/// Where a sample lands: the grid, how it deposits, and whether the stress sums are kept.
#[derive(Clone, Copy, Debug)]
pub struct Deposit<'a> {
    /// The grid.
    pub grid: &'a EulerGrid,
    /// `Center` or `Trilinear`.
    pub deposition: Deposition,
    /// Whether the kinetic tensor and the virial are summed.
    pub stress: bool,
    finder: CellFinder,
    inv_h: glam::DVec3,
}

impl<'a> Deposit<'a> {
    /// The deposition of samples into `grid`.
    pub fn new(grid: &'a EulerGrid, deposition: Deposition, stress: bool) -> Self {
        Self {
            grid,
            deposition,
            stress,
            finder: grid.finder(),
            inv_h: grid.h.recip(),
        }
    }
}

impl Accumulator {
    /// Starts an evaluation on `cells` cells, with the stress sums or without.
    pub fn begin(&mut self, cells: usize, stress: bool) {
        self.stride = if stress { SUMS } else { SUMS_NO_STRESS };
        self.sums.clear();
        self.sums.resize(cells * self.stride, 0.0);
        self.last_id = None;
    }

    /// Adds one sample with its contact virial (J, zero without contacts); samples must come
    /// in ascending id.
    #[inline(always)]
    pub fn add(&mut self, to: Deposit, p: &Sample, virial: &[f64; 6]) -> Result<(), OutOfOrder> {
        if self.last_id.is_some_and(|l| l >= p.id) {
            return Err(OutOfOrder);
        }
        self.last_id = Some(p.id);
        self.sum(to, p, virial);
        Ok(())
    }

    /// Deposits one sample into the sums.
    #[inline(always)]
    fn sum(&mut self, to: Deposit, p: &Sample, virial: &[f64; 6]) {
        let grid = to.grid;
        let Some(home) = to.finder.cell_of(p.x) else {
            return;
        };
        match to.deposition {
            Deposition::Center => add_to(&mut self.sums, self.stride, home, 1.0, p, virial),
            Deposition::Trilinear => {
                let top = grid.n.as_ivec3() - 1;
                // Shifted by one cell so that truncation is the floor (s ≥ -0.5).
                let s = (p.x - grid.lo) * to.inv_h + 0.5;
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
                    let k = grid.index(glam::UVec3::from_array(c));
                    add_to(&mut self.sums, self.stride, k, w, p, virial);
                }
            }
        }
    }

    /// Ends the evaluation: writes the properties of `layout` per cell into `out`
    /// (`fraction`: the part of each cell's volume that counts).
    pub fn finish(&self, to: Deposit, fraction: &[f64], layout: &Layout, out: &mut [f64]) {
        let volume = to.grid.cell_volume();
        for c in 0..to.grid.len() {
            let s = &self.sums[c * self.stride..(c + 1) * self.stride];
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
                    // From the particle windows, not from one evaluation's sums
                    // (`crate::diffusivity`); written after.
                    Property::Diffusivity => row[o..o + 3].fill(0.0),
                }
            }
        }
    }

    /// Averages `samples` in any order (with `virials[k]` the contact virial of sample `k`,
    /// J; ignored unless the layout needs the stress) into `out`, one row of `layout` per
    /// cell.
    #[allow(clippy::too_many_arguments)]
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
        let to = Deposit::new(grid, deposition, layout.needs_stress());
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        order.extend(0..samples.len());
        if !samples.is_sorted_by_key(|p| p.id) {
            order.sort_unstable_by_key(|&k| samples[k].id);
        }
        self.begin(grid.len(), to.stress);
        for &k in &order {
            let v = if to.stress {
                virials.get(k).copied().unwrap_or_default()
            } else {
                [0.0; 6]
            };
            // Sorted, so in order unless two samples share an id; those go in list order.
            self.last_id = None;
            let _ = self.add(to, &samples[k], &v);
        }
        self.order = order;
        self.finish(to, fraction, layout, out);
    }

    /// Deposit-weighted mass of cell `c` after [`Accumulator::finish`], kg.
    pub fn mass(&self, c: usize) -> f64 {
        self.sums[c * self.stride + 1]
    }

    /// Deposit-weighted particle count of cell `c` after [`Accumulator::finish`].
    pub fn count(&self, c: usize) -> f64 {
        self.sums[c * self.stride]
    }
}

/// Adds sample `p` with weight `w` (and, when the rows are `SUMS` wide, its kinetic tensor
/// and virial) to the `stride` sums of cell `k`.
#[inline(always)]
fn add_to(sums: &mut [f64], stride: usize, k: usize, w: f64, p: &Sample, virial: &[f64; 6]) {
    if stride == SUMS {
        add_row::<SUMS>(sums, k, w, p, virial);
    } else {
        add_row::<SUMS_NO_STRESS>(sums, k, w, p, virial);
    }
}

/// [`add_to`] for rows of `S` sums: a width known to the compiler, so that the sums need no
/// bounds checks.
#[inline(always)]
fn add_row<const S: usize>(sums: &mut [f64], k: usize, w: f64, p: &Sample, virial: &[f64; 6]) {
    let Some(Ok(s)) = sums
        .get_mut(k * S..(k + 1) * S)
        .map(<&mut [f64; S]>::try_from)
    else {
        // Unreachable: `k` comes from the grid the sums were sized for.
        debug_assert!(false, "cell {k} outside the sums");
        return;
    };
    let m = w * p.m;
    s[0] += w;
    s[1] += m;
    s[2] += w * (SPHERE_VOLUME * (p.r * p.r * p.r));
    for a in 0..3 {
        s[3 + a] += m * p.v[a];
        s[6 + a] += m * p.v[a] * p.v[a];
        s[10 + a] += m * p.w[a];
    }
    s[9] += w * p.r;
    if S == SUMS {
        let v = p.v;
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
            s[19 + c] += w * virial[c];
        }
    }
}
