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
#[non_exhaustive]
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

/// Where each sum sits in a cell's row of sums: the sums every property is computed from.
mod sum {
    /// Σw: the deposit-weighted particle count.
    pub const COUNT: usize = 0;
    /// Σw·m, kg.
    pub const MASS: usize = 1;
    /// Σw·4/3·π·r³: the particle volume, m³.
    pub const VOLUME: usize = 2;
    /// Σw·m·v (3), kg·m/s.
    pub const MOMENTUM: usize = 3;
    /// Σw·m·vᵢ² per component (3), kg·m²/s².
    pub const MOMENTUM_SQ: usize = 6;
    /// Σw·r, m.
    pub const RADIUS: usize = 9;
    /// Σw·m·ω (3), kg·rad/s.
    pub const SPIN: usize = 10;
    /// Σw·m·v⊗v (6: xx yy zz xy xz yz), kg·m²/s²; kept only for the stress.
    pub const KINETIC: usize = 13;
    /// Σw·virial (6), J; kept only for the stress.
    pub const VIRIAL: usize = 19;
    /// Row width with the stress sums.
    pub const WITH_STRESS: usize = 25;
    /// Row width without them.
    pub const WITHOUT_STRESS: usize = KINETIC;
}

/// Sums per cell with the stress.
const SUMS: usize = sum::WITH_STRESS;

/// Sums per cell without the stress.
const SUMS_NO_STRESS: usize = sum::WITHOUT_STRESS;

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
    let mass = s[sum::MASS];
    if !(mass > 0.0 && volume > 0.0) {
        return [0.0; 6];
    }
    let u: [f64; 3] = std::array::from_fn(|a| s[sum::MOMENTUM + a] / mass);
    let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
    let mut p = [0.0; 6];
    for (c, (a, b)) in pairs.into_iter().enumerate() {
        p[c] = (s[sum::KINETIC + c] - mass * u[a] * u[b] - s[sum::VIRIAL + c]) / volume;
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
            for (&p, &o) in layout.properties.iter().zip(&layout.offsets) {
                value(p, s, v, &mut row[o..o + p.components()]);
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
        self.sums[c * self.stride + sum::MASS]
    }

    /// Deposit-weighted particle count of cell `c` after [`Accumulator::finish`].
    pub fn count(&self, c: usize) -> f64 {
        self.sums[c * self.stride + sum::COUNT]
    }
}

