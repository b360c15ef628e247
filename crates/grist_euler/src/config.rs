//! What an averaging system is asked to compute: its cell size, its properties, its volume
//! correction, its time averages and steady-state test ([`EulerConfig`]), each keyword
//! checked by itself.

use grist_core::{Region, SimError};
use serde::{Deserialize, Serialize};

use crate::{
    accumulate::Deposition,
    property::{Layout, Property},
    steady::SteadyConfig,
};

/// The ideal cell edge.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
pub enum CellSize {
    /// A multiple of the largest particle diameter of the run (inserted or to be inserted).
    Relative(f64),
    /// An edge, m.
    Absolute(f64),
}

impl CellSize {
    /// The scenario keyword of this size: `cell_size_relative` or `cell_size_absolute`.
    pub fn keyword(self) -> &'static str {
        match self {
            CellSize::Relative(_) => "cell_size_relative",
            CellSize::Absolute(_) => "cell_size_absolute",
        }
    }
}

/// Whether cell volumes are corrected for the part of each cell outside the `region`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
pub enum VolumeCorrection {
    /// Full cell volumes.
    #[default]
    Off,
    /// Each cell's volume times the fraction of it inside the region (computed once).
    ByRegion,
}

/// The temporal part of an averaging system.
#[derive(Clone, Debug, PartialEq)]
pub struct TemporalConfig {
    /// Weight of a new sample once more than `1/w` samples were taken, in (0, 1].
    pub weighting_factor: f64,
    /// The properties averaged in the Favre (mass-weighted) sense; `None` means the
    /// mass-weighted ones (`Vel`, `VelMsq`, `Omega`).
    pub favre: Option<Vec<Property>>,
}

/// Configuration of one averaging system.
#[derive(Clone, Debug, PartialEq)]
pub struct EulerConfig {
    /// Identifier (names its output and its global scalars).
    pub id: String,
    /// Interval, steps (≥ 1): the system runs on steps that are multiples of it.
    pub nevery: u64,
    /// Ideal cell edge.
    pub cell_size: CellSize,
    /// Only particles inside count, and the grid covers its bounding box; `None`: the domain.
    pub region: Option<Region>,
    /// What to compute.
    pub properties: Vec<Property>,
    /// How particles are assigned to cells.
    pub deposition: Deposition,
    /// Region volume correction.
    pub cell_volume_correction: VolumeCorrection,
    /// Running time averages, for `TemporalAverage`.
    pub temporal: Option<TemporalConfig>,
    /// Steady-state detection on the time averages, for `SteadyState` (needs `temporal`).
    pub steady: Option<SteadyConfig>,
    /// Publish, per property, the `k` at which the pass ratio would meet its target
    /// (`<id>.<property>.proposed_variance`).
    pub display_proposed_values: bool,
    /// The window of `Diffusivity`, s; `None`: 20 evaluations
    /// ([`crate::diffusivity::DEFAULT_WINDOW_EVALUATIONS`]).
    pub diffusivity_window: Option<f64>,
    /// What `Diffusivity` measures displacements against; `None`: the mean flow
    /// ([`crate::diffusivity::DiffusivityReference`]).
    pub diffusivity_reference: Option<crate::diffusivity::DiffusivityReference>,
}

impl EulerConfig {
    /// Instantaneous averages of `properties` every `nevery` steps over the domain, with the
    /// defaults of `EulerAverage`: centre deposition, no volume correction, no time
    /// averages, no steady-state test (set those fields after).
    pub fn new(
        id: impl Into<String>,
        nevery: u64,
        cell_size: CellSize,
        properties: Vec<Property>,
    ) -> Self {
        Self {
            id: id.into(),
            nevery,
            cell_size,
            region: None,
            properties,
            deposition: Deposition::Center,
            cell_volume_correction: VolumeCorrection::Off,
            temporal: None,
            steady: None,
            display_proposed_values: false,
            diffusivity_window: None,
            diffusivity_reference: None,
        }
    }

    /// Checks the keywords; errors name `<at>.<keyword>`.
    pub fn validate(&self, at: &str) -> Result<(), SimError> {
        if self.nevery == 0 {
            return Err(SimError::config(
                format!("{at}.nevery"),
                "must be >= 1 step",
            ));
        }
        let (key, h) = match self.cell_size {
            CellSize::Relative(c) => ("cell_size_relative", c),
            CellSize::Absolute(h) => ("cell_size_absolute", h),
        };
        if !(h.is_finite() && h > 0.0) {
            return Err(SimError::config(
                format!("{at}.{key}"),
                format!("must be > 0, got {h}"),
            ));
        }
        if self.properties.is_empty() {
            return Err(SimError::config(
                format!("{at}.properties"),
                "name at least one property",
            ));
        }
        Layout::new(&self.properties)
            .map_err(|m| SimError::config(format!("{at}.properties"), m.to_string()))?;
        if self.properties.contains(&Property::Diffusivity) {
            if !self.properties.contains(&Property::Vel) {
                return Err(SimError::config(
                    format!("{at}.properties"),
                    "`Diffusivity` is measured relative to the mean flow: add `Vel`",
                ));
            }
        } else if let Some(t) = self.diffusivity_window {
            return Err(SimError::config(
                format!("{at}.diffusivity_window"),
                format!(
                    "is the window of `Diffusivity`, which is not among the properties (got {t} s)"
                ),
            ));
        } else if let Some(r) = self.diffusivity_reference {
            return Err(SimError::config(
                format!("{at}.diffusivity_reference"),
                format!(
                    "is the reference of `Diffusivity`, which is not among the properties (got `{r:?}`)"
                ),
            ));
        }
        if let Some(r) = &self.region {
            r.validate(&format!("{at}.region"))?;
        } else if self.cell_volume_correction == VolumeCorrection::ByRegion {
            return Err(SimError::config(
                format!("{at}.cell_volume_correction"),
                "`ByRegion` needs a `region`",
            ));
        }
        if let Some(t) = &self.temporal {
            let w = t.weighting_factor;
            if !(w > 0.0 && w <= 1.0) {
                return Err(SimError::config(
                    format!("{at}.weighting_factor"),
                    format!("must be in (0, 1], got {w}"),
                ));
            }
            if let Some(f) = &t.favre
                && let Some(p) = f.iter().find(|p| !self.properties.contains(p))
            {
                return Err(SimError::config(
                    format!("{at}.favre"),
                    format!("`{p:?}` is not among the properties"),
                ));
            }
        }
        if let Some(st) = &self.steady {
            if self.temporal.is_none() {
                return Err(SimError::config(
                    format!("{at}.weighting_factor"),
                    "steady-state detection needs a temporal average",
                ));
            }
            st.validate(at, self.properties.len())?;
        }
        Ok(())
    }
}
