//! `force_density_vf: Yes(diffusivity, time)`: a density correction for steady-state forcing
//! (Grist's addition to the reference, SPEC section 5, documented in the book).
//!
//! Why: particles that follow a sampled velocity field drift across its streamlines, because
//! a field of cell means is not exactly mass-conserving at cell scale (most near curved walls
//! and the free surface), and without contacts nothing stops them from packing beyond any
//! physical volume fraction. In the rotating drum of the book the bed shrinks towards its
//! core and reaches volume fractions near 1 within a few revolutions.
//!
//! What: the live volume fraction `vf` of the forced particles is counted on `state_0`'s
//! grid each step and smoothed over `time` (s); with `φ = vf / vf_ss` in the cells `state_0`
//! saw filled, each particle's target velocity gains the drift `−D·∇φ` of its cell (`D` =
//! `diffusivity`, m²/s; central differences, one-sided next to unfilled cells). Where the
//! live bed matches the steady state (`φ = 1`) there is no drift; where it is denser than the
//! steady state particles move out, where it is looser they move in: a Fickian flux
//! `−D·vf_ss·∇φ` that relaxes `vf` towards `vf_ss` over about `h²/D` (`h` the cell size).
//! Volume fractions are summed in fixed point (units of 1e-15), so the counts do not depend
//! on particle order.

use glam::DVec3;
use grist_euler::{EulerGrid, grid::CellFinder};

/// The keywords.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityCorrection {
    /// `D`, m²/s (≥ 0).
    pub diffusivity: f64,
    /// Smoothing time of the live volume fraction, s (> 0).
    pub time: f64,
}

/// Fixed-point unit of the summed volume fractions.
const UNIT: f64 = 1e-15;

/// Adds a sphere of radius `r` (m) to a cell's count; `scale` from [`DensityField::scale`].
#[inline]
fn add_units(cell: &mut u64, r: f64, scale: f64) {
    let units = r * r * r * scale + 0.5;
    *cell = cell.saturating_add(units as u64);
}

/// The live state of the correction.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DensityField {
    /// Per cell: the volume fraction counted this step, in units of 1e-15.
    pub volume: Vec<u64>,
    /// Per cell: the smoothed live volume fraction (`NaN` before the first step).
    pub vf: Vec<f64>,
    /// Per cell: the drift velocity `−D·∇φ`, m/s.
    pub drift: Vec<DVec3>,
}

impl DensityField {
    /// An empty field on `grid`.
    pub fn new(grid: &EulerGrid) -> Self {
        Self {
            volume: vec![0; grid.len()],
            vf: vec![f64::NAN; grid.len()],
            drift: vec![DVec3::ZERO; grid.len()],
        }
    }

    /// Starts a new count.
    pub fn clear(&mut self) {
        self.volume.iter_mut().for_each(|v| *v = 0);
    }

    /// The factor [`DensityField::count`] takes for cells of volume `cell` (m³): a sphere's
    /// volume over its radius cubed, over the cell volume and the fixed-point unit.
    pub fn scale(cell: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI / (cell * UNIT)
    }

    /// Counts a particle of radius `r` (m) in cell `k`; `scale` from [`DensityField::scale`].
    #[inline]
    pub fn count(&mut self, k: usize, r: f64, scale: f64) {
        add_units(&mut self.volume[k], r, scale);
    }

    /// A new count of the particles `(position, radius)` (m) on the grid that `finder` looks
    /// up; `scale` from [`DensityField::scale`]. The same as [`DensityField::clear`] and
    /// [`DensityField::count`] for each, in one loop that keeps the cells at hand.
    pub fn recount(
        &mut self,
        finder: &CellFinder,
        scale: f64,
        particles: impl Iterator<Item = (DVec3, f64)>,
    ) {
        self.clear();
        let volume = &mut self.volume[..];
        for (x, r) in particles {
            if let Some(k) = finder.cell_of(x) {
                add_units(&mut volume[k], r, scale);
            }
        }
    }

    /// Smooths the count into `vf` (weight `dt/time` per step, the first count taken as
    /// is) and computes the drift from `state_0`'s `vf_ss` in its `filled` cells.
    pub fn update(
        &mut self,
        grid: &EulerGrid,
        filled: &[bool],
        vf_ss: &[f64],
        c: DensityCorrection,
        dt: f64,
    ) {
        let w = (dt / c.time).min(1.0);
        for (s, &v) in self.vf.iter_mut().zip(&self.volume) {
            let now = v as f64 * UNIT;
            *s = if s.is_nan() { now } else { *s + w * (now - *s) };
        }
        let valid = |k: usize| filled[k] && vf_ss[k] > 0.0;
        let phi = |k: usize| self.vf[k] / vf_ss[k];
        let n = grid.n.as_ivec3();
        for k in 0..grid.len() {
            if !valid(k) {
                self.drift[k] = DVec3::ZERO;
                continue;
            }
            let at = grid.coords(k).as_ivec3();
            let mut grad = DVec3::ZERO;
            for a in 0..3 {
                let side = |d: i32| {
                    let mut q = at;
                    q[a] += d;
                    (q[a] >= 0 && q[a] < n[a])
                        .then(|| grid.index(q.as_uvec3()))
                        .filter(|&j| valid(j))
                };
                grad[a] = match (side(-1), side(1)) {
                    (Some(lo), Some(hi)) => (phi(hi) - phi(lo)) / (2.0 * grid.h[a]),
                    (None, Some(hi)) => (phi(hi) - phi(k)) / grid.h[a],
                    (Some(lo), None) => (phi(k) - phi(lo)) / grid.h[a],
                    (None, None) => 0.0,
                };
            }
            self.drift[k] = -c.diffusivity * grad;
        }
    }
}