/// The formula of each property: its components `out` from one cell's sums `s` and the volume
/// `v` of the cell that counts, m³. An empty cell gives zeros.
fn value(p: Property, s: &[f64], v: f64, out: &mut [f64]) {
    let (count, mass) = (s[sum::COUNT], s[sum::MASS]);
    let per = |total: f64, of: f64| if of > 0.0 { total / of } else { 0.0 };
    let per_mass = |at: usize, out: &mut [f64]| (0..3).for_each(|a| out[a] = per(s[at + a], mass));
    match p {
        Property::Count => out[0] = count,
        Property::Mass => out[0] = mass,
        Property::Vf => out[0] = per(s[sum::VOLUME], v),
        Property::BulkDensity => out[0] = per(mass, v),
        Property::Vel => per_mass(sum::MOMENTUM, out),
        Property::VelMsq => per_mass(sum::MOMENTUM_SQ, out),
        Property::Radius => out[0] = per(s[sum::RADIUS], count),
        Property::Omega => per_mass(sum::SPIN, out),
        Property::Stress => {
            let p = pressure_tensor(s, v);
            (0..6).for_each(|c| out[c] = -p[c]);
        }
        Property::Pressure => {
            let p = pressure_tensor(s, v);
            out[0] = (p[0] + p[1] + p[2]) / 3.0;
        }
        // ANCHOR: granular_temperature
        Property::GranularTemperature => {
            let fluctuation = |a: usize| {
                let u = per(s[sum::MOMENTUM + a], mass);
                per(s[sum::MOMENTUM_SQ + a], mass) - u * u
            };
            out[0] = (fluctuation(0) + fluctuation(1) + fluctuation(2)) / 3.0;
        }
        // ANCHOR_END: granular_temperature
        // From the particle windows, not from one evaluation's sums (`crate::diffusivity`);
        // written after.
        Property::Diffusivity => out.fill(0.0),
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
    s[sum::COUNT] += w;
    s[sum::MASS] += m;
    s[sum::VOLUME] += w * (SPHERE_VOLUME * (p.r * p.r * p.r));
    for a in 0..3 {
        s[sum::MOMENTUM + a] += m * p.v[a];
        s[sum::MOMENTUM_SQ + a] += m * p.v[a] * p.v[a];
        s[sum::SPIN + a] += m * p.w[a];
    }
    s[sum::RADIUS] += w * p.r;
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
            s[sum::KINETIC + c] += m * kin[c];
            s[sum::VIRIAL + c] += w * virial[c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 × 1 × 1 grid of 1 cm cells.
    fn grid() -> EulerGrid {
        EulerGrid::new(DVec3::ZERO, DVec3::new(0.02, 0.01, 0.01), 0.01, "grid").unwrap()
    }

    fn sample(id: u64, x: DVec3, v: DVec3, r: f64, m: f64) -> Sample {
        Sample {
            id,
            x,
            v,
            w: DVec3::new(0.0, 0.0, 10.0 * id as f64),
            r,
            m,
        }
    }

    fn averaged(samples: &[Sample], deposition: Deposition, layout: &Layout) -> Vec<f64> {
        let g = grid();
        let mut out = vec![0.0; g.len() * layout.width];
        let mut acc = Accumulator::default();
        let virials = vec![[0.0; 6]; samples.len()];
        let fraction = vec![1.0; g.len()];
        acc.average(
            &g, samples, &virials, deposition, &fraction, layout, &mut out,
        );
        out
    }

    /// Two beads in the first cell, one in the second: counts, masses, the volume fraction
    /// `Σ 4/3·π·r³ / V`, the Favre velocity `Σ m·v / Σ m` and the mean radius, against the
    /// sums done by hand (to round-off).
    #[test]
    fn centre_deposition_gives_the_hand_sums() {
        use Property::*;
        let layout = Layout::new(&[Count, Mass, Vf, Vel, Radius, Omega]).unwrap();
        let (r1, r2, r3) = (1e-3, 2e-3, 1.5e-3);
        let samples = [
            sample(1, DVec3::new(0.002, 0.005, 0.005), DVec3::X, r1, 1.0),
            sample(2, DVec3::new(0.008, 0.005, 0.005), DVec3::Y * 2.0, r2, 3.0),
            sample(3, DVec3::new(0.015, 0.005, 0.005), DVec3::Z, r3, 2.0),
        ];
        let out = averaged(&samples, Deposition::Center, &layout);
        let w = layout.width;
        let v = 1e-6;
        let sphere = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-30);
        // Cell 0.
        assert_eq!((out[0], out[1]), (2.0, 4.0));
        assert!(close(out[2], (sphere(r1) + sphere(r2)) / v));
        assert!(close(out[3], 0.25) && close(out[4], 1.5) && out[5] == 0.0);
        assert!(close(out[6], (r1 + r2) / 2.0));
        assert!(close(out[9], (1.0 * 10.0 + 3.0 * 20.0) / 4.0));
        // Cell 1.
        let c1 = &out[w..];
        assert_eq!((c1[0], c1[1]), (1.0, 2.0));
        assert!(close(c1[2], sphere(r3) / v) && close(c1[5], 1.0) && close(c1[6], r3));
    }

    /// Trilinear weights lose nothing: a bead anywhere, even near the boundary, deposits its
    /// whole mass and count, and between the two cell centres it splits linearly.
    #[test]
    fn trilinear_deposition_conserves_mass_and_splits_linearly() {
        use Property::*;
        let layout = Layout::new(&[Count, Mass]).unwrap();
        for x in [0.0001, 0.005, 0.0075, 0.0125, 0.0199] {
            let s = [sample(
                1,
                DVec3::new(x, 0.005, 0.005),
                DVec3::ZERO,
                1e-3,
                2.0,
            )];
            let out = averaged(&s, Deposition::Trilinear, &layout);
            assert!((out[1] + out[3] - 2.0).abs() < 1e-15, "x = {x}: {out:?}");
            assert!((out[0] + out[2] - 1.0).abs() < 1e-15, "x = {x}: {out:?}");
        }
        // A quarter of the way from the first centre (5 mm) to the second (15 mm).
        let s = [sample(
            1,
            DVec3::new(0.0075, 0.005, 0.005),
            DVec3::ZERO,
            1e-3,
            2.0,
        )];
        let out = averaged(&s, Deposition::Trilinear, &layout);
        assert!(
            (out[1] - 1.5).abs() < 1e-12 && (out[3] - 0.5).abs() < 1e-12,
            "{out:?}"
        );
    }

    /// The sums do not depend on the order the samples come in: shuffled samples give the
    /// same bits as sorted ones, and streaming them out of order is refused.
    #[test]
    fn the_order_of_the_samples_does_not_change_the_bits() {
        use Property::*;
        let layout = Layout::new(&[Mass, Vf, Vel, VelMsq]).unwrap();
        let samples: Vec<Sample> = (0..50u64)
            .map(|k| {
                let f = k as f64;
                let x = DVec3::new(0.0004 * f % 0.02, 0.005, 0.0002 * f % 0.01);
                sample(
                    k,
                    x,
                    DVec3::new(f.sin(), f.cos(), 0.1 * f),
                    1e-4,
                    1.0 + 0.01 * f,
                )
            })
            .collect();
        let mut shuffled = samples.clone();
        shuffled.reverse();
        shuffled.swap(3, 17);
        let a = averaged(&samples, Deposition::Center, &layout);
        let b = averaged(&shuffled, Deposition::Center, &layout);
        assert_eq!(
            a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        let g = grid();
        let to = Deposit::new(&g, Deposition::Center, false);
        let mut acc = Accumulator::default();
        acc.begin(g.len(), false);
        assert_eq!(acc.add(to, &samples[5], &[0.0; 6]), Ok(()));
        assert_eq!(acc.add(to, &samples[4], &[0.0; 6]), Err(OutOfOrder));
    }

    /// The granular temperature of one cell is the velocity fluctuation about its Favre mean
    /// per degree of freedom: beads of 1 and 3 kg moving at (±1, 0, 2) m/s have `u = (−0.5,
    /// 0, 2)`, `⟨v_x²⟩ = 1`, so `T = (1 − 0.25)/3 = 0.25` m²/s²; a cell moving as one body
    /// has none (to round-off).
    #[test]
    fn the_granular_temperature_is_the_fluctuation_about_the_favre_mean() {
        let layout = Layout::new(&[Property::GranularTemperature]).unwrap();
        let at = DVec3::new(0.005, 0.005, 0.005);
        let v = |vx| DVec3::new(vx, 0.0, 2.0);
        let beads = [
            sample(1, at, v(1.0), 1e-3, 1.0),
            sample(2, at, v(-1.0), 1e-3, 3.0),
        ];
        let out = averaged(&beads, Deposition::Center, &layout);
        assert!((out[0] - 0.25).abs() < 1e-15, "{out:?}");
        assert_eq!(out[1], 0.0, "an empty cell: {out:?}");
        let rigid = [
            sample(1, at, v(0.3), 1e-3, 1.0),
            sample(2, at, v(0.3), 1e-3, 3.0),
        ];
        let out = averaged(&rigid, Deposition::Center, &layout);
        assert!(out[0].abs() < 1e-15, "{out:?}");
    }

    /// The stress of one cell: `-(Σ m·v⊗v − M·u⊗u − Σ virial)/V`. Two beads moving apart
    /// along x at ±1 m/s (m = 1 kg each) in a 1 cm³ cell have a kinetic pressure
    /// `P_xx = 2 kg·m²/s² / 1e-6 m³` and nothing else; a virial adds to it with its sign.
    #[test]
    fn the_stress_is_the_kinetic_tensor_minus_the_virial() {
        use Property::*;
        let layout = Layout::new(&[Stress, Pressure]).unwrap();
        let g = grid();
        let p = |id, vx| {
            sample(
                id,
                DVec3::new(0.005, 0.005, 0.005),
                DVec3::X * vx,
                1e-3,
                1.0,
            )
        };
        let samples = [p(1, 1.0), p(2, -1.0)];
        let virials = [[1e-6, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 6]];
        let mut out = vec![0.0; g.len() * layout.width];
        let mut acc = Accumulator::default();
        let fraction = vec![1.0; g.len()];
        let dep = Deposition::Center;
        acc.average(&g, &samples, &virials, dep, &fraction, &layout, &mut out);
        let pxx = (2.0 - 1e-6) / 1e-6;
        assert!((out[0] + pxx).abs() < 1e-9 * pxx, "{out:?}");
        assert!(out[1..6].iter().all(|&s| s == 0.0), "{out:?}");
        assert!((out[6] - pxx / 3.0).abs() < 1e-9 * pxx, "{out:?}");
    }
}
