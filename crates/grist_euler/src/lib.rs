//! Grist Euler cells: a static grid of cells (entities) over the domain or a region, cell
//! averages of particle fields (`ave/euler/custom`), and their running time averages
//! (`ave/euler/custom/temporal`), in the `Measure` phase, the self-diffusivity from particle
//! windows; the Lacey mixing index on cells.

pub mod accumulate;
pub mod average;
pub mod cells;
pub mod config;
pub mod diffusivity;
mod gathered;
pub mod grid;
pub mod mixing;
pub mod property;
pub mod saved;
pub mod steady;
pub mod temporal;

pub use accumulate::{Deposition, Sample};
pub use average::{
    CellSize, EulerConfig, EulerField, EulerPlugin, TemporalConfig, VolumeCorrection,
};
pub use grid::EulerGrid;
pub use mixing::{MixingConfig, MixingIndex, MixingPlugin};
pub use property::{Layout, Property};
pub use steady::{Convergence, Steady, SteadyConfig};
pub use temporal::Temporal;
