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
//!
//! The drift of a step is computed from the count of the step before (the particles where
//! the forcing saw them then; the first step counts its own), so that the forcing counts each
//! particle in the same pass that forces it. The lag is one step in a smoothing over `time`
//! (at the book's 7 ms and 0.1 s, a fourteenth of it).

use glam::DVec3;
use grist_core::ranks::Ranks;
use grist_euler::{EulerGrid, grid::CellFinder};

use crate::target::TargetField;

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

/// A count being made: the particles' volumes summed into their cells.
pub struct Count<'a> {
    volume: &'a mut [u64],
    scale: f64,
}

impl Count<'_> {
    /// Counts a particle of radius `r` (m) in cell `k`.
    #[inline]
    pub fn add(&mut self, k: usize, r: f64) {
        add_units(&mut self.volume[k], r, self.scale);
    }

    /// Counts the particles `(position, radius)` (m) on the grid that `finder` looks up.
    pub fn all(&mut self, finder: &CellFinder, particles: impl Iterator<Item = (DVec3, f64)>) {
        for (x, r) in particles {
            if let Some(k) = finder.cell_of(x) {
                self.add(k, r);
            }
        }
    }
}

/// The live state of the correction (equal when the saved parts are).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct DensityField {
    /// Per cell: the volume fraction counted this step, in units of 1e-15.
    pub volume: Vec<u64>,
    /// Per cell: the smoothed live volume fraction (`NaN` before the first step).
    pub vf: Vec<f64>,
    /// Per cell: the drift velocity `−D·∇φ`, m/s.
    pub drift: Vec<DVec3>,
    /// Per cell: `φ = vf / vf_ss` of the last update, NaN where it is not defined (scratch,
    /// not saved).
    #[serde(skip)]
    phi: Vec<f64>,
}

impl PartialEq for DensityField {
    fn eq(&self, other: &Self) -> bool {
        (&self.volume, &self.vf, &self.drift) == (&other.volume, &other.vf, &other.drift)
    }
}

impl DensityField {
    /// An empty field on `grid`.
    pub fn new(grid: &EulerGrid) -> Self {
        Self {
            volume: vec![0; grid.len()],
            vf: vec![f64::NAN; grid.len()],
            drift: vec![DVec3::ZERO; grid.len()],
            phi: Vec::with_capacity(grid.len()),
        }
    }

    /// Starts a new count.
    pub fn clear(&mut self) {
        self.volume.iter_mut().for_each(|v| *v = 0);
    }

    /// Whether a count has been made and smoothed (not before the first step), so that
    /// [`DensityField::volume`] holds the count of the step before.
    pub fn has_count(&self) -> bool {
        self.vf.first().is_some_and(|v| !v.is_nan())
    }

    /// The drift per cell (m/s) for this step's forcing and a new, empty count for the same
    /// pass to fill; `scale` from [`DensityField::scale`].
    pub fn drift_and_count(&mut self, scale: f64) -> (&[DVec3], Count<'_>) {
        self.clear();
        (
            &self.drift,
            Count {
                volume: &mut self.volume,
                scale,
            },
        )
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
    /// up; `scale` from [`DensityField::scale`].
    pub fn recount(
        &mut self,
        finder: &CellFinder,
        scale: f64,
        particles: impl Iterator<Item = (DVec3, f64)>,
    ) {
        self.drift_and_count(scale).1.all(finder, particles);
    }

    /// Readies the correction for a step on `field`: sized to its grid, counted from
    /// `particles` (`(position, radius)`, m; those of every process of `ranks`) when there is
    /// no count of the step before ([`DensityField::has_count`]), then updated
    /// ([`DensityField::update`]).
    pub fn prepare<I: Iterator<Item = (DVec3, f64)>>(
        &mut self,
        field: &TargetField,
        c: DensityCorrection,
        dt: f64,
        particles: impl FnOnce() -> I,
        ranks: Option<&Ranks>,
    ) {
        if self.vf.len() != field.grid.len() {
            *self = DensityField::new(&field.grid);
        }
        if !self.has_count() {
            let scale = DensityField::scale(field.grid.cell_volume());
            self.recount(&field.grid.finder(), scale, particles());
            if let Some(ranks) = ranks {
                ranks.sum_counts(&mut self.volume);
            }
        }
        self.update(&field.grid, &field.filled, &field.vf, c, dt);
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
        // φ per cell, NaN where state_0 has no material to compare with.
        let valid = |k: usize| filled[k] && vf_ss[k] > 0.0;
        self.phi.clear();
        self.phi.extend((0..grid.len()).map(|k| match valid(k) {
            true => self.vf[k] / vf_ss[k],
            false => f64::NAN,
        }));
        let n = grid.n;
        let stride = [1, n.x as usize, (n.x * n.y) as usize];
        let (inv_h, inv_2h) = (grid.h.recip(), (2.0 * grid.h).recip());
        let mut k = 0;
        for z in 0..n.z {
            for y in 0..n.y {
                for x in 0..n.x {
                    let at = [x, y, z];
                    let mut grad = DVec3::ZERO;
                    for a in 0..3 {
                        let phi = &self.phi;
                        let side = |lo_side: bool| {
                            let j = match lo_side {
                                true if at[a] > 0 => k - stride[a],
                                false if at[a] + 1 < n[a] => k + stride[a],
                                _ => return None,
                            };
                            Some(phi[j]).filter(|p| !p.is_nan())
                        };
                        grad[a] = match (side(true), side(false)) {
                            (Some(lo), Some(hi)) => (hi - lo) * inv_2h[a],
                            (None, Some(hi)) => (hi - phi[k]) * inv_h[a],
                            (Some(lo), None) => (phi[k] - lo) * inv_h[a],
                            (None, None) => 0.0,
                        };
                    }
                    self.drift[k] = match self.phi[k].is_nan() {
                        true => DVec3::ZERO,
                        false => -c.diffusivity * grad,
                    };
                    k += 1;
                }
            }
        }
    }
}
